/* Internal: random sequential addition of spheres (src/cases/packing.c), shared by the cases
 * that pour a bed (hopper, fixed_bed, fluidised_bed), and the gas columns' pour. */
#ifndef HF_CASES_PACKING_H
#define HF_CASES_PACKING_H

#include "hopperflow.h"

typedef struct hf_rsa {
    double lo[3];   /* grid origin, one cell below the region, m */
    double cell;    /* cell edge (>= the exclusion distance), m */
    int n[3];       /* cells per axis */
    long *head;     /* first sphere of each cell, -1 if none */
    long *next;     /* next sphere in the same cell */
    double *pos;    /* centres placed, 3 per sphere, m */
    long placed;    /* spheres placed */
    long cap;       /* spheres that fit in pos */
    double d2;      /* squared exclusion distance between centres, m^2 */
    double *rad;    /* radii of the spheres placed (hf_rsa_init_sized), or NULL: equal */
} hf_rsa;

/* Room for cap spheres with centres in [lo, hi], none closer than sqrt(d2) <= cell. */
hf_status hf_rsa_init(hf_rsa *g, const double lo[3], const double hi[3], double cell, long cap,
                      double d2);
/* Place a sphere at p unless it comes closer than sqrt(d2) to one already placed (or the
 * set is full): 1 placed, 0 refused. */
int hf_rsa_try(hf_rsa *g, const double p[3]);
/* The same for spheres of their own radius (cell >= the largest diameter): a sphere of radius
 * r at p unless it overlaps one placed (their radii's sum, less nothing). */
hf_status hf_rsa_init_sized(hf_rsa *g, const double lo[3], const double hi[3], double cell,
                            long cap);
int hf_rsa_try_radius(hf_rsa *g, const double p[3], double r);
void hf_rsa_free(hf_rsa *g);
/* Add the spheres placed so far to the DEM at rest, of diameter d (m; sized: their own) and
 * density rho (kg/m^3), in the order placed. */
struct hf_dem;
hf_status hf_rsa_add_to_dem(const hf_rsa *g, struct hf_dem *s, double d, double rho);

/* The pour's time step as a fraction of the contact time: fill.dt_fraction, or auto: as large
 * as the explicit tangential damping of the law allows (src/cases/packing.c). */
struct hf_contact_law;
double hf_fill_dt_fraction(const hf_config *cfg, const struct hf_contact_law *law);

/* The Hertz-Mindlin laws of a case (particles.contact_model = hertz_mindlin): E and nu of
 * [particles] and [walls], the particle modulus auto (particles.youngs_modulus = auto) the E
 * that keeps the largest overlap of a pair of spheres of diameter d and mass m (R* = d/4,
 * m* = m/2) at particles.max_overlap d at the impact speed v_scale and under the load
 * load_scale (N), whichever needs the stiffer; given moduli are multiplied by mod_scale (the
 * hopper's run.scale, 1 elsewhere). The contact time is quoted at vref (the case's largest
 * expected impact speed). *youngs (may be NULL): the particles' E used, Pa; *t_rayleigh (may be
 * NULL): the Rayleigh time of a sphere of diameter d_small and density rho (the smallest and
 * lightest), s. */
hf_status hf_case_hertz_laws(const hf_config *cfg, double d, double m, double d_small,
                             double rho, double v_scale,
                             double load_scale, double vref, double mod_scale,
                             struct hf_contact_law *pair, struct hf_contact_law *wall,
                             double *youngs, double *t_rayleigh, hf_diag *diag);
/* The time step of a Hertz-Mindlin case: dt_fraction t_H (the contact time at vref), at most
 * 0.2 t_R (the Rayleigh time's rule of LIGGGHTS and EDEM); *rayleigh = 1 when that bounds. */
double hf_case_hertz_dt(double dt_fraction, double t_hertz, double t_rayleigh, int *rayleigh);

/* The auto time step of a case's DEM s: dt_fraction of the shortest contact time, for
 * Hertz-Mindlin at most 0.2 of the Rayleigh time of a sphere of diameter d and density rho
 * (*rayleigh, may be NULL: 1 when that bounds). */
struct hf_dem;
double hf_case_dt(const hf_config *cfg, const struct hf_dem *s, double dt_fraction, double d,
                  double rho, int *rayleigh);

/* A square column [0, W0] x [0, W1] for the gas cases (fixed_bed, fluidised_bed), of spheres
 * of density rho_p with the sizes of psd (mono: all psd->d50): the contact law from
 * [particles] (stiffness auto from particles.max_overlap for the largest sphere at the impact
 * speed of a drop from ztop and the weight of a bed that high), six plane walls (the sides,
 * the floor z = 0, a lid at zlid) with the [walls] coefficients, the kill box two largest
 * diameters outside them, gravity, and the skin run.skin times the mass-weighted mean
 * diameter. radius > 0: a round column, a seventh wall ("cylinder"), the vertical cylinder of
 * that radius about (W0/2, W1/2) (at most W/2: the planes are then never reached); s needs
 * 7 wall slots. *kn_out (may be NULL): the normal stiffness, N/m. */
struct hf_psd;
hf_status hf_column_setup(const hf_config *cfg, struct hf_dem *s, const struct hf_psd *psd,
                          double rho_p, const double W[2], double radius, double ztop,
                          double zlid, double *kn_out, hf_diag *diag);
/* Pour n spheres into the column: random sequential addition in [0, W0] x [0, W1] x
 * [0, ztop] (radius > 0: inside the cylinder of hf_column_setup) (fill.seed; with a size distribution the n diameters drawn first and placed
 * largest first), then a DEM settle under gravity (dt: fill.dt_fraction of the shortest
 * contact time, the Rayleigh bound at the smallest sphere) until the kinetic energy of
 * translation per sphere (spin left out: a sphere may spin in place for ever)
 * is below fill.settle_energy m g d (d the mass-weighted mean), at least the time of a free
 * fall from ztop twice, at most fill.max_time (auto 30 sqrt(ztop/g)). *settle_time (may be
 * NULL): the simulated time. who names the case in messages. */
hf_status hf_column_pour(const hf_config *cfg, struct hf_dem *s, long n, const struct hf_psd *psd,
                         double rho_p, const double W[2], double radius, double ztop,
                         const char *who, double *settle_time, hf_diag *diag);
/* The mean diameters of a bed as it is: the mass-weighted sum d^4 / sum d^3 and Sauter's
 * sum d^3 / sum d^2 (the surface-volume mean, the diameter of the packed-bed correlations),
 * the mean sphere volume (m^3), for equal spheres exactly d and (pi/6) d^3, and the smallest
 * and largest diameter (d_min, d_max may be NULL). (On several MPI ranks the gas columns call
 * it before the bed is split: every rank holds the whole bed.) */
struct hf_particles;
void hf_bed_diameters(const struct hf_particles *p, double *d_mass, double *d_sauter,
                      double *v_mean, double *d_min, double *d_max);
/* The size keys of a case's summary.json (the hopper's and the gas columns'):
 * size_distribution (kind_name), and for a bed of several sizes the median d50 (of a
 * distribution, kind not mono), Sauter's mean (when finite), the smallest and largest
 * diameter, and the spread (uniform and lognormal). A mono bed of equal spheres gets the
 * name alone. */
struct hf_json;
void hf_case_json_sizes(struct hf_json *j, const char *kind_name, int kind, double d50,
                        double spread, double d_sauter, double d_min, double d_max);

#endif
