/*
 * The outlet velocity of a particle falling from rest against Stokes drag, and the flow-rate
 * bracket of the paper's gas law.
 *
 * Eq. (23)-(24): a particle starting at height h (in units of R_B) reaches the outlet with the
 * nondimensional speed  v = 1 + W0(-exp(-k h - 1)),  W0 the principal Lambert W branch.
 * Writing w = v - 1 in  w e^w = -e^{-1-a}  (a = k h) gives the equivalent, well-conditioned
 *
 *     phi(v) := -ln(1 - v) - v = a,          v in [0, 1),                              (L1)
 *
 * with phi(v) = sum_{n>=2} v^n / n. Near the branch point (a -> 0, the large-Stokes limit)
 * W0(-1/e + x) loses every digit because -exp(-1-a) + 1/e cancels; (L1) does not: v ~ sqrt(2a).
 * We take GSL's W0 (or the branch-point series) as the starting point and polish with Newton
 * on (L1), evaluating phi by its series for small v.
 *
 * The bracket of Eq. (25) is  I(k) = 1 + 2 int_0^1 r W dr = 2 int_0^1 h v(k h) dh  (h = sqrt(1-r^2)).
 * The closed form Eq. (26)-(27), with the sign corrected (NOTES.md item 2), reads in v_k = 1 + w_k:
 *
 *     I(k) = 1 - [5/6 + (w_k^2/6)(2 w_k + 3) + w_k (w_k + 2)(k + 1)] / k^2
 *          = 1 + (1 - v_k^2)/k - (v_k^3/3 + v_k^2/2)/k^2.                               (C1)
 *
 * For small k both terms are O(1/k) and cancel to O(sqrt(k)). Eliminating k = phi(v_k) gives a
 * ratio of two series with positive coefficients (H_n the harmonic numbers):
 *
 *     I = N(v)/phi(v)^2,  phi^2 = sum_{n>=4} (2/n)(H_{n-2} - 1) v^n,
 *                         N     = sum_{n>=5} (2/n)(H_{n-3} - 1) v^n,                    (C2)
 *
 * exact for every v in [0, 1) and free of cancellation; I -> (4 sqrt(2)/5) sqrt(k) as k -> 0
 * (Beverloo, Eq. 14) and I -> 1 as k -> infinity (terminal velocity, Eq. 28).
 */
#include "hopperflow.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_sf_lambert.h>
#include <math.h>

/* phi(v) = -ln(1-v) - v, accurate to a few ulp on [0, 1). */
static double phi(double v)
{
    if (v < 0.25) {
        double term = v * v, sum = 0.0;
        for (int n = 2; n < 200; n++) {
            double t = term / n;
            sum += t;
            if (t < 1e-18 * sum)
                break;
            term *= v;
        }
        return sum;
    }
    return -log1p(-v) - v;
}

double hf_theory_lambert_v(double a)
{
    if (!(a >= 0.0))
        return NAN;
    if (a == 0.0)
        return 0.0;
    if (a >= 2.0) {
        /* v > 0.9: solve for u = 1 - v, ln u - u + 1 + a = 0, by Newton in u (relative accuracy
         * in u, so v = 1 - u is correct to the ulp); start from u = exp(-1 - a). */
        double u = exp(-1.0 - a);
        for (int it = 0; it < 30 && u > 0.0; it++) {
            double step = u * (log(u) - u + 1.0 + a) / (1.0 - u);
            u -= step;
            if (fabs(step) <= 1e-16 * u)
                break;
        }
        return 1.0 - u;
    }
    double v;
    if (a < 0.5) {
        /* W0(-1/e + x) + 1 = p - p^2/3 + 11 p^3/72 - 43 p^4/540 + ...,  p = sqrt(2(1 + e x)),
         * and here 1 + e x = 1 - exp(-a), computed without cancellation. */
        double p = sqrt(-2.0 * expm1(-a));
        v = p * (1.0 + p * (-1.0 / 3.0 + p * (11.0 / 72.0 - p * 43.0 / 540.0)));
    } else { /* 0.5 <= a < 2 */
        gsl_sf_result w;
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int rc = gsl_sf_lambert_W0_e(-exp(-1.0 - a), &w);
        gsl_set_error_handler(old);
        v = rc == GSL_SUCCESS ? 1.0 + w.val : 0.9;
    }
    /* Newton on phi(v) = a: phi'(v) = v / (1 - v). Quadratic convergence from either start. */
    for (int it = 0; it < 30; it++) {
        double step = (phi(v) - a) * (1.0 - v) / v;
        double vn = v - step;
        if (vn <= 0.0)
            vn = 0.5 * v;
        else if (vn >= 1.0)
            vn = 0.5 * (1.0 + v);
        if (fabs(vn - v) <= 2e-16 * vn) {
            v = vn;
            break;
        }
        v = vn;
    }
    return v;
}

