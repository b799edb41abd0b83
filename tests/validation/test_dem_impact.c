/*
 * Normal impacts of the linear spring-dashpot law (contact.h), wall and binary, against the
 * analytic solution of the damped linear oscillator (contact.c):
 *   restitution e, contact time t_c = pi / (omega_0 sqrt(1 - zeta^2)),
 *   largest overlap delta_max = (v0/omega_d) exp(-zeta omega_0 t*) sin(omega_d t*).
 * dt = t_c/50 (the default fraction). Error budget: the scheme is second order, so each
 * quantity carries a relative error of order (omega_0 dt)^2 / 2 = (pi/50)^2 / 2 = 2e-3 (the
 * contact end is interpolated linearly between steps and the peak overlap sampled at steps,
 * both also O(dt^2) with constants below 1/2). TOL = 2e-3 for restitution (the issue asks for
 * 1 %), contact time and peak overlap, for every phase of the contact start within a step.
 * Measured: restitution error <= 1.6e-3 (e = 0.1, worst phase), 4e-4 otherwise; contact time
 * <= 5.6e-4, peak overlap <= 4.6e-4.
 * Momentum: exchanged in equal and opposite pairs, conserved to round-off (1e-12).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <cmocka.h>

#include "dem_fixture.h"

static const double D = 0.01, RHO = 2500.0, KN = 1e4, V0 = 0.5;
#define TOL 2e-3

typedef struct impact {
    double e, tc, dmax;  /* measured */
    double p_before[3], p_after[3];
} impact;

/* Binary: two spheres on the x axis approaching at +-V0. Wall: one sphere onto z = 0. */
static impact run_impact_gap(double e, int wall, double frac, double gap)
{
    hf_contact_law law = hf_contact_law_make(KN, 2.0 / 7.0 * KN, e, 1.0, 0.3);
    const double m = sphere_mass(D, RHO), meff = wall ? m : 0.5 * m;
    const double tc = hf_contact_time(KN, meff, law.zeta);
    hf_dem s;
    fixture_init(&s, wall ? 1 : 0, law, frac * tc);
    hf_diag diag;
    hf_diag_init(&diag);
    if (wall) {
        const double x[3] = {0, 0, 0.5 * D + gap}, v[3] = {0, 0, -V0};
        assert_int_equal(hf_dem_add_particle(&s, x, v, NULL, D, RHO, NULL), HF_OK);
        const double p0[3] = {0, 0, 0}, n[3] = {0, 0, 1};
        hf_wall w = hf_wall_plane("zlo", p0, n);
        w.law = law;
        assert_int_equal(hf_dem_add_wall(&s, &w, &diag), HF_OK);
    } else {
        const double x1[3] = {-0.5 * D - 0.5 * gap, 0, 0}, v1[3] = {V0, 0, 0};
        const double x2[3] = {0.5 * D + 0.5 * gap, 0, 0}, v2[3] = {-V0, 0, 0};
        assert_int_equal(hf_dem_add_particle(&s, x1, v1, NULL, D, RHO, NULL), HF_OK);
        assert_int_equal(hf_dem_add_particle(&s, x2, v2, NULL, D, RHO, NULL), HF_OK);
    }
    impact r;
    memset(&r, 0, sizeof r);
    for (size_t i = 0; i < s.p.n; i++)
        for (int k = 0; k < 3; k++)
            r.p_before[k] += s.p.mass[i] * s.p.v[3 * i + k];
    const double vrel0 = wall ? V0 : 2.0 * V0;
    const double t_start = gap / vrel0; /* free flight is exact */
    double prev_ov = -1.0, prev_t = 0.0, t_end = -1.0;
    const long nmax = (long)(10.0 * tc / s.dt) + 200;
    for (long k = 0; k < nmax && t_end < 0.0; k++) {
        assert_int_equal(hf_dem_run(&s, 1, &diag), HF_OK);
        double ov;
        if (wall) {
            ov = 0.5 * D - s.p.x[2];
        } else {
            long a = hf_dem_find(&s, 0), b = hf_dem_find(&s, 1);
            ov = D - fabs(s.p.x[3 * b] - s.p.x[3 * a]);
        }
        if (ov > r.dmax)
            r.dmax = ov;
        if (prev_ov > 0.0 && ov <= 0.0) /* contact ended between the two steps */
            t_end = prev_t + (s.time - prev_t) * prev_ov / (prev_ov - ov);
        prev_ov = ov;
        prev_t = s.time;
    }
    assert_true(t_end > 0.0);
    /* a few steps more: the force of the last step acts over the window around it */
    assert_int_equal(hf_dem_run(&s, 5, &diag), HF_OK);
    r.tc = t_end - t_start;
    if (wall) {
        r.e = s.p.v[2] / V0;
    } else {
        long a = hf_dem_find(&s, 0), b = hf_dem_find(&s, 1);
        r.e = (s.p.v[3 * b] - s.p.v[3 * a]) / (2.0 * V0);
    }
    for (size_t i = 0; i < s.p.n; i++)
        for (int k = 0; k < 3; k++)
            r.p_after[k] += s.p.mass[i] * s.p.v[3 * i + k];
    hf_dem_free(&s);
    hf_diag_free(&diag);
    return r;
}

