/*
 * The drag law of one particle (stateless). Three laws (gas.drag; issue 15), each written as
 * F = c(|s|) s with s = u - v, u and v the interstitial gas and particle velocities:
 *
 *   difelice (default; NOTES items 5-7):
 *     Re  = rho_g d eps |s| / eta                (superficial slip; NOTES item 6)
 *     C_d = 24/Re + 3/sqrt(Re) + 0.42            (Holzer-Sommerfeld; Eq. 37 as corrected in
 *                                                 NOTES item 7)
 *     chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2)                        (Eq. 36)
 *     F   = (1/2) C_d rho_g (pi d^2/4) eps^(2 - chi) |s| s                  (Eqs. 35, 42)
 *   difelice_paper (the paper as printed):
 *     Re  = rho_g d |s| / eta (interstitial slip, under Eq. 36), C_d = 27/Re + 0.42 (Eq. 37),
 *     chi of Eq. (36), F of Eq. (42) with eps^(2 - chi)
 *   stokes (Eq. 15, the drag the theory integrates): F = 3 pi eta d s, no voidage factor.
 *
 * Eq. (35) as printed has eps^-chi and |u_r|^2 u_r; with u_r read as the superficial slip
 * eps (u - v) and the magnitude-times-vector form it is the same force as Eq. (42), which is
 * the form used on both sides.
 *
 * With P(Re) = Re C_d, q = |s| and C_d q = P eta / (rho d eps) or P eta / (rho d):
 *   difelice:        c = (pi d eta / 8) eps^(1 - chi) P(Re)  (3 pi eta d eps^(1-chi) at Re -> 0)
 *   difelice_paper:  c = (pi d eta / 8) eps^(2 - chi) P(Re)  (27/8 pi eta d eps^(2-chi) at 0)
 *   q dc/dq = c_0 [Re P'(Re) - P ln(eps) Re chi'(Re)],  c_0 = c / P.
 *
 * Also: the fixed-bed pressure gradient of this model (PGF form: -dp/dz = n F / eps, NOTES
 * item 6), Ergun's law for comparison, the terminal velocity of a sphere (GSL Brent; with
 * buoyancy from the densities, or under any net driving force W: c(v_t) v_t = W), the
 * exponential drag update over a time interval (the stiff-drag integration) and the check
 * of the step against the relaxation time.
 *
 * Fluidisation (the fluidised_bed case, src/cases/fluidised_bed.c), with Ar = rho (rho_p - rho)
 * g d^3 / eta^2, Delta = rho_p - rho, U the superficial velocity:
 *   Wen & Yu (1966):  Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7,  U_mf = Re_mf eta / (rho d)
 *   Ergun's balance:  Ergun dp/dz(eps, U_mf) = (1 - eps) Delta g   (a quadratic in U_mf)
 *   the model's:      n F(eps, U/eps) / eps = (1 - eps) Delta g    (hf_drag_fixed_bed_dpdz)
 *   homogeneous expansion of the model: each particle's drag carries its buoyant weight less
 *   the pressure-gradient share, F(eps, U/eps) = eps Delta g V; with Re on the superficial
 *   slip, F = F_1(U) eps^-chi(Re_U) (F_1 the single-sphere drag at U), so
 *   U / U_t = eps^n with the law's own exponent n = (1 + chi) / (d ln F_1 / d ln U)
 *   (4.7 in the Stokes limit, 2.35 in the Newton one; U_t the law's terminal velocity);
 *   Richardson & Zaki (1954): n = 4.65 (Re_t < 0.2), 4.4 Re_t^-0.03 (< 1), 4.4 Re_t^-0.1
 *   (< 500), 2.4 (above), Re_t = rho d U_t / eta.
 */
#include "coupling/coupling.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>

#include <math.h>

const char *hf_drag_law_name(hf_drag_law law)
{
    switch (law) {
    case HF_DRAG_DIFELICE: return "difelice";
    case HF_DRAG_DIFELICE_PAPER: return "difelice_paper";
    case HF_DRAG_STOKES: return "stokes";
    }
    return "?";
}

double hf_drag_cd(double re)
{
    if (!(re > 0.0)) return INFINITY;
    return 24.0 / re + 3.0 / sqrt(re) + 0.42;
}

