/*
 * Oblique impacts and rolling (tangential law, contact.h).
 *
 * Chung & Ooi (2011) tests 4-5 in their linear form: a solid sphere hits a wall with normal
 * speed v_n and tangential speed v_t, no spin, e = 1, k_t/k_n = 2/7, no tangential damping.
 * With I = (2/5) m R^2 the contact-point tangential motion has effective mass (2/7) m, so its
 * frequency sqrt(k_t / (2m/7)) equals the normal one, and the ratio F_t/(mu F_n) stays
 * (2/7) Psi1 for the whole contact, Psi1 = v_t/(mu v_n). Hence, exactly:
 *   Psi1 <= 3.5: full stick, the contact-point velocity reverses: Psi2 = -Psi1;
 *   Psi1 >  3.5: gross sliding, impulse mu 2 m v_n: Psi2 = Psi1 - 7, R omega'/(mu v_n) = 5.
 * Psi2 = (contact-point tangential velocity after) / (mu v_n). Error: second order in dt
 * (both oscillations start at the same step), (omega dt)^2/2 = 2e-3 at t_c/50 relative to
 * Psi1 (stick); sliding is exact up to the normal impulse, whose error is the restitution
 * error (<= 2e-3). TOL = 2e-3 of max(Psi1, 1).
 *
 * Sliding sphere: launched on a plane at v0 without spin under gravity, friction
 * decelerates it at mu g and spins it up at (5/2) mu g / R until the contact point sticks at
 * v = (5/7) v0 (t = 2 v0 / (7 mu g)); afterwards it rolls at constant speed (no rolling
 * friction). The tangential spring left at stick oscillates with amplitude below
 * mu g / omega_t (1e-3 v0 here) and is damped by C_t; TOL = 1e-3 after 20 ms of rolling.
 *
 * Rolling friction (optional, contact.h hf_contact_rolling): a sphere rolling without slip on
 * a plane feels the torque mu_r R m g against its spin; with the rolling constraint
 * m dv/dt = F, I dw/dt = -R F - mu_r R m g, dv/dt = R dw/dt, it decelerates at exactly
 * (5/7) mu_r g and stops at t = 7 v0 / (5 mu_r g), then stays at rest (the torque is limited
 * so it cannot reverse the spin). TOL: 1e-3 of v0 (the same spring transients as above).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <cmocka.h>

#include "dem_fixture.h"

static const double D = 0.01, RHO = 2500.0, KN = 1e5, MU = 0.3;
#define TOL 2e-3

typedef struct oblique {
    double psi2, romega;
} oblique;

static oblique run_oblique(double psi1)
{
    const double vn = 1.0, vt = psi1 * MU * vn, R = 0.5 * D;
    hf_contact_law law = hf_contact_law_make(KN, 2.0 / 7.0 * KN, 1.0, 0.0, MU);
    const double m = sphere_mass(D, RHO);
    const double tc = hf_contact_time(KN, m, 0.0);
    hf_dem s;
    fixture_init(&s, 1, law, tc / 50.0);
    hf_diag diag;
    hf_diag_init(&diag);
    const double gap = 1.37e-4 * D;
    const double x[3] = {0, 0, R + gap}, v[3] = {vt, 0, -vn};
    assert_int_equal(hf_dem_add_particle(&s, x, v, NULL, D, RHO, NULL), HF_OK);
    const double p0[3] = {0, 0, 0}, n[3] = {0, 0, 1};
    hf_wall w = hf_wall_plane("zlo", p0, n);
    w.law = law;
    assert_int_equal(hf_dem_add_wall(&s, &w, &diag), HF_OK);
    /* run past the contact */
    const long steps = (long)((gap / vn + 1.5 * tc) / s.dt) + 10;
    assert_int_equal(hf_dem_run(&s, steps, &diag), HF_OK);
    assert_true(s.p.x[2] > R); /* left the wall */
    /* contact point at -R z: velocity v + omega x (-R z), x component vx - R wy */
    oblique r;
    r.psi2 = (s.p.v[0] - R * s.p.omega[1]) / (MU * vn);
    r.romega = R * s.p.omega[1] / (MU * vn);
    printf("Psi1 = %5.2f: Psi2 = %+.5f, R omega/(mu v_n) = %.5f, v_n' = %.6f\n", psi1, r.psi2,
           r.romega, s.p.v[2]);
    hf_dem_free(&s);
    hf_diag_free(&diag);
    return r;
}

static void test_chung_ooi_stick(void **st)
{
    (void)st;
    const double psi[5] = {0.25, 0.5, 1.0, 2.0, 3.0};
    for (int k = 0; k < 5; k++) {
        oblique r = run_oblique(psi[k]);
        assert_true(fabs(r.psi2 + psi[k]) < TOL * fmax(psi[k], 1.0));
    }
}

static void test_chung_ooi_sliding(void **st)
{
    (void)st;
    const double psi[5] = {4.0, 5.0, 7.0, 10.0, 20.0};
    for (int k = 0; k < 5; k++) {
        oblique r = run_oblique(psi[k]);
        assert_true(fabs(r.psi2 - (psi[k] - 7.0)) < TOL * psi[k]);
        assert_true(fabs(r.romega - 5.0) < TOL * 5.0);
    }
}

