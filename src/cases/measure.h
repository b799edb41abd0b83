/* Internal: measurement helpers of the hopper case (src/cases/measure.c). */
#ifndef HF_MEASURE_H
#define HF_MEASURE_H

#include <stddef.h>

/* Area of the intersection of two discs of radii r1, r2 whose centres are s apart, m^2. */
double hf_measure_disc_overlap(double r1, double r2, double s);
/* Volume of the sphere (centre p, radius a) inside the half ball {|x - c| <= R, z >= c_z},
 * m^3: exact for spheres wholly inside or outside, 1e-9 relative for cut ones. */
double hf_measure_sphere_in_hemisphere(const double p[3], double a, const double c[3], double R);

/* A radial profile: mean of a value in nbins equal-width rings over [0, R). */
#define HF_PROFILE_MAX_BINS 64
typedef struct hf_profile {
    double R;                          /* outer radius, m */
    int nbins;                         /* rings used */
    double sum[HF_PROFILE_MAX_BINS];   /* sum of the values in each ring */
    double sum2[HF_PROFILE_MAX_BINS];  /* sum of their squares */
    long count[HF_PROFILE_MAX_BINS];   /* samples in each ring */
} hf_profile;

void hf_profile_init(hf_profile *pr, double R, int nbins);
void hf_profile_add(hf_profile *pr, double r, double value);
double hf_profile_mean(const hf_profile *pr, int b);   /* NaN for an empty ring */
double hf_profile_centre(const hf_profile *pr, int b); /* ring centre radius, m */

#endif