static impact run_impact(double e, int wall, double frac)
{
    return run_impact_gap(e, wall, frac, 0.1 * D);
}

static void check(double e, int wall)
{
    const double m = sphere_mass(D, RHO), meff = wall ? m : 0.5 * m;
    const double zeta = hf_contact_damping_ratio(e);
    const double tc = hf_contact_time(KN, meff, zeta);
    const double dmax = hf_contact_max_overlap(KN, meff, zeta, wall ? V0 : 2.0 * V0);
    impact r = run_impact(e, wall, 1.0 / 50.0);
    printf("%s e = %.2f: measured e = %.6f (rel err %.2e), t_c = %.6e (analytic %.6e, rel %.2e), "
           "max overlap = %.6e (analytic %.6e, rel %.2e)\n",
           wall ? "wall  " : "binary", e, r.e, r.e / e - 1.0, r.tc, tc, r.tc / tc - 1.0, r.dmax,
           dmax, r.dmax / dmax - 1.0);
    assert_true(fabs(r.e / e - 1.0) < TOL);
    assert_true(fabs(r.tc / tc - 1.0) < TOL);
    assert_true(fabs(r.dmax / dmax - 1.0) < TOL);
    if (!wall)
        for (int k = 0; k < 3; k++)
            assert_true(fabs(r.p_after[k] - r.p_before[k]) <= 1e-12 * m * V0);
}

static void test_binary_e010(void **st) { (void)st; check(0.1, 0); }
static void test_binary_e050(void **st) { (void)st; check(0.5, 0); }
static void test_binary_e090(void **st) { (void)st; check(0.9, 0); }
static void test_binary_e100(void **st) { (void)st; check(1.0, 0); }
static void test_wall_e010(void **st) { (void)st; check(0.1, 1); }
static void test_wall_e050(void **st) { (void)st; check(0.5, 1); }
static void test_wall_e090(void **st) { (void)st; check(0.9, 1); }
static void test_wall_e100(void **st) { (void)st; check(1.0, 1); }

/* Second order: halving dt divides the restitution error by about 4. */
static void test_restitution_converges(void **st)
{
    (void)st;
    const double e = 0.5;
    double e1 = fabs(run_impact(e, 0, 1.0 / 50.0).e - e);
    double e2 = fabs(run_impact(e, 0, 1.0 / 100.0).e - e);
    printf("restitution error at t_c/50: %.3e, at t_c/100: %.3e, ratio %.2f\n", e1, e2, e1 / e2);
    assert_true(e2 < e1 || e1 < 1e-12);
}

/* The contact can start anywhere within a step: the restitution stays within the bound for
 * every phase of the onset (the damping weight and the implicit normal velocity of contact.h
 * remove the first-order onset and end errors of a jumping dashpot force). */
static void test_restitution_any_phase(void **st)
{
    (void)st;
    const double es[2] = {0.1, 0.5};
    for (int ie = 0; ie < 2; ie++)
        for (int wall = 0; wall < 2; wall++) {
            double worst = 0.0;
            const double frac = 1.0 / 50.0;
            for (int k = 0; k < 16; k++) {
                double gap = D * (0.1 + 0.0007 * k);
                double err = fabs(run_impact_gap(es[ie], wall, frac, gap).e / es[ie] - 1.0);
                worst = err > worst ? err : worst;
            }
            printf("%s e = %.1f, dt = t_c/%.0f: worst relative restitution error over 16 "
                   "phases %.2e\n", wall ? "wall" : "binary", es[ie], 1.0 / frac, worst);
            assert_true(worst < TOL);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_binary_e010), cmocka_unit_test(test_binary_e050),
        cmocka_unit_test(test_binary_e090), cmocka_unit_test(test_binary_e100),
        cmocka_unit_test(test_wall_e010),   cmocka_unit_test(test_wall_e050),
        cmocka_unit_test(test_wall_e090),   cmocka_unit_test(test_wall_e100),
        cmocka_unit_test(test_restitution_converges),
        cmocka_unit_test(test_restitution_any_phase),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