double hf_drag_re_cd(double re, hf_drag_law law)
{
    if (!(re > 0.0)) re = 0.0;
    switch (law) {
    case HF_DRAG_STOKES: return 24.0;
    case HF_DRAG_DIFELICE_PAPER: return 27.0 + 0.42 * re;
    case HF_DRAG_DIFELICE: break;
    }
    return 24.0 + 3.0 * sqrt(re) + 0.42 * re;
}

/* Re P'(Re) */
static double re_dre_cd(double re, hf_drag_law law)
{
    if (!(re > 0.0) || law == HF_DRAG_STOKES) return 0.0;
    if (law == HF_DRAG_DIFELICE_PAPER) return 0.42 * re;
    return 1.5 * sqrt(re) + 0.42 * re;
}

double hf_drag_chi(double re)
{
    if (!(re > 0.0)) return 3.7;
    double a = 1.5 - log10(re);
    return 3.7 - 0.65 * exp(-0.5 * a * a);
}

double hf_drag_re_dchi(double re)
{
    if (!(re > 0.0)) return 0.0;
    double a = 1.5 - log10(re);
    return -0.65 * exp(-0.5 * a * a) * a / M_LN10;
}

double hf_drag_reynolds(double rho, double eta, double d, double eps, double slip,
                        hf_drag_law law)
{
    return rho * d * (law == HF_DRAG_DIFELICE_PAPER ? 1.0 : eps) * fabs(slip) / eta;
}

double hf_drag_coeff(double rho, double eta, double d, double eps, double q, hf_drag_law law,
                     double *dcq)
{
    if (law == HF_DRAG_STOKES) {
        if (dcq) *dcq = 0.0;
        return 3.0 * M_PI * eta * d;
    }
    /* hf_drag_chi and hf_drag_re_dchi share one exponential, and eps^-chi is exp(-chi ln eps)
     * with the ln eps of the derivative: three transcendentals per particle instead of six */
    const double re = hf_drag_reynolds(rho, eta, d, eps, q, law);
    double chi = 3.7, re_dchi = 0.0;
    if (re > 0.0) {
        const double a = 1.5 - log(re) / M_LN10, g = 0.65 * exp(-0.5 * a * a);
        chi = 3.7 - g;
        re_dchi = -g * a / M_LN10;
    }
    const double lp = log(eps);
    /* eps^(1 - chi) (difelice) or eps^(2 - chi) (difelice_paper) */
    const double pre = 0.125 * M_PI * d * eta * eps * (law == HF_DRAG_DIFELICE_PAPER ? eps : 1.0) *
                       exp(-chi * lp);
    const double P = hf_drag_re_cd(re, law);
    if (dcq)
        *dcq = pre * (re_dre_cd(re, law) - P * (eps < 1.0 ? lp : 0.0) * re_dchi);
    return pre * P;
}

double hf_drag_force(double rho, double eta, double d, double eps, const double s[3],
                     hf_drag_law law, double F[3])
{
    double q = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    double c = hf_drag_coeff(rho, eta, d, eps, q, law, NULL);
    for (int k = 0; k < 3; k++) F[k] = c * s[k];
    return c;
}

double hf_drag_jacobian(double rho, double eta, double d, double eps, const double s[3],
                        hf_drag_law law, double J[9])
{
    double q2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2], q = sqrt(q2);
    double dcq = 0.0;
    double c = hf_drag_coeff(rho, eta, d, eps, q, law, &dcq);
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            J[3 * a + b] = (a == b ? c : 0.0) + (q2 > 0.0 ? dcq * s[a] * s[b] / q2 : 0.0);
    return c + (dcq > 0.0 ? dcq : 0.0);
}

double hf_drag_fixed_bed_dpdz(double rho, double eta, double d, double eps, double U,
                              hf_drag_law law)
{
    double n = 6.0 * (1.0 - eps) / (M_PI * d * d * d);
    double s = U / eps; /* interstitial slip of particles at rest */
    double c = hf_drag_coeff(rho, eta, d, eps, fabs(s), law, NULL);
    return n * c * s / eps;
}

