/* Hemisphere volume fractions and disc overlaps against closed forms and an exact
 * integral identity. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "cases/measure.h"

#include <math.h>

static void expect_rel(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol * fabs(want)))
        fail_msg("%s: got %.15g want %.15g (rel %.3g > %.3g)", what, got, want,
                 fabs(got - want) / fabs(want), tol);
}

static void test_disc_overlap(void **state)
{
    (void)state;
    assert_true(hf_measure_disc_overlap(1, 1, 2.0) == 0.0);
    expect_rel(hf_measure_disc_overlap(1, 3, 1.5), M_PI, 1e-15, "contained");
    /* two unit discs one radius apart: 2 pi/3 - sqrt(3)/2 */
    expect_rel(hf_measure_disc_overlap(1, 1, 1), 2 * M_PI / 3 - sqrt(3) / 2, 1e-14, "lens");
    /* continuous at internal tangency */
    expect_rel(hf_measure_disc_overlap(1, 2, 1 - 1e-9), M_PI, 1e-8, "tangent inside");
    assert_true(hf_measure_disc_overlap(1, 2, 3 - 1e-12) < 1e-10);
}

/* lens volume of two balls (radii R, a) whose centres are d apart */
static double lens(double R, double a, double d)
{
    return M_PI * pow(R + a - d, 2) * (d * d + 2 * d * a - 3 * a * a + 2 * d * R + 6 * a * R -
                                        3 * R * R) /
           (12 * d);
}

static void test_sphere_in_hemisphere(void **state)
{
    (void)state;
    const double c[3] = {0.1, -0.2, 0.3}, R = 1.0, a = 0.05, full = 4.0 / 3.0 * M_PI * a * a * a;
    double p[3] = {0.1, -0.2, 0.8};
    expect_rel(hf_measure_sphere_in_hemisphere(p, a, c, R), full, 0, "inside");
    p[2] = 0.3 - 0.06;
    assert_true(hf_measure_sphere_in_hemisphere(p, a, c, R) == 0.0);
    /* centred on the base plane, well inside the rim: exactly half */
    p[0] = 0.3;
    p[2] = 0.3;
    expect_rel(hf_measure_sphere_in_hemisphere(p, a, c, R), 0.5 * full, 1e-9, "half");
    /* centred on the curved surface, away from the plane: the sphere-sphere lens */
    const double th = 0.9;
    p[0] = c[0] + R * sin(th);
    p[1] = c[1];
    p[2] = c[2] + R * cos(th);
    expect_rel(hf_measure_sphere_in_hemisphere(p, a, c, R), lens(R, a, R), 1e-9, "lens R");
    p[0] = c[0] + (R + 0.7 * a) * sin(th);
    p[2] = c[2] + (R + 0.7 * a) * cos(th);
    expect_rel(hf_measure_sphere_in_hemisphere(p, a, c, R), lens(R, a, R + 0.7 * a), 1e-9,
               "lens outside");
    /* a sphere that swallows the hemisphere returns its volume */
    double big[3] = {0.1, -0.2, 0.3};
    expect_rel(hf_measure_sphere_in_hemisphere(big, 3.0, c, R), 2.0 / 3.0 * M_PI, 1e-9,
               "swallowed");
}

/* Fubini: the integral over all centres p of V(p) is (4/3 pi a^3) (2/3 pi R^3). A lattice of
 * centres of spacing h approximates it; the lattice sum of a function with kinks converges as
 * h^2 (measured: 5.8e-4 at h = a/2, 7.4e-5 at a/4), so h = a/3 must be within 1e-3. This exercises every cut configuration, the rim
 * included. */
static void test_partition_identity(void **state)
{
    (void)state;
    const double c[3] = {0, 0, 0}, R = 1.0, a = 0.15, h = a / 3.0;
    double sum = 0.0;
    const int n = (int)ceil((R + a) / h) + 1;
    for (int i = -n; i <= n; i++)
        for (int j = -n; j <= n; j++)
            for (int k = -4; k <= n; k++) {
                double p[3] = {(i + 0.37) * h, (j + 0.21) * h, (k + 0.13) * h};
                sum += hf_measure_sphere_in_hemisphere(p, a, c, R);
            }
    expect_rel(sum * h * h * h, 4.0 / 3.0 * M_PI * a * a * a * 2.0 / 3.0 * M_PI * R * R * R,
               1e-3, "partition");
}

static void test_profile(void **state)
{
    (void)state;
    hf_profile pr;
    hf_profile_init(&pr, 2.0, 4);
    hf_profile_add(&pr, 0.1, 1.0);
    hf_profile_add(&pr, 0.2, 3.0);
    hf_profile_add(&pr, 1.9, 5.0);
    hf_profile_add(&pr, 2.5, 7.0); /* outside: ignored */
    assert_true(hf_profile_mean(&pr, 0) == 2.0);
    assert_true(isnan(hf_profile_mean(&pr, 1)));
    assert_true(hf_profile_mean(&pr, 3) == 5.0);
    assert_true(hf_profile_centre(&pr, 0) == 0.25);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_disc_overlap),
        cmocka_unit_test(test_sphere_in_hemisphere),
        cmocka_unit_test(test_partition_identity),
        cmocka_unit_test(test_profile),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
