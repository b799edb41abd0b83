/*
 * Steady-state analysis of a sampled rate, for the discharge measurement (issue 4).
 *
 * Input: a rate series q_i (for example the mass crossing the measurement plane in each
 * sampling interval divided by the interval), uniformly sampled.
 *
 * 1. Start-up transient: MSER-5 (White 1997; White, Cobb & Spratt 2000). Average the series
 *    in batches of 5, b_j, j = 0..m-1, and choose the truncation point d in [0, m/2] that
 *    minimises  MSER(d) = sum_{j>=d} (b_j - mean_d)^2 / (m - d)^2,
 *    i.e. the squared standard error of the mean of what is kept, which balances bias (an
 *    early d keeps the transient) against variance (a late d discards data).
 * 2. End transient (the hopper running empty): the same rule applied to the series reversed
 *    over what step 1 kept. Steps 1 and 2 alternate until the window stops moving, since
 *    each end's transient inflates the variance that the other end's rule sees.
 * 3. Mean over the window and its standard error by blocking (Flyvbjerg & Petersen 1989):
 *    pair neighbouring samples repeatedly; at each level l with n_l blocks the naive
 *    error is sqrt(var_l / (n_l - 1)), right once the blocks are longer than the
 *    correlation time. Where the blocks decorrelate is found by Jonsson's test (Phys. Rev.
 *    E 98, 043304, 2018): with r_i the lag-1 autocorrelation of the blocks at level i, the
 *    statistic M_j = sum_{i >= j} n_i r_i^2 is chi^2 with (levels from j on) degrees of
 *    freedom when the blocks from level j on are uncorrelated; j is the first level with at
 *    least HF_SERIES_MIN_BLOCKS blocks where M_j is below its 99 % quantile. We report the
 *    largest error over the levels from j on that keep HF_SERIES_MIN_BLOCKS blocks (from
 *    level 0 when none passes): conservative where the error still grows past j (positive
 *    correlation, AR(1): the test alone would accept a level early and understate it by
 *    about 15 %), without the finest levels where short-lag correlations are negative, as
 *    for the count of particles through a plane: there the finest level's error is the
 *    largest (a rate series of the default hopper: 2.0 % at the finest level, 1.3-1.4 % on
 *    the plateau), and the largest over all levels would double the run needed.
 * 4. Stationarity (Heidelberger & Welch 1983, with Schruben's 1982 test): MSER balances the
 *    bias of a transient against the noise of the mean, so a slow decay (the hopper's
 *    start-up overshoot) can survive into the window. The cumulative sums of the window's
 *    deviations from its mean, scaled by sqrt(n S0) (S0 = n var(mean), the spectral density
 *    at zero, from the second half of the window by blocking), tend to a Brownian bridge
 *    when the window is stationary; the Cramer-von Mises statistic W = (1/n) sum_k B_k^2
 *    then exceeds 0.4614 with probability 5 %. If it does, the first 10 %, 20 %, ... 50 %
 *    of the window are dropped in turn until the test passes; when none passes the MSER
 *    window is kept and flagged not stationary.
 */
#include "hopperflow.h"

#include <gsl/gsl_cdf.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MSER_BATCH 5
#define CVM_CRITICAL_95 0.46136 /* P(W > 0.46136) = 5 % for the Brownian bridge */

/* MSER truncation (in samples) of x[0..n): 0 when there are too few batches to judge. */
static size_t mser_truncation(const double *x, size_t n, int reversed)
{
    const size_t m = n / MSER_BATCH;
    if (m < 4)
        return 0;
    double *b = malloc(m * sizeof *b);
    if (!b)
        return 0;
    for (size_t j = 0; j < m; j++) {
        double s = 0.0;
        for (size_t i = 0; i < MSER_BATCH; i++) {
            size_t k = j * MSER_BATCH + i;
            s += reversed ? x[n - 1 - k] : x[k];
        }
        b[j] = s / MSER_BATCH;
    }
    /* suffix sums give every MSER(d) in one pass from the end */
    double best = HUGE_VAL;
    size_t best_d = 0;
    double sum = 0.0, sum2 = 0.0;
    for (size_t j = m; j-- > 0;) {
        sum += b[j];
        sum2 += b[j] * b[j];
        const size_t d = j, kept = m - d;
        if (d > m / 2 || kept < 2)
            continue;
        const double mean = sum / kept;
        double ss = sum2 - kept * mean * mean;
        if (ss < 0.0)
            ss = 0.0;
        const double mser = ss / ((double)kept * (double)kept);
        if (mser <= best) { /* <=: prefer the earliest d among ties */
            best = mser;
            best_d = d;
        }
    }
    free(b);
    return best_d * MSER_BATCH;
}