static void test_sliding_to_rolling(void **st)
{
    (void)st;
    const double v0 = 1.0, g = 9.8, R = 0.5 * D;
    hf_contact_law law = hf_contact_law_make(KN, 2.0 / 7.0 * KN, 0.5, 1.0, MU);
    const double m = sphere_mass(D, RHO);
    hf_dem s;
    fixture_init(&s, 1, law, hf_contact_time(KN, m, law.zeta) / 50.0);
    s.g[2] = -g;
    hf_diag diag;
    hf_diag_init(&diag);
    const double x[3] = {0, 0, R - m * g / KN}, v[3] = {v0, 0, 0}; /* at the static overlap */
    assert_int_equal(hf_dem_add_particle(&s, x, v, NULL, D, RHO, NULL), HF_OK);
    const double p0[3] = {0, 0, 0}, n[3] = {0, 0, 1};
    hf_wall w = hf_wall_plane("zlo", p0, n);
    w.law = law;
    assert_int_equal(hf_dem_add_wall(&s, &w, &diag), HF_OK);
    const double t_roll = 2.0 * v0 / (7.0 * MU * g);
    assert_int_equal(hf_dem_run(&s, (long)((t_roll + 0.02) / s.dt), &diag), HF_OK);
    const double v1 = s.p.v[0], w1 = s.p.omega[1];
    assert_int_equal(hf_dem_run(&s, (long)(0.05 / s.dt), &diag), HF_OK);
    const double v2 = s.p.v[0];
    printf("after %.4f s: v = %.6f v0 (5/7 = %.6f), R omega = %.6f v0; 50 ms later v = %.6f v0\n",
           s.time, v1 / v0, 5.0 / 7.0, R * w1 / v0, v2 / v0);
    assert_true(fabs(v1 / v0 - 5.0 / 7.0) < 1e-3);
    assert_true(fabs(R * w1 / v0 - 5.0 / 7.0) < 1e-3);
    assert_true(fabs(v2 / v0 - 5.0 / 7.0) < 1e-3);
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

static void test_rolling_friction(void **st)
{
    (void)st;
    const double v0 = 0.5, g = 9.8, R = 0.5 * D, mu_r = 0.05;
    hf_contact_law law = hf_contact_law_make(KN, 2.0 / 7.0 * KN, 0.5, 1.0, MU);
    law.mu_r = mu_r;
    const double m = sphere_mass(D, RHO);
    hf_dem s;
    fixture_init(&s, 1, law, hf_contact_time(KN, m, law.zeta) / 50.0);
    s.g[2] = -g;
    hf_diag diag;
    hf_diag_init(&diag);
    const double x[3] = {0, 0, R - m * g / KN}, v[3] = {v0, 0, 0}, w[3] = {0, v0 / R, 0};
    assert_int_equal(hf_dem_add_particle(&s, x, v, w, D, RHO, NULL), HF_OK);
    const double p0[3] = {0, 0, 0}, n[3] = {0, 0, 1};
    hf_wall wall = hf_wall_plane("zlo", p0, n);
    wall.law = law;
    assert_int_equal(hf_dem_add_wall(&s, &wall, &diag), HF_OK);
    const double a = 5.0 / 7.0 * mu_r * g, t_stop = v0 / a;
    for (int k = 1; k <= 4; k++) { /* v(t) = v0 - a t while it rolls */
        const double t = 0.2 * k * t_stop;
        assert_int_equal(hf_dem_run(&s, (long)(t / s.dt) - s.step, &diag), HF_OK);
        const double want = v0 - a * s.time;
        if (!(fabs(s.p.v[0] - want) < 1e-3 * v0))
            fail_msg("t = %.4f s: v = %.6f m/s, (5/7) mu_r g law %.6f m/s", s.time, s.p.v[0], want);
        assert_true(fabs(R * s.p.omega[1] - s.p.v[0]) < 1e-3 * v0); /* still rolling */
    }
    assert_int_equal(hf_dem_run(&s, (long)(1.5 * t_stop / s.dt) - s.step, &diag), HF_OK);
    const double x_stop = s.p.x[0];
    printf("rolling friction: stopped at x = %.6f m (v0^2/(2a) = %.6f m), v = %.2e m/s\n", x_stop,
           v0 * v0 / (2.0 * a), s.p.v[0]);
    assert_true(fabs(s.p.v[0]) < 1e-3 * v0);
    assert_true(fabs(x_stop - v0 * v0 / (2.0 * a)) < 2e-3 * v0 * v0 / (2.0 * a));
    assert_int_equal(hf_dem_run(&s, (long)(0.5 * t_stop / s.dt), &diag), HF_OK);
    assert_true(fabs(s.p.x[0] - x_stop) < 1e-4 * R); /* at rest: no creep, no chatter */
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_chung_ooi_stick),
        cmocka_unit_test(test_chung_ooi_sliding),
        cmocka_unit_test(test_sliding_to_rolling),
        cmocka_unit_test(test_rolling_friction),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
