/*
 * `hopperflow analyse DIR [--series plane|outlet] [--json]`: the steady-state analysis of a
 * finished (or interrupted) hopper run again, from DIR/timeseries.csv, on the mass through the
 * measurement plane (what the run reports) or through the outlet itself.
 *
 * The outlet series is the mass that has left the hopper, (particles at the start - particles
 * above the base) times the particle mass (one particle size). It has no fall from the outlet
 * to the plane in it: in gas at small Stokes numbers the particles sink to a plane D0 below at
 * their terminal velocity, and a run with a step budget may end before the flow through the
 * plane is steady for long enough, while the flow out of the hopper is. In steady flow the
 * two are the same flux (mass conservation between them). The analysis is the run's own:
 * samples until the bed falls below min_bed_height, MSER-5 at both ends, the window's head
 * dropped until it passes the stationarity test, the blocking error (src/core/series.c), at
 * least 128 samples in the window.
 */
#include "commands.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char analyse_help[] =
    "usage: hopperflow analyse DIR [--series plane|outlet] [--json]\n"
    "\n"
    "The steady window and the flow rate with its standard error of a hopper run, again, from\n"
    "DIR/timeseries.csv and DIR/summary.json: through the measurement plane (plane, what the\n"
    "run reports) or through the outlet (outlet: the mass that has left the hopper; no fall\n"
    "to the plane in it, useful for slow discharges in gas that ended at run.max_steps).\n"
    "The csv holds 9 significant digits: the plane's result is the run's to about 1e-7.\n";

/* The first five columns of a timeseries.csv row (t, discharged_mass, rate,
 * particles_in_hopper, bed_height; the columns after them are not read) into v: NULL, or what
 * is wrong with the row. */
static const char *parse_row(const char *line, double v[5])
{
    const char *p = line;
    for (int k = 0; k < 5; k++) {
        char *end;
        while (*p == ' ' || *p == '\t')
            p++;
        v[k] = strtod(p, &end);
        if (end == p)
            return "not five numbers";
        if (!isfinite(v[k]))
            return "a number that is not finite";
        p = end;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == ',')
            p++;
        else if (k < 4 || !(*p == '\0' || *p == '\n' || *p == '\r'))
            return "not five numbers";
    }
    if (!(v[3] >= 0.0 && v[3] == floor(v[3]) && v[3] < 9007199254740992.0))
        return "particles_in_hopper is not a count of particles";
    return NULL;
}

