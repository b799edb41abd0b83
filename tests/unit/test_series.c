/* Steady-window and error-bar tests on synthetic series whose answers are known:
 * white noise and AR(1) noise (known variance of the mean), a start-up transient and a
 * run-out at the end. Tolerances from sampling theory, with fixed seeds. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "hopperflow.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* AR(1): x_i = mu + y_i, y_i = phi y_{i-1} + e_i, e ~ N(0, s^2), started stationary. */
static void ar1(gsl_rng *rng, double *x, size_t n, double mu, double phi, double s)
{
    double y = gsl_ran_gaussian(rng, s / sqrt(1.0 - phi * phi));
    for (size_t i = 0; i < n; i++) {
        x[i] = mu + y;
        y = phi * y + gsl_ran_gaussian(rng, s);
    }
}

/* MA(1): x_i = mu + e_i + theta e_{i-1}, e ~ N(0, s^2): theta < 0 is the short-lag
 * anticorrelation of a count through a plane. */
static void ma1(gsl_rng *rng, double *x, size_t n, double mu, double theta, double s)
{
    double prev = gsl_ran_gaussian(rng, s);
    for (size_t i = 0; i < n; i++) {
        const double e = gsl_ran_gaussian(rng, s);
        x[i] = mu + e + theta * prev;
        prev = e;
    }
}

/* Coverage of the 95 % interval and the median ratio of estimated to true error, for AR(1)
 * noise with coefficient phi, or (ma) MA(1) noise with coefficient phi. */
static void check_coverage_of(int ma, double phi, size_t n, double min_cover, double lo,
                              double hi)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 12345u + (unsigned)(phi * 100) + 1000u * (unsigned)ma);
    const int reps = 300;
    double *x = malloc(n * sizeof *x), ratio[300];
    /* exact variance of the mean of n samples: of a stationary AR(1), or of an MA(1)
     * (autocovariances s^2 (1 + theta^2) at lag 0 and s^2 theta at lag 1) */
    const double s = 1.0;
    double true_err;
    if (ma) {
        const double g0 = s * s * (1.0 + phi * phi), g1 = s * s * phi;
        true_err = sqrt((n * g0 + 2.0 * (n - 1) * g1) / ((double)n * n));
    } else {
        const double var_x = s * s / (1.0 - phi * phi);
        double sum = 0.0;
        for (size_t k = 1; k < n; k++)
            sum += 2.0 * (1.0 - (double)k / n) * pow(phi, (double)k);
        true_err = sqrt(var_x * (1.0 + sum) / n);
    }
    int covered = 0;
    for (int r = 0; r < reps; r++) {
        if (ma)
            ma1(rng, x, n, 3.0, phi, s);
        else
            ar1(rng, x, n, 3.0, phi, s);
        double mean, err;
        int levels;
        assert_int_equal(hf_series_mean_stderr(x, n, &mean, &err, &levels), HF_OK);
        covered += fabs(mean - 3.0) <= 1.96 * err;
        ratio[r] = err / true_err;
    }
    qsort(ratio, reps, sizeof ratio[0], cmp_double);
    const double cover = (double)covered / reps, median = ratio[reps / 2];
    if (!(cover >= min_cover && median >= lo && median <= hi))
        fail_msg("%s %g: coverage %.3f (min %.2f), median err ratio %.3f (allowed [%g, %g])",
                 ma ? "MA(1) theta" : "AR(1) phi", phi, cover, min_cover, median, lo, hi);
    printf("%s %g, n = %zu: coverage %.3f, median estimated/true error %.3f\n",
           ma ? "MA(1) theta" : "AR(1) phi", phi, n, cover, median);
    free(x);
    gsl_rng_free(rng);
}

static void check_coverage(double phi, size_t n, double min_cover, double lo, double hi)
{
    check_coverage_of(0, phi, n, min_cover, lo, hi);
}

static void test_white_noise(void **state)
{
    (void)state;
    /* exact error for white noise. 300 replicates: the binomial spread of a 95 % coverage
     * is 1.3 %, so 0.91 is 3 sigma off. */
    check_coverage(0.0, 4096, 0.91, 0.9, 1.2);
}

static void test_anticorrelated_noise(void **state)
{
    (void)state;
    /* theta = -0.5: the finest level's naive error is sqrt(1.25/0.25) = 2.2 times the true
     * one (the largest error over the levels would report that); the blocks decorrelate at
     * coarser levels, which the level test finds */
    check_coverage_of(1, -0.5, 4096, 0.90, 0.85, 1.3);
}

static void test_correlated_noise(void **state)
{
    (void)state;
    /* phi = 0.9: the naive error would be sqrt(19) = 4.4 times too small */
    check_coverage(0.9, 8192, 0.90, 0.8, 1.35);
}

