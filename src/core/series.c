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
 *    error is sqrt(var_l / (n_l - 1)). Correlated samples make it grow with l until the
 *    blocks are longer than the correlation time, then it levels off. We report the largest
 *    value over the levels that keep at least HF_SERIES_MIN_BLOCKS blocks: conservative,
 *    and exact for uncorrelated data up to the scatter of the estimate itself.
 */
#include "hopperflow.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MSER_BATCH 5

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
    double *w = malloc(n * sizeof *w);
    if (!w)
        return HF_ENOMEM;
    memcpy(w, x, n * sizeof *w);
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += x[i];
    *mean = s / n;
    double err = 0.0;
    int lev = 0;
    for (size_t nl = n; nl >= HF_SERIES_MIN_BLOCKS; nl /= 2) {
        double m = 0.0, v = 0.0;
        for (size_t i = 0; i < nl; i++)
            m += w[i];
        m /= nl;
        for (size_t i = 0; i < nl; i++)
            v += (w[i] - m) * (w[i] - m);
        v /= nl;
        const double e = sqrt(v / (nl - 1));
        if (e > err)
            err = e;
        lev++;
        for (size_t i = 0; i < nl / 2; i++)
            w[i] = 0.5 * (w[2 * i] + w[2 * i + 1]);
    }
    free(w);
    *stderr_ = err;
    if (levels)
        *levels = lev;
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
    return hf_series_mean_stderr(q + r->start, r->end - r->start, &r->mean, &r->stderr_,
                                 &r->levels);
}