double hf_drag_ergun_dpdz(double rho, double eta, double d, double eps, double U)
{
    double e3 = eps * eps * eps;
    return 150.0 * eta * (1.0 - eps) * (1.0 - eps) * U / (e3 * d * d) +
           1.75 * rho * (1.0 - eps) * U * fabs(U) / (e3 * d);
}

typedef struct tv_ctx {
    double rho, eta, d, eps, W;
    hf_drag_law law;
} tv_ctx;

static double tv_residual(double v, void *vp)
{
    const tv_ctx *t = vp;
    return hf_drag_coeff(t->rho, t->eta, t->d, t->eps, v, t->law, NULL) * v - t->W;
}

hf_status hf_drag_terminal_velocity(double rho, double eta, double d, double eps, double rho_p,
                                    double g, hf_drag_law law, double *vt)
{
    if (!(rho_p > rho) || !(g > 0.0))
        return HF_EDOM;
    return hf_drag_terminal_velocity_force(rho, eta, d, eps,
                                           (rho_p - rho) * M_PI * d * d * d / 6.0 * g, law, vt);
}

hf_status hf_drag_terminal_velocity_force(double rho, double eta, double d, double eps, double W,
                                          hf_drag_law law, double *vt)
{
    if (!(rho >= 0.0) || !(eta > 0.0) || !(d > 0.0) || !(eps > 0.0) || !(eps <= 1.0) ||
        !(W > 0.0) || !isfinite(W) || !vt)
        return HF_EDOM;
    tv_ctx t = {rho, eta, d, eps, W, law};
    /* bracket: f(0) = -W < 0; start from the Stokes-limit estimate and double */
    double hi = t.W / hf_drag_coeff(rho, eta, d, eps, 0.0, law, NULL);
    int guard = 0;
    while (tv_residual(hi, &t) < 0.0) {
        hi *= 2.0;
        if (++guard > 200) return HF_ECONVERGE;
    }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) {
        gsl_set_error_handler(old);
        return HF_ENOMEM;
    }
    gsl_function F = {tv_residual, &t};
    hf_status st = HF_ECONVERGE;
    if (gsl_root_fsolver_set(s, &F, 0.0, hi) == GSL_SUCCESS) {
        for (int it = 0; it < 200; it++) {
            if (gsl_root_fsolver_iterate(s) != GSL_SUCCESS) break;
            double lo = gsl_root_fsolver_x_lower(s), up = gsl_root_fsolver_x_upper(s);
            if (gsl_root_test_interval(lo, up, 0.0, 1e-13) == GSL_SUCCESS) {
                *vt = gsl_root_fsolver_root(s);
                st = HF_OK;
                break;
            }
        }
    }
    gsl_root_fsolver_free(s);
    gsl_set_error_handler(old);
    return st;
}

double hf_drag_exp_factor(double m, double lambda, double T)
{
    const double a = (m > 0.0 && T > 0.0 && lambda > 0.0) ? lambda * T / m : 0.0;
    /* phi = (1 - e^-a)/a = 1 - a/2 + a^2/6 - ...; expm1 keeps it accurate near 0 */
    return a > 1e-300 ? -expm1(-a) / a : 1.0;
}

double hf_drag_exp_update(double m, double lambda, const double F0[3], const double F_other[3],
                          double T, double F_eq[3])
{
    const double phi = hf_drag_exp_factor(m, lambda, T);
    for (int k = 0; k < 3; k++) F_eq[k] = phi * F0[k] + (phi - 1.0) * F_other[k];
    return phi;
}

hf_drag_regime hf_drag_step_regime(double dt, double tau, double resolve, double equil)
{
    if (!(tau < INFINITY) || dt <= resolve * tau) return HF_DRAG_RESOLVED;
    if (dt >= equil * tau) return HF_DRAG_EQUILIBRIUM;
    return HF_DRAG_NEITHER;
}

/* ---------------------------------------------------------------------------------------- */
/* Fluidisation                                                                               */

double hf_drag_archimedes(double rho, double eta, double d, double rho_p, double g)
{
    return rho * (rho_p - rho) * g * d * d * d / (eta * eta);
}

