/*
 * Theory tests: against 25-digit reference values (tests/data/theory_reference.csv, made by
 * tools/gen_theory_reference.py with mpmath at 80 digits) and against the analytic limits.
 *
 * Tolerances: v(a) is one Newton-polished root, so a few ulp (1e-15 relative); the closed form
 * (C2)/(C1) adds a few operations on v (2e-15); the quadrature is asked for 1e-14 relative.
 * The issue asks for 1e-10; we hold the code to what the analysis says it can do.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "hopperflow.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct ref_row {
    char kind[64];
    double x, value;
} ref_row;

static ref_row rows[512];
static int n_rows;

static int load_reference(void **state)
{
    (void)state;
    FILE *f = fopen(HF_TEST_DATA "/theory_reference.csv", "r");
    assert_non_null(f);
    char line[256];
    n_rows = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || !strncmp(line, "kind,", 5))
            continue;
        char *c1 = strchr(line, ','), *c2 = c1 ? strchr(c1 + 1, ',') : NULL;
        assert_non_null(c2);
        *c1 = '\0';
        size_t len = strlen(line);
        assert_true(len < sizeof rows[n_rows].kind);
        memcpy(rows[n_rows].kind, line, len + 1);
        rows[n_rows].x = strtod(c1 + 1, NULL);
        rows[n_rows].value = strtod(c2 + 1, NULL);
        n_rows++;
        assert_true(n_rows < 512);
    }
    fclose(f);
    return 0;
}

static double rel(double a, double b) { return fabs(a - b) / fabs(b); }

static void expect_rel(double got, double want, double tol, const char *what, double x)
{
    double e = rel(got, want);
    if (!(e <= tol))
        fail_msg("%s at %.17g: got %.17g want %.17g rel err %.3g > %.3g", what, x, got, want, e,
                 tol);
}

static void test_lambert_v_reference(void **state)
{
    (void)state;
    int n = 0;
    for (int i = 0; i < n_rows; i++)
        if (!strcmp(rows[i].kind, "v")) {
            expect_rel(hf_theory_lambert_v(rows[i].x), rows[i].value, 1e-15, "v(a)", rows[i].x);
            n++;
        }
    assert_true(n >= 20);
}

static void test_lambert_v_identity(void **state)
{
    (void)state;
    /* v solves -ln(1-v) - v = a; check the defining relation of W too where it is well posed */
    for (double a = 0.6; a < 30; a *= 1.37) {
        double v = hf_theory_lambert_v(a), w = v - 1.0;
        /* w = v - 1 inherits v's rounding, ulp(1)/|w| relative */
        expect_rel(w * exp(w), -exp(-1.0 - a), 1e-15 + 2.3e-16 / fabs(w), "w e^w", a);
    }
    assert_true(hf_theory_lambert_v(0.0) == 0.0);
    assert_true(isnan(hf_theory_lambert_v(-1e-3)));
    assert_true(hf_theory_lambert_v(1e300) == 1.0);
}

static void test_bracket_reference(void **state)
{
    (void)state;
    int n = 0;
    for (int i = 0; i < n_rows; i++) {
        if (strcmp(rows[i].kind, "I"))
            continue;
        double k = rows[i].x, quad;
        assert_int_equal(hf_theory_bracket_quad(k, &quad), HF_OK);
        double closed = hf_theory_bracket_closed(k);
        expect_rel(closed, rows[i].value, 2e-15, "Eq. (26) bracket", k);
        expect_rel(quad, rows[i].value, 1e-13, "Eq. (25) bracket", k);
        expect_rel(quad, closed, 1e-13, "Eq. (25) vs Eq. (26)", k);
        n++;
    }
    /* the range: every k from 1e-14 to 1e4 */
    assert_true(n >= 70);
}

