/*
 * The hopper's stop rule replayed on recorded runs (issue 19: would a shorter window reach
 * the same answer sooner?). For each run folder, the rate series of DIR/timeseries.csv is
 * cut where the bed falls below MIN_BED (as hf_hopper_analyse does), and the stop rule of
 * hf_hopper_discharge is applied as the run applies it, every 16 samples from 160 on: the
 * steady window of the series so far (hf_series_steady), its relative error at most TARGET,
 * the window stationary and at least W samples long. For each W it prints when the run would
 * have stopped and the flow rate it would have reported there, beside the flow rate of the
 * whole series (the reference: the longest window the run has).
 *
 * Build (from the repository root, after the CMake build):
 *   cc -O2 -Iinclude -Isrc tools/stop_replay.c build/libhopperflow.a -lgsl -lgslcblas \
 *      -lHYPRE $(mpicc --showme:link) -lm -fopenmp -o build/stop_replay
 * Run: build/stop_replay MIN_BED TARGET DIR...   (MIN_BED in m, as summary.json's
 * min_bed_height; TARGET relative, e.g. 0.02)
 */
#include "hopperflow.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* t, rate and bed height of DIR/timeseries.csv; returns the samples read (0 on failure). */
static size_t read_series(const char *dir, double **t, double **q, double **bed)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/timeseries.csv", dir);
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char line[1024];
    if (!fgets(line, sizeof line, f)) {
        fclose(f);
        return 0;
    }
    size_t n = 0, cap = 1024;
    *t = malloc(cap * sizeof **t);
    *q = malloc(cap * sizeof **q);
    *bed = malloc(cap * sizeof **bed);
    double a, b, c, d, e, g;
    while (fgets(line, sizeof line, f) &&
           sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf", &a, &b, &c, &d, &e, &g) == 6) {
        if (n == cap) {
            cap *= 2;
            *t = realloc(*t, cap * sizeof **t);
            *q = realloc(*q, cap * sizeof **q);
            *bed = realloc(*bed, cap * sizeof **bed);
        }
        (*t)[n] = a, (*q)[n] = c, (*bed)[n] = e;
        n++;
    }
    fclose(f);
    return n;
}

/* The steady window of q[1..n) (sample 0 is t = 0, not a rate), as hf_hopper_analyse. */
static int steady(const double *q, size_t n, hf_series_result *r)
{
    if (n < 2 || hf_series_steady(q + 1, n - 1, r) != HF_OK)
        return 0;
    r->start += 1;
    r->end += 1;
    return r->end - r->start >= HF_SERIES_MIN_WINDOW;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: stop_replay MIN_BED TARGET DIR...\n");
        return 2;
    }
    const double min_bed = atof(argv[1]), target = atof(argv[2]);
    const size_t windows[] = {64, 96, 128, 192, 256};
    const int nw = (int)(sizeof windows / sizeof *windows);
    printf("run, samples, reference Q +- err; then per window W: stop time, Q at the stop "
           "(Q / reference - 1)\n");
    for (int a = 3; a < argc; a++) {
        double *t, *q, *bed;
        size_t n = read_series(argv[a], &t, &q, &bed);
        while (n > 0 && bed[n - 1] < min_bed)
            n--;
        hf_series_result ref;
        if (!steady(q, n, &ref)) {
            printf("%s: no steady window in %zu samples\n", argv[a], n);
            continue;
        }
        printf("%s, %zu samples, Q = %.5g +- %.2g (window %zu-%zu)\n", argv[a], n, ref.mean,
               ref.stderr_, ref.start, ref.end);
        for (int w = 0; w < nw; w++) {
            int stopped = 0;
            for (size_t m = HF_SERIES_MIN_WINDOW + 32 + 16; m <= n && !stopped; m += 16) {
                hf_series_result r;
                if (!steady(q, m, &r))
                    continue;
                if (r.stderr_ / fabs(r.mean) <= target && r.stationary &&
                    r.end - r.start >= windows[w]) {
                    printf("  W = %3zu: stops at t = %.4g s (sample %zu), Q = %.5g +- %.2g "
                           "(%+.2f %%, %.1f errors)\n",
                           windows[w], t[m - 1], m, r.mean, r.stderr_,
                           100.0 * (r.mean / ref.mean - 1.0),
                           (r.mean - ref.mean) / hypot(r.stderr_, ref.stderr_));
                    stopped = 1;
                }
            }
            if (!stopped)
                printf("  W = %3zu: does not stop\n", windows[w]);
        }
        free(t);
        free(q);
        free(bed);
    }
    return 0;
}