double hf_drag_wen_yu_umf(double rho, double eta, double d, double rho_p, double g)
{
    const double ar = hf_drag_archimedes(rho, eta, d, rho_p, g);
    /* sqrt(a^2 + b) - a without cancellation: b / (sqrt(a^2 + b) + a) */
    const double a = 33.7, b = 0.0408 * ar;
    return b / (sqrt(a * a + b) + a) * eta / (rho * d);
}

double hf_drag_ergun_umf(double rho, double eta, double d, double rho_p, double g, double eps)
{
    /* A U^2 + B U = C with A = 1.75 rho / (eps^3 d), B = 150 eta (1 - eps) / (eps^3 d^2),
     * C = (rho_p - rho) g (the (1 - eps) cancels); the positive root without cancellation */
    const double e3 = eps * eps * eps;
    const double A = 1.75 * rho / (e3 * d), B = 150.0 * eta * (1.0 - eps) / (e3 * d * d);
    const double C = (rho_p - rho) * g;
    return 2.0 * C / (B + sqrt(B * B + 4.0 * A * C));
}

/* Bisection in log U of f(U) = 0 for an increasing f with f(lo) < 0 < f(hi). */
static double bisect_log(double (*f)(double, const void *), const void *ctx, double lo,
                         double hi)
{
    for (int it = 0; it < 200 && hi / lo > 1.0 + 1e-15; it++) {
        const double mid = sqrt(lo * hi);
        if (f(mid, ctx) < 0.0)
            lo = mid;
        else
            hi = mid;
    }
    return sqrt(lo * hi);
}

typedef struct fl_ctx {
    double rho, eta, d, rho_p, g, eps;
    hf_drag_law law;
} fl_ctx;

static double model_umf_res(double U, const void *vp)
{
    const fl_ctx *c = vp;
    return hf_drag_fixed_bed_dpdz(c->rho, c->eta, c->d, c->eps, U, c->law) -
           (1.0 - c->eps) * (c->rho_p - c->rho) * c->g;
}

double hf_drag_model_umf(double rho, double eta, double d, double rho_p, double g, double eps,
                         hf_drag_law law)
{
    if (!(eps > 0.0 && eps < 1.0) || !(rho_p > rho) || !(g > 0.0) || !(d > 0.0) || !(eta > 0.0))
        return NAN;
    fl_ctx c = {rho, eta, d, rho_p, g, eps, law};
    double lo = 1e-12, hi = 1.0;
    while (model_umf_res(hi, &c) < 0.0 && hi < 1e6) hi *= 2.0;
    return bisect_log(model_umf_res, &c, lo, hi);
}

/* F(eps, U/eps) - eps Delta g V: decreasing in eps (the drag falls, the weight share rises) */
static double expansion_res(double eps, const fl_ctx *c, double U)
{
    const double s[3] = {0.0, 0.0, U / eps};
    double F[3];
    hf_drag_force(c->rho, c->eta, c->d, eps, s, c->law, F);
    return F[2] - eps * (c->rho_p - c->rho) * c->g * M_PI / 6.0 * c->d * c->d * c->d;
}

double hf_drag_expansion_voidage(double rho, double eta, double d, double rho_p, double g,
                                 double U, hf_drag_law law)
{
    if (!(U > 0.0) || !(rho_p > rho) || !(g > 0.0) || !(d > 0.0) || !(eta > 0.0)) return NAN;
    fl_ctx c = {rho, eta, d, rho_p, g, 1.0, law};
    if (expansion_res(1.0, &c, U) >= 0.0) return 1.0; /* at or above the terminal velocity */
    double lo = 1e-6, hi = 1.0;
    if (expansion_res(lo, &c, U) <= 0.0) return lo;
    for (int it = 0; it < 200 && hi - lo > 1e-15; it++) {
        const double mid = 0.5 * (lo + hi);
        if (expansion_res(mid, &c, U) > 0.0)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

double hf_drag_rz_exponent(double re_t)
{
    if (re_t < 0.2) return 4.65;
    if (re_t < 1.0) return 4.4 * pow(re_t, -0.03);
    if (re_t < 500.0) return 4.4 * pow(re_t, -0.1);
    return 2.4;
}