static void test_bracket_limits(void **state)
{
    (void)state;
    /* St -> infinity: I = (4 sqrt 2 / 5) sqrt(k) (1 - (25/36) sqrt(2k)/... ): the first
     * correction is -5/(9 sqrt 2) sqrt(k) (relative); the next is O(k). */
    for (double k = 1e-14; k < 1e-4; k *= 10) {
        double lead = 4.0 * sqrt(2.0) / 5.0 * sqrt(k);
        double dev = hf_theory_bracket_closed(k) / lead - 1.0;
        double corr = -5.0 / (9.0 * sqrt(2.0)) * sqrt(k);
        if (!(fabs(dev - corr) <= k + 4e-16))
            fail_msg("small-k limit at k=%g: dev %.6g vs %.6g", k, dev, corr);
    }
    /* St -> 0: I = 1 - 5/(6 k^2) + O(exp(-k)) */
    for (double k = 100; k <= 1e4; k *= 10) {
        double one_minus = 1.0 - hf_theory_bracket_closed(k);
        expect_rel(one_minus, 5.0 / (6.0 * k * k), 1e-6, "large-k limit", k);
    }
    /* Q_gas <= min(Q_beverloo, Q_terminal): I <= 1 and I <= (4 sqrt 2/5) sqrt(k) */
    for (double k = 1e-14; k <= 1e4; k *= 1.1) {
        double I = hf_theory_bracket_closed(k);
        assert_true(I > 0.0);
        assert_true(I <= 1.0);
        assert_true(I <= 4.0 * sqrt(2.0) / 5.0 * sqrt(k));
    }
}

static void eval_scale(double s, hf_theory_result *r)
{
    hf_config cfg;
    hf_diag diag;
    hf_diag_init(&diag);
    hf_config_init(&cfg);
    cfg.run.scale = s;
    assert_int_equal(hf_config_validate(&cfg, &diag), HF_OK);
    assert_int_equal(diag.n_errors, 0);
    hf_theory_params p;
    hf_theory_params_from_config(&cfg, &p);
    assert_int_equal(hf_theory_evaluate(&p, r), HF_OK);
    hf_diag_free(&diag);
}

static void test_table1_reference(void **state)
{
    (void)state;
    int n = 0;
    for (int i = 0; i < n_rows; i++) {
        const ref_row *row = &rows[i];
        if (!strcmp(row->kind, "v") || !strcmp(row->kind, "I"))
            continue;
        hf_theory_result r;
        eval_scale(row->x, &r);
        double got = NAN;
        if (!strcmp(row->kind, "Q_beverloo"))
            got = r.Q_beverloo;
        else if (!strcmp(row->kind, "Q_gas"))
            got = r.Q_gas;
        else if (!strcmp(row->kind, "Q_terminal"))
            got = r.Q_terminal;
        else if (!strcmp(row->kind, "Q_crewdson"))
            got = r.Q_crewdson;
        else if (!strcmp(row->kind, "Q_altenkirch_m1"))
            got = r.Q_altenkirch[0];
        else if (!strcmp(row->kind, "Q_altenkirch_0"))
            got = r.Q_altenkirch[1];
        else if (!strcmp(row->kind, "Q_altenkirch_p1"))
            got = r.Q_altenkirch[2];
        else if (!strcmp(row->kind, "stokes_number"))
            got = r.stokes;
        else if (!strcmp(row->kind, "k"))
            got = r.k;
        else
            fail_msg("unknown kind %s", row->kind);
        /* a chain of ~10 floating operations on the inputs, plus the bracket */
        expect_rel(got, row->value, 1e-13, row->kind, row->x);
        if (!strcmp(row->kind, "Q_gas"))
            expect_rel(r.Q_gas_closed, row->value, 1e-13, "Q_gas closed form", row->x);
        n++;
    }
    assert_int_equal(n, 90);
}

static void test_limits_dimensional(void **state)
{
    (void)state;
    /* large particles: the gas law is Beverloo; tiny particles: the terminal rate */
    hf_theory_result big, small;
    eval_scale(1.0, &big);
    eval_scale(1e-4, &small);
    assert_true(big.stokes > 1e4);
    expect_rel(big.Q_gas, big.Q_beverloo, 2.0 * sqrt(big.k), "St->inf Q_gas/Q_bev", 1.0);
    assert_true(small.stokes < 0.1);
    expect_rel(small.Q_gas, small.Q_terminal, 1.0 / (small.k * small.k), "St->0 Q_gas/Q_t",
               1e-4);
    /* beverloo_c exactly pi/5 by default */
    hf_config cfg;
    hf_config_init(&cfg);
    assert_true(cfg.theory.beverloo_c == M_PI / 5.0);
}