int hf_cmd_analyse(int argc, char **argv)
{
    const char *dir = NULL, *series = "plane";
    int json = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            fputs(analyse_help, stdout);
            return 0;
        } else if (!strcmp(argv[i], "--series") && i + 1 < argc) {
            series = argv[++i];
        } else if (!strcmp(argv[i], "--json")) {
            json = 1;
        } else if (argv[i][0] != '-' && !dir) {
            dir = argv[i];
        } else {
            fprintf(stderr, "error: analyse: unknown option '%s'\n%s", argv[i], analyse_help);
            return 2;
        }
    }
    const int outlet = !strcmp(series, "outlet");
    if (!dir || !(outlet || !strcmp(series, "plane"))) {
        fprintf(stderr, "error: analyse: %s\n%s",
                dir ? "--series: allowed plane, outlet" : "the run folder is missing",
                analyse_help);
        return 2;
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char *summ = hf_cli_read_text(path);
    if (!summ) {
        fprintf(stderr, "error: %s: cannot read (%s)\n", path, strerror(errno));
        return 2;
    }
    const double d = hf_cli_json_number(summ, "particle_diameter"),
                 rho = hf_cli_json_number(summ, "particle_density"),
                 min_bed = hf_cli_json_number(summ, "min_bed_height");
    free(summ);
    if (!(d > 0.0 && rho > 0.0 && isfinite(min_bed))) {
        fprintf(stderr, "error: %s: not a hopper run's summary (particle_diameter, "
                        "particle_density, min_bed_height)\n", path);
        return 2;
    }
    const double mp = rho * M_PI / 6.0 * d * d * d;
    if (!(mp > 0.0 && isfinite(mp))) {
        fprintf(stderr, "error: %s: particle_diameter = %g m and particle_density = %g kg/m^3 "
                        "give a particle mass of %g kg, not a positive finite number\n",
                path, d, rho, mp);
        return 2;
    }
    snprintf(path, sizeof path, "%s/timeseries.csv", dir);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "error: %s: cannot read (%s)\n", path, strerror(errno));
        return 2;
    }
    char *line = NULL;
    size_t line_cap = 0;
    ssize_t got = getline(&line, &line_cap, f);
    if (got <= 0 ||
        strncmp(line, "t,discharged_mass,rate,particles_in_hopper,bed_height", 53) != 0) {
        fprintf(stderr, "error: %s:1: header is not t,discharged_mass,rate,particles_in_hopper,"
                        "bed_height,...\n", path);
        free(line);
        fclose(f);
        return 2;
    }
    size_t n = 0, cap = 1024;
    double *t = malloc(cap * sizeof *t), *m = malloc(cap * sizeof *m);
    double n0 = NAN;
    int rc = 0;
    long lineno = 1;
    while (t && m && (got = getline(&line, &line_cap, f)) > 0) {
        lineno++;
        double v[5];
        const char *why = (size_t)got != strlen(line) ? "a NUL byte: not a text file"
                                                      : parse_row(line, v);
        if (why) {
            fprintf(stderr, "error: %s:%ld: %s\n", path, lineno, why);
            rc = 2;
            break;
        }
        if (v[4] < min_bed) /* as the run: the window ends before the bed is too low */
            break;
        if (n && !(v[0] > t[n - 1])) {
            fprintf(stderr, "error: %s:%ld: t = %.17g s is not after the sample before (%.17g s)\n",
                    path, lineno, v[0], t[n - 1]);
            rc = 2;
            break;
        }
        if (n == cap) {
            cap *= 2;
            double *a = realloc(t, cap * sizeof *t), *b = a ? realloc(m, cap * sizeof *m) : NULL;
            if (!a || !b) {
                free(a ? a : t);
                free(b ? b : m);
                t = m = NULL;
                break;
            }
            t = a;
            m = b;
        }
        if (n == 0)
            n0 = v[3];
        t[n] = v[0];
        m[n] = outlet ? (n0 - v[3]) * mp : v[1];
        n++;
    }
    free(line);
    fclose(f);
    if (!t || !m) {
        free(t);
        free(m);
        fprintf(stderr, "error: out of memory\n");
        return 1;
    }
    if (rc) {
        free(t);
        free(m);
        return rc;
    }
    /* rates over the sampling intervals, as the run's series */
    double *q = malloc((n > 1 ? n - 1 : 1) * sizeof *q);
    for (size_t k = 1; q && k < n; k++)
        q[k - 1] = (m[k] - m[k - 1]) / (t[k] - t[k - 1]);
    hf_series_result r;
    const int ok = q && n > 1 && hf_series_steady(q, n - 1, &r) == HF_OK &&
                   r.end - r.start >= HF_SERIES_MIN_WINDOW;
    const double t0 = ok ? t[r.start] : NAN, t1 = ok ? t[r.end] : NAN;
    const double Q = ok ? r.mean : NAN, e = ok ? r.stderr_ : NAN;
    if (json) {
        printf("{\"series\": \"%s\", \"samples\": %zu, \"steady\": %s", series, n,
               ok ? "true" : "false");
        const char *keys[] = {"flow_rate", "flow_rate_stderr", "steady_start", "steady_end",
                              "mass_out", "time"};
        const double vals[] = {Q, e, t0, t1, n ? m[n - 1] : 0.0, n ? t[n - 1] : 0.0};
        for (int k = 0; k < 6; k++) {
            if (isfinite(vals[k]))
                printf(", \"%s\": %.17g", keys[k], vals[k]);
            else
                printf(", \"%s\": null", keys[k]);
        }
        printf(", \"steady_samples\": %zu, \"steady_stationary\": %s}\n",
               ok ? r.end - r.start : (size_t)0, ok && r.stationary ? "true" : "false");
    } else if (ok) {
        printf("%s: Q = %.6g +- %.2g kg/s (%.2g %%), steady from %.4g s to %.4g s (%zu of %zu "
               "samples)%s\n",
               series, Q, e, 100.0 * e / fabs(Q), t0, t1, r.end - r.start, n,
               r.stationary ? "" : "; the rate still drifts over it (stationarity test failed)");
    } else {
        printf("%s: no steady window of %d samples in %zu (mass %.4g kg over %.4g s)\n", series,
               HF_SERIES_MIN_WINDOW, n, n ? m[n - 1] : 0.0, n ? t[n - 1] : 0.0);
    }
    free(q);
    free(t);
    free(m);
    return 0;
}
