/*
 * Measurements of the hopper case that do not depend on the simulation state (issue 4).
 *
 * Solid fraction in the free-fall hemisphere (the paper's rho_b, Kotchanova's choice): the
 * hemisphere is the half ball of radius R_B resting on the outlet plane, {|x - c| <= R_B,
 * z >= c_z}. The solid volume inside it is the sum over particles of the exact volume of each
 * sphere inside the region, so the measured fraction has no sampling noise from particles cut
 * by the boundary. A sphere entirely inside counts (4/3) pi a^3; one entirely outside 0; for a
 * cut one we integrate horizontal slices,
 *     V = int A(z) dz,   A(z) = area of (disc of the sphere at z) n (disc of the ball at z),
 * with the disc-disc intersection area in closed form and z = p_z + a sin(theta) to remove the
 * square-root ends of the sphere; GSL's adaptive Gauss-Kronrod does the rest to 1e-9 relative.
 */
#include "cases/measure.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <math.h>

double hf_measure_disc_overlap(double r1, double r2, double s)
{
    if (r1 <= 0.0 || r2 <= 0.0 || s >= r1 + r2)
        return 0.0;
    const double rmin = r1 < r2 ? r1 : r2;
    if (s <= fabs(r1 - r2))
        return M_PI * rmin * rmin;
    /* two circular segments: r^2 acos(x) - x r sqrt(1 - (x/r)^2)... in the stable form */
    double c1 = (s * s + r1 * r1 - r2 * r2) / (2.0 * s * r1);
    double c2 = (s * s + r2 * r2 - r1 * r1) / (2.0 * s * r2);
    c1 = c1 > 1.0 ? 1.0 : (c1 < -1.0 ? -1.0 : c1);
    c2 = c2 > 1.0 ? 1.0 : (c2 < -1.0 ? -1.0 : c2);
    const double k = (-s + r1 + r2) * (s + r1 - r2) * (s - r1 + r2) * (s + r1 + r2);
    return r1 * r1 * acos(c1) + r2 * r2 * acos(c2) - 0.5 * sqrt(k > 0.0 ? k : 0.0);
}

typedef struct slice_param {
    double pz, a, cz, R, s;
} slice_param;

static double slice_area(double theta, void *vp)
{
    const slice_param *q = vp;
    const double z = q->pz + q->a * sin(theta);
    const double rho1 = q->a * cos(theta);
    const double dz = z - q->cz, rho2sq = q->R * q->R - dz * dz;
    if (rho2sq <= 0.0)
        return 0.0;
    return hf_measure_disc_overlap(rho1, sqrt(rho2sq), q->s) * q->a * cos(theta);
}

double hf_measure_sphere_in_hemisphere(const double p[3], double a, const double c[3], double R)
{
    const double dx = p[0] - c[0], dy = p[1] - c[1], dz = p[2] - c[2];
    const double dist = sqrt(dx * dx + dy * dy + dz * dz);
    const double full = 4.0 / 3.0 * M_PI * a * a * a;
    if (dist >= R + a || dz <= -a)
        return 0.0;
    if (dist + a <= R && dz >= a)
        return full;
    /* the slices that can be inside: z >= c_z and z <= c_z + R */
    double zlo = p[2] - a, zhi = p[2] + a;
    if (zlo < c[2])
        zlo = c[2];
    if (zhi > c[2] + R)
        zhi = c[2] + R;
    if (zhi <= zlo)
        return 0.0;
    const double tlo = asin(fmax(-1.0, fmin(1.0, (zlo - p[2]) / a)));
    const double thi = asin(fmax(-1.0, fmin(1.0, (zhi - p[2]) / a)));
    slice_param q = {p[2], a, c[2], R, sqrt(dx * dx + dy * dy)};
    gsl_function f = {slice_area, &q};
    double res = 0.0, err;
    size_t neval;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    /* non-adaptive Gauss-Kronrod first (smooth cases), then adaptive when it does not settle */
    int rc = gsl_integration_qng(&f, tlo, thi, 0.0, 1e-9, &res, &err, &neval);
    if (rc != GSL_SUCCESS) {
        gsl_integration_workspace *ws = gsl_integration_workspace_alloc(100);
        if (ws) {
            gsl_integration_qags(&f, tlo, thi, 1e-14 * full, 1e-9, 100, ws, &res, &err);
            gsl_integration_workspace_free(ws);
        }
    }
    gsl_set_error_handler(old);
    if (res < 0.0)
        res = 0.0;
    return res > full ? full : res;
}

void hf_profile_init(hf_profile *pr, double R, int nbins)
{
    pr->R = R;
    pr->nbins = nbins > HF_PROFILE_MAX_BINS ? HF_PROFILE_MAX_BINS : nbins;
    for (int b = 0; b < HF_PROFILE_MAX_BINS; b++) {
        pr->sum[b] = pr->sum2[b] = 0.0;
        pr->count[b] = 0;
    }
}

void hf_profile_add(hf_profile *pr, double r, double value)
{
    if (!(r >= 0.0) || r >= pr->R)
        return;
    /* equal-area bins would starve the centre less, but equal widths read like Fig. 3 */
    int b = (int)(r / pr->R * pr->nbins);
    if (b >= pr->nbins)
        b = pr->nbins - 1;
    pr->sum[b] += value;
    pr->sum2[b] += value * value;
    pr->count[b]++;
}

double hf_profile_mean(const hf_profile *pr, int b)
{
    return pr->count[b] ? pr->sum[b] / (double)pr->count[b] : NAN;
}

double hf_profile_centre(const hf_profile *pr, int b) { return (b + 0.5) * pr->R / pr->nbins; }