double hf_theory_bracket_closed(double k)
{
    if (!(k > 0.0))
        return NAN;
    if (isinf(k))
        return 1.0;
    const double v = hf_theory_lambert_v(k);
    if (v >= 0.5) /* (C1): the terms are at most ~5 times the result here */
        return 1.0 + (1.0 - v * v) / k - (v * v * v / 3.0 + 0.5 * v * v) / (k * k);

    /* (C2): I = v * [sum_{n>=5} c_n v^(n-5)] / [sum_{n>=4} b_n v^(n-4)] */
    double num = 0.0, den = 0.0, vp = 1.0;
    double H = 1.0; /* H_{n-3} at n = 4 */
    for (int n = 4; n < 400; n++) {
        /* b_n = (2/n)(H_{n-2} - 1), c_{n+1} = (2/(n+1))(H_{n-2} - 1) */
        double Hn2 = H + 1.0 / (n - 2); /* H_{n-2} */
        double b = 2.0 / n * (Hn2 - 1.0);
        double c = 2.0 / (n + 1) * (Hn2 - 1.0);
        den += b * vp;
        num += c * vp;
        H = Hn2;
        if (c * vp < 1e-18 * num && b * vp < 1e-18 * den)
            break;
        vp *= v;
    }
    return v * num / den;
}

static double quad_integrand(double t, void *param)
{
    const double k = *(const double *)param;
    return 4.0 * t * t * t * hf_theory_lambert_v(k * t * t);
}

hf_status hf_theory_bracket_quad(double k, double *bracket)
{
    *bracket = NAN;
    if (!(k > 0.0) || isinf(k))
        return HF_EDOM;
    /* I = 2 int_0^1 h v(k h) dh = 4 int_0^1 t^3 v(k t^2) dt (h = t^2 makes the integrand
     * analytic at 0, where v ~ sqrt(2 k) t). For large k, v rises to 1 within t ~ 1/sqrt(k):
     * split there so that each piece is smooth on its scale. */
    double breaks[3] = {0.0, 1.0, 1.0};
    int pieces = 1;
    if (k > 16.0) {
        breaks[1] = 4.0 / sqrt(k);
        pieces = 2;
    }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    gsl_integration_workspace *ws = gsl_integration_workspace_alloc(200);
    if (!ws) {
        gsl_set_error_handler(old);
        return HF_ENOMEM;
    }
    gsl_function f = {quad_integrand, &k};
    double total = 0.0, total_err = 0.0;
    hf_status st = HF_OK;
    for (int i = 0; i < pieces; i++) {
        double res, err;
        int rc = gsl_integration_qag(&f, breaks[i], breaks[i + 1], 0.0, 2e-14, 200,
                                     GSL_INTEG_GAUSS41, ws, &res, &err);
        /* GSL may report roundoff near its 50 eps floor; accept what its error estimate supports */
        if (rc != GSL_SUCCESS && !(rc == GSL_EROUND && err <= 1e-13 * fabs(res)))
            st = HF_ECONVERGE;
        total += res;
        total_err += err;
    }
    gsl_integration_workspace_free(ws);
    gsl_set_error_handler(old);
    if (st == HF_OK && !(total_err <= 1e-12 * total))
        st = HF_ECONVERGE;
    *bracket = total;
    return st;
}

double hf_theory_profile_free(double rbar)
{
    if (!(rbar >= 0.0 && rbar <= 1.0))
        return NAN;
    return sqrt(sqrt((1.0 - rbar) * (1.0 + rbar)));
}

double hf_theory_profile_drag(double k, double rbar)
{
    if (!(rbar >= 0.0 && rbar <= 1.0) || !(k > 0.0))
        return NAN;
    return hf_theory_lambert_v(k * sqrt((1.0 - rbar) * (1.0 + rbar)));
}
