/*
 * Helpers of the linear spring-dashpot law (contact.h holds the kernels and the equations).
 *
 * Linear damped oscillator for the overlap, m* delta'' + C_n delta' + k_n delta = 0,
 * omega_0 = sqrt(k_n/m*), zeta = C_n / (2 sqrt(k_n m*)), omega_d = omega_0 sqrt(1 - zeta^2):
 *   delta(t) = (v0/omega_d) exp(-zeta omega_0 t) sin(omega_d t),
 *   contact ends at delta = 0, t_c = pi/omega_d, and e = exp(-zeta pi / sqrt(1 - zeta^2)),
 *   i.e. zeta = -ln e / sqrt(pi^2 + ln^2 e);
 *   largest overlap at omega_d t* = atan2(sqrt(1 - zeta^2), zeta).
 */
#include "dem/contact.h"

double hf_contact_damping_ratio(double e)
{
    if (e >= 1.0)
        return 0.0;
    const double l = log(e);
    return -l / sqrt(M_PI * M_PI + l * l);
}

hf_contact_law hf_contact_law_make(double kn, double kt, double e, double ct_frac, double mu)
{
    hf_contact_law law = {kn, kt, hf_contact_damping_ratio(e), ct_frac, mu, 0.0};
    return law;
}

double hf_contact_time(double kn, double meff, double zeta)
{
    return M_PI / (sqrt(kn / meff) * sqrt(1.0 - zeta * zeta));
}

double hf_contact_max_overlap(double kn, double meff, double zeta, double v0)
{
    const double w0 = sqrt(kn / meff), s = sqrt(1.0 - zeta * zeta), wd = w0 * s;
    const double ts = atan2(s, zeta) / wd;
    return v0 / wd * exp(-zeta * w0 * ts) * sin(wd * ts);
}

double hf_contact_stiffness_auto(double mass, double delta_max, double v, double load)
{
    const double k_v = mass * v * v / (delta_max * delta_max);
    const double k_f = load / delta_max;
    return k_v > k_f ? k_v : k_f;
}

double hf_contact_dt_fraction_auto(const hf_contact_law *law)
{
    /* With rotation the tangential oscillator of a pair has mass (2/7) m* (solid spheres),
     * so its damping ratio is zeta_t = ct_frac zeta sqrt(k_n / (k_t 2/7)) (3.5 ct_frac zeta
     * with the default k_t = 2/7 k_n); a particle with n contacts needs n 2 zeta_t omega dt < 2
     * with omega dt ~ pi f: f < 1 / (n pi zeta_t), here with n = 8, more contacts than a
     * particle of a poured frictional bed has. (At f = 0.05 a bed with e = 0.3, zeta_t = 1.25,
     * never settled: 6 * 2 * 1.25 * pi * 0.05 = 2.4; this rule gives it f = 0.032. The
     * default bed, e = 0.5, zeta_t = 0.75, settles at f = 0.05 in the same simulated time as
     * at 1/(12 pi zeta_t) = 0.035, to the same solid fraction: 0.578 and 0.577.) */
    const double zeta_t =
        law->kt > 0.0 ? law->ct_frac * law->zeta * sqrt(law->kn / (law->kt * 2.0 / 7.0)) : 0.0;
    return zeta_t > 0.0 ? fmin(0.05, 1.0 / (8.0 * M_PI * zeta_t)) : 0.05;
}
