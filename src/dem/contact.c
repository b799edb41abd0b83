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