hf_status hf_series_mean_stderr(const double *x, size_t n, double *mean, double *stderr_,
                                int *levels)
{
    if (n < 2 * HF_SERIES_MIN_BLOCKS)
        return HF_EDOM;
    enum { MAX_LEVELS = 64 };
    double *w = malloc(n * sizeof *w);
    if (!w)
        return HF_ENOMEM;
    memcpy(w, x, n * sizeof *w);
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += x[i];
    *mean = s / n;
    /* per level: the naive error and n r^2, r the lag-1 autocorrelation of the blocks */
    double err[MAX_LEVELS], nr2[MAX_LEVELS];
    size_t nb[MAX_LEVELS];
    int lev = 0;
    for (size_t nl = n; nl >= 2 && lev < MAX_LEVELS; nl /= 2) {
        double m = 0.0, v = 0.0, c = 0.0;
        for (size_t i = 0; i < nl; i++)
            m += w[i];
        m /= nl;
        for (size_t i = 0; i < nl; i++)
            v += (w[i] - m) * (w[i] - m);
        for (size_t i = 0; i + 1 < nl; i++)
            c += (w[i] - m) * (w[i + 1] - m);
        v /= nl;
        c /= nl;
        err[lev] = sqrt(v / (nl - 1));
        nr2[lev] = v > 0.0 ? (double)nl * (c / v) * (c / v) : 0.0;
        nb[lev] = nl;
        lev++;
        for (size_t i = 0; i < nl / 2; i++)
            w[i] = 0.5 * (w[2 * i] + w[2 * i + 1]);
    }
    free(w);
    /* levels with enough blocks; the first that passes the test; the largest error from
     * there on (from level 0 when none passes) */
    int used = 0, first = -1;
    while (used < lev && nb[used] >= HF_SERIES_MIN_BLOCKS)
        used++;
    for (int j = 0; j < used && first < 0; j++) {
        double M = 0.0;
        for (int i = j; i < lev; i++)
            M += nr2[i];
        if (M < gsl_cdf_chisq_Pinv(0.99, (double)(lev - j)))
            first = j;
    }
    double e = 0.0;
    for (int j = first >= 0 ? first : 0; j < used; j++)
        e = err[j] > e ? err[j] : e;
    *stderr_ = e;
    if (levels)
        *levels = used;
    return HF_OK;
}

/* Schruben's Cramer-von Mises statistic of x[0..n) (step 4 above); 0 when the second
 * half has no variance. */
static hf_status cvm_statistic(const double *x, size_t n, double *W)
{
    const size_t h = n / 2;
    double mean, err;
    hf_status st = hf_series_mean_stderr(x + h, n - h, &mean, &err, NULL);
    if (st != HF_OK)
        return st;
    const double S0 = (double)(n - h) * err * err;
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m += x[i];
    m /= n;
    double S = 0.0, w = 0.0;
    for (size_t i = 0; i < n; i++) {
        S += x[i] - m;
        w += S * S;
    }
    *W = S0 > 0.0 ? w / ((double)n * (double)n * S0) : 0.0;
    return HF_OK;
}

hf_status hf_series_steady(const double *q, size_t n, hf_series_result *r)
{
    memset(r, 0, sizeof *r);
    if (n < 4 * HF_SERIES_MIN_BLOCKS)
        return HF_EDOM;
    /* each end's transient inflates the variance that the other end's rule sees, so
     * alternate until the window stops moving (two or three passes in practice) */
    size_t start = 0, end = n;
    for (int pass = 0; pass < 8; pass++) {
        const size_t s = mser_truncation(q, end, 0);
        const size_t e = n - mser_truncation(q + s, n - s, 1);
        const int same = s == start && e == end;
        start = s;
        end = e;
        if (same)
            break;
    }
    r->start = start;
    r->end = end;
    if (r->end - r->start < 2 * HF_SERIES_MIN_BLOCKS)
        return HF_EDOM;
    /* drop the head of the window in tenths until it is stationary (at most half of it) */
    for (int cut = 0; cut <= 5; cut++) {
        const size_t s = start + (size_t)cut * (end - start) / 10;
        if (end - s < 4 * HF_SERIES_MIN_BLOCKS)
            break;
        double W;
        if (cvm_statistic(q + s, end - s, &W) != HF_OK)
            break;
        r->cvm = W;
        if (W < CVM_CRITICAL_95) {
            r->start = s;
            r->stationary = 1;
            break;
        }
    }
    return hf_series_mean_stderr(q + r->start, r->end - r->start, &r->mean, &r->stderr_,
                                 &r->levels);
}