static void test_profiles(void **state)
{
    (void)state;
    /* Eq. (24)/sqrt(2k) -> Eq. (13) nondimensional as k -> 0; -> flat 1 as k -> infinity */
    for (double r = 0.0; r < 1.0; r += 0.05) {
        double k = 1e-12;
        double free = hf_theory_profile_free(r);
        expect_rel(hf_theory_profile_drag(k, r) / sqrt(2.0 * k), free, 1e-5, "profile k->0", r);
        if (r < 0.9)
            expect_rel(hf_theory_profile_drag(1e4, r), 1.0, 1e-12, "profile k->inf", r);
    }
    assert_true(hf_theory_profile_free(1.0) == 0.0);
    assert_true(hf_theory_profile_drag(1.0, 1.0) == 0.0);
    double prev = 2.0;
    for (double r = 0.0; r <= 1.0; r += 0.01) {
        double v = hf_theory_profile_drag(1.0, r);
        assert_true(v < prev);
        prev = v;
    }
    /* the flow rate is the profile integrated over the outlet: 2 int_0^1 r v dr = I(k) */
    for (double k = 0.01; k < 1000; k *= 10) {
        const int n = 20000; /* midpoint rule in t, r = 1 - t^2 removes the edge singularity */
        double sum = 0.0;
        for (int i = 0; i < n; i++) {
            double t = (i + 0.5) / n, r = 1.0 - t * t;
            sum += 2.0 * r * hf_theory_profile_drag(k, r) * 2.0 * t / n;
        }
        expect_rel(sum, hf_theory_bracket_closed(k), 1e-6, "profile integral", k);
    }
}

static void test_altenkirch(void **state)
{
    (void)state;
    const double beta = M_PI / 4.0, c = cos(beta);
    /* gamma = 0: C = (pi/6) (1 - cos^(3/2) beta) / sin^(5/2) beta */
    expect_rel(hf_theory_altenkirch_C(0.0, beta),
               M_PI / 6.0 * (1.0 - pow(c, 1.5)) / pow(sin(beta), 2.5), 1e-15, "gamma=0", 0);
    /* moderate |gamma|, either sign: the stable form equals the printed one */
    for (double g = -3.0; g < 3.0; g = g < 0 ? (g < -0.01 ? g / 2.0 : 0.01) : g * 2.0) {
        double printed = M_PI / 6.0 *
                         (pow(g * g + 1, 1.5) - pow(g * g + c, 1.5) + 1.5 * g * (c - 1.0)) /
                         pow(sin(beta), 2.5);
        expect_rel(hf_theory_altenkirch_C(g, beta), printed, 1e-13, "Eq. (6)", g);
    }
    /* large gamma: C -> (pi/6)(3/8)(1 - c^2)/gamma / sin^(5/2) beta */
    double g = 1e6;
    expect_rel(hf_theory_altenkirch_C(g, beta),
               M_PI / 6.0 * 0.375 * (1.0 - c * c) / g / pow(sin(beta), 2.5), 1e-6, "large gamma",
               g);
}

static void test_crewdson(void **state)
{
    (void)state;
    hf_theory_result r;
    hf_config cfg;
    hf_config_init(&cfg);
    hf_diag diag;
    hf_diag_init(&diag);
    for (double s = 1e-4; s <= 1.0; s *= 10) {
        cfg.run.scale = s;
        assert_int_equal(hf_config_validate(&cfg, &diag), HF_OK);
        hf_theory_params p;
        hf_theory_params_from_config(&cfg, &p);
        assert_int_equal(hf_theory_evaluate(&p, &r), HF_OK);
        /* the root satisfies Q = C0 D_B^(5/2) sqrt(rho_b^2 g - a Q) */
        double eps = p.voidage, om = 1.0 - cos(p.beta);
        double a = 2 * p.K * p.eta * (1 - eps) /
                   (M_PI * eps * eps * p.d * p.d * p.D0 * p.D0 * om *
                    (eps * (1 - eps) + p.c * (3 - eps)));
        double rhs = p.C * pow(r.D_B, 2.5) * sqrt(p.rho_b * p.rho_b * p.g - a * r.Q_crewdson);
        expect_rel(r.Q_crewdson, rhs, 1e-9, "Crewdson root", s);
        assert_true(r.Q_crewdson <= r.Q_beverloo);
    }
    hf_diag_free(&diag);
}