static void test_transients(void **state)
{
    (void)state;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7u);
    const size_t n = 4000;
    const double Q = 10.0, tau = 50.0, noise = 0.5;
    double *q = malloc(n * sizeof *q);
    for (size_t i = 0; i < n; i++) {
        double base = Q * (1.0 - exp(-(double)i / tau));
        if (i > n - 300) /* the hopper runs empty: the rate falls to zero */
            base *= (double)(n - i) / 300.0;
        q[i] = base + gsl_ran_gaussian(rng, noise);
    }
    hf_series_result r;
    assert_int_equal(hf_series_steady(q, n, &r), HF_OK);
    /* the transient is cut where its bias is below the noise of the mean: a few tau */
    if (!(r.start >= 2 * tau && r.start <= 10 * tau))
        fail_msg("start %zu not in [2 tau, 10 tau]", r.start);
    if (!(r.end <= n - 200 && r.end >= n - 400))
        fail_msg("end %zu not in [n - 400, n - 200]", r.end);
    if (!(fabs(r.mean - Q) <= 3.0 * r.stderr_))
        fail_msg("mean %.5g vs %.5g (stderr %.3g)", r.mean, Q, r.stderr_);
    /* white noise of 0.5 over ~3500 samples */
    const double expect = noise / sqrt((double)(r.end - r.start));
    assert_true(r.stderr_ >= 0.8 * expect && r.stderr_ <= 1.6 * expect);
    free(q);
    gsl_rng_free(rng);
}

/* Over 300 replicates of q = Q (1 + A exp(-i/tau)) + white noise: the coverage of the 95 %
 * interval, the mean of (estimate - Q)/error, the fraction flagged stationary and the mean
 * window start. */
static void overshoot_stats(double A, double tau, size_t n, unsigned seed, double *cover,
                            double *bias, double *stationary, double *start)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    const int reps = 300;
    const double Q = 10.0;
    double *q = malloc(n * sizeof *q);
    *cover = *bias = *stationary = *start = 0.0;
    for (int r = 0; r < reps; r++) {
        for (size_t i = 0; i < n; i++)
            q[i] = Q * (1.0 + A * exp(-(double)i / tau)) + gsl_ran_gaussian(rng, 2.0);
        hf_series_result s;
        assert_int_equal(hf_series_steady(q, n, &s), HF_OK);
        *cover += (fabs(s.mean - Q) <= 1.96 * s.stderr_) / (double)reps;
        *bias += (s.mean - Q) / s.stderr_ / reps;
        *stationary += s.stationary / (double)reps;
        *start += (double)s.start / reps;
    }
    free(q);
    gsl_rng_free(rng);
}

static void test_slow_overshoot(void **state)
{
    (void)state;
    /* a 20 % overshoot decaying over 150 samples in 1000, 20 % white noise a sample: MSER
     * alone keeps part of the decay (coverage 0.43, bias 2.1 errors); dropping the head
     * until the window passes the stationarity test brings these to 0.75 and 1.2. A decay
     * whose bias is about one error bar cannot be told from noise, so nominal coverage is
     * out of reach by any test. */
    double cover, bias, stat, start;
    overshoot_stats(0.2, 150.0, 1000, 99u, &cover, &bias, &stat, &start);
    printf("overshoot 0.2, tau 150: coverage %.3f, bias %.2f errors, stationary %.3f, start "
           "%.0f\n",
           cover, bias, stat, start);
    if (!(cover >= 0.65 && bias <= 1.5 && stat >= 0.95))
        fail_msg("coverage %.3f (min 0.65), bias %.2f errors (max 1.5), stationary %.3f", cover,
                 bias, stat);
}

static void test_stationary_rarely_cut(void **state)
{
    (void)state;
    /* no transient: the test at 5 % fires on about one window in twenty and its repeats
     * almost never all fire, so the window keeps nearly everything */
    double cover, bias, stat, start;
    overshoot_stats(0.0, 1.0, 1000, 5u, &cover, &bias, &stat, &start);
    printf("stationary: coverage %.3f, bias %.2f errors, stationary %.3f, start %.0f\n", cover,
           bias, stat, start);
    if (!(cover >= 0.91 && fabs(bias) <= 0.2 && stat >= 0.98 && start <= 40.0))
        fail_msg("coverage %.3f, bias %.2f, stationary %.3f, mean start %.0f of 1000", cover,
                 bias, stat, start);
}

static void test_stationary_keeps_everything(void **state)
{
    (void)state;
    /* a constant rate with no transients: nothing worth cutting, the error is zero */
    double q[256];
    for (int i = 0; i < 256; i++)
        q[i] = 2.5;
    hf_series_result r;
    assert_int_equal(hf_series_steady(q, 256, &r), HF_OK);
    assert_int_equal(r.start, 0);
    assert_int_equal(r.end, 256);
    assert_true(r.mean == 2.5 && r.stderr_ == 0.0);
}

static void test_too_short(void **state)
{
    (void)state;
    double q[20] = {0}, m, e;
    hf_series_result r;
    assert_int_equal(hf_series_steady(q, 20, &r), HF_EDOM);
    assert_int_equal(hf_series_mean_stderr(q, 20, &m, &e, NULL), HF_EDOM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_white_noise),
        cmocka_unit_test(test_correlated_noise),
        cmocka_unit_test(test_anticorrelated_noise),
        cmocka_unit_test(test_transients),
        cmocka_unit_test(test_slow_overshoot),
        cmocka_unit_test(test_stationary_rarely_cut),
        cmocka_unit_test(test_stationary_keeps_everything),
        cmocka_unit_test(test_too_short),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