static void test_domain(void **state)
{
    (void)state;
    hf_theory_params p = {.D0 = 0.05, .d = 0.0625, .k_beverloo = 1.5, .rho_p = 2700,
                          .rho_b = 1512, .voidage = 0.44, .eta = 1.8e-5, .g = 9.8,
                          .alpha = -1, .K = 180, .beta = M_PI / 4, .c = 0.025, .C = M_PI / 5};
    hf_theory_result r;
    assert_int_equal(hf_theory_evaluate(&p, &r), HF_EDOM);
    p.D0 = 1.0;
    assert_int_equal(hf_theory_evaluate(&p, &r), HF_OK);
    p.alpha = 1.0; /* 1 - alpha (1-eps)/eps < 0 */
    assert_int_equal(hf_theory_evaluate(&p, &r), HF_EDOM);
    double I;
    assert_int_equal(hf_theory_bracket_quad(0.0, &I), HF_EDOM);
    assert_true(isnan(hf_theory_bracket_closed(-1.0)));
}

/* The hopper-angle factor (Rose & Tanaka): 1 for the flat base and for every hopper at or
 * beyond the stagnant zone's angle (continuous there), (tan beta / tan theta)^0.35 steeper:
 * at beta = 45 deg, theta = 30 deg gives 3^(0.175) and theta = 20 deg 1.42430...;
 * increasing as the cone steepens; and the evaluation carries it into Q_beverloo_hopper. */
static void test_hopper_angle(void **state)
{
    (void)state;
    const double deg = M_PI / 180.0, b = 45.0 * deg;
    assert_true(hf_theory_hopper_angle_factor(90.0 * deg, b) == 1.0);
    assert_true(hf_theory_hopper_angle_factor(60.0 * deg, b) == 1.0);
    assert_true(fabs(hf_theory_hopper_angle_factor(45.0 * deg - 1e-9, b) - 1.0) < 1e-8);
    assert_true(fabs(hf_theory_hopper_angle_factor(30.0 * deg, b) - pow(3.0, 0.175)) < 1e-14);
    const double f20 = pow(1.0 / tan(20.0 * deg), 0.35);
    assert_true(fabs(hf_theory_hopper_angle_factor(20.0 * deg, b) - f20) < 1e-14);
    assert_true(fabs(f20 - 1.4243835) < 1e-7);
    double last = 1.0;
    for (double t = 44.0; t >= 5.0; t -= 1.0) {
        const double f = hf_theory_hopper_angle_factor(t * deg, b);
        assert_true(f > last);
        last = f;
    }
    hf_config cfg;
    hf_config_init(&cfg);
    cfg.hopper.cone_half_angle = 20.0;
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_config_validate(&cfg, &diag), HF_OK);
    hf_diag_free(&diag);
    hf_theory_params p;
    hf_theory_params_from_config(&cfg, &p);
    hf_theory_result r;
    assert_int_equal(hf_theory_evaluate(&p, &r), HF_OK);
    assert_true(fabs(r.F_hopper - f20) < 1e-14);
    assert_true(fabs(r.Q_beverloo_hopper - f20 * r.Q_beverloo) < 1e-12 * r.Q_beverloo);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lambert_v_reference), cmocka_unit_test(test_lambert_v_identity),
        cmocka_unit_test(test_bracket_reference),   cmocka_unit_test(test_bracket_limits),
        cmocka_unit_test(test_table1_reference),    cmocka_unit_test(test_limits_dimensional),
        cmocka_unit_test(test_profiles),            cmocka_unit_test(test_altenkirch),
        cmocka_unit_test(test_crewdson),            cmocka_unit_test(test_domain),
        cmocka_unit_test(test_hopper_angle),
    };
    return cmocka_run_group_tests(tests, load_reference, NULL);
}
