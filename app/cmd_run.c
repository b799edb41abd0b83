/*
 * `hopperflow run CASE.ini [--set section.key=value]... [--threads N] --out DIR`
 *
 * Runs a case ([case] type; the box case for now) and writes DIR/final.csv (id,x,y,z,vx,vy,vz,
 * wx,wy,wz, one row per particle left, sorted by id) and DIR/summary.json. On a non-finite
 * state it writes DIR/checkpoint.csv (the last state, readable as a particle file) and stops.
 * Exit status: 0 success, 1 failure while running, 2 bad input.
 */
#include "commands.h"
#include "hopperflow.h"

#include "cases/box.h"
#include "io/csv.h"
#include "io/json.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

static const char run_help[] =
    "usage: hopperflow run CASE.ini [--set section.key=value]... [--threads N] --out DIR\n"
    "\n"
    "Run the case of CASE.ini ([case] type = box: particles from [particles] file in the box\n"
    "[box] lo, hi with solid faces [box] walls; see `hopperflow config` for every key) for\n"
    "[run] duration and write DIR/final.csv and DIR/summary.json. Relative paths in CASE.ini\n"
    "are relative to CASE.ini. --threads sets the OpenMP threads (default: OMP_NUM_THREADS).\n"
    "Exit status: 0 success, 1 failure while running, 2 bad input.\n";

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int make_dirs(const char *dir)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", dir);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(buf, 0777) && errno != EEXIST)
            return -1;
        *p = '/';
    }
    if (mkdir(buf, 0777) && errno != EEXIST)
        return -1;
    return 0;
}

static void flush_diag(hf_diag *d)
{
    if (d->text)
        fputs(d->text, stderr);
    hf_diag_free(d);
    hf_diag_init(d);
}

static int write_summary(const char *path, const hf_config *cfg, const hf_box_info *info,
                         const hf_dem *s, double wall_s, const char *status)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    hf_json j;
    hf_json_init(&j, f);
    hf_json_begin_object(&j, NULL);
    hf_json_string(&j, "case", "box");
    hf_json_string(&j, "status", status);
    hf_json_int(&j, "steps", s->step);
    hf_json_number(&j, "time", s->time);
    hf_json_number(&j, "dt", s->dt);
    hf_json_bool(&j, "dt_auto", info->dt_auto);
    hf_json_number(&j, "contact_time", info->tc);
    hf_json_number(&j, "stiffness", info->kn);
    hf_json_bool(&j, "stiffness_auto", info->kn_auto);
    hf_json_number(&j, "tangential_stiffness", info->kt);
    hf_json_number(&j, "restitution", cfg->particles.restitution);
    hf_json_number(&j, "friction", cfg->particles.friction);
    hf_json_int(&j, "particles_in", info->n_in);
    hf_json_int(&j, "particles_out", s->removed);
    hf_json_int(&j, "particles_left", (long long)s->p.n);
    hf_json_begin_object(&j, "particles_out_by_face");
    static const char *const faces[6] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};
    for (int k = 0; k < 6; k++)
        hf_json_int(&j, faces[k], s->removed_face[k]);
    hf_json_end_object(&j);
    hf_json_number(&j, "max_overlap_fraction", s->max_overlap);
    hf_json_number(&j, "kinetic_energy", hf_dem_kinetic_energy(s));
    hf_json_number(&j, "wall_seconds", wall_s);
    const double ps = (double)info->n_in * (double)s->step;
    hf_json_number(&j, "particle_steps_per_second", wall_s > 0.0 ? ps / wall_s : 0.0);
    hf_json_int(&j, "neighbour_builds", s->nl.builds);
    hf_json_end_object(&j);
    fputc('\n', f);
    return fclose(f) ? -1 : 0;
}

int hf_cmd_run(int argc, char **argv)
{
    const char *case_file = NULL, *out = NULL;
    const char *sets[256];
    int n_sets = 0, threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            fputs(run_help, stdout);
            return 0;
        } else if (!strcmp(a, "--set") || !strcmp(a, "-s")) {
            if (i + 1 >= argc || n_sets >= 256) {
                fprintf(stderr, "error: %s needs an argument section.key=value\n", a);
                return 2;
            }
            sets[n_sets++] = argv[++i];
        } else if (!strncmp(a, "--set=", 6)) {
            if (n_sets >= 256)
                return 2;
            sets[n_sets++] = a + 6;
        } else if (!strcmp(a, "--out") || !strcmp(a, "-o")) {
            if (i + 1 >= argc) {
                fprintf(stderr, "error: %s needs a directory\n", a);
                return 2;
            }
            out = argv[++i];
        } else if (!strncmp(a, "--out=", 6)) {
            out = a + 6;
        } else if (!strcmp(a, "--threads")) {
            char *end;
            if (i + 1 >= argc || (threads = (int)strtol(argv[i + 1], &end, 10)) < 1 || *end) {
                fprintf(stderr, "error: --threads needs a positive integer\n");
                return 2;
            }
            i++;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "error: unknown option '%s' for run\n%s", a, run_help);
            return 2;
        } else if (!case_file) {
            case_file = a;
        } else {
            fprintf(stderr, "error: run takes one CASE.ini (got '%s' and '%s')\n", case_file, a);
            return 2;
        }
    }
    if (!case_file || !out) {
        fprintf(stderr, "error: run needs CASE.ini and --out DIR\n%s", run_help);
        return 2;
    }

    hf_config cfg;
    hf_diag diag;
    hf_diag_init(&diag);
    hf_config_init(&cfg);
    int bad = hf_config_load_file(&cfg, case_file, &diag) != HF_OK;
    for (int k = 0; k < n_sets; k++)
        bad |= hf_config_set(&cfg, sets[k], "--set", &diag) != HF_OK;
    if (!bad)
        bad = hf_config_validate(&cfg, &diag) != HF_OK;
    flush_diag(&diag);
    if (bad)
        return 2;
    if (cfg.case_.type != HF_CASE_BOX) {
        fprintf(stderr,
                "error: %s: case.type = hopper cannot be run yet (the hopper case is a later "
                "issue); use case.type = box\n",
                case_file);
        return 2;
    }

    hf_dem s;
    hf_box_info info;
    hf_status st = hf_box_setup(&cfg, &s, &info, &diag);
    flush_diag(&diag);
    if (st != HF_OK) {
        hf_dem_free(&s);
        return st == HF_EINVAL || st == HF_EIO ? 2 : 1;
    }
    s.threads = threads;
    if (make_dirs(out)) {
        fprintf(stderr, "error: %s: cannot create the output directory (%s)\n", out,
                strerror(errno));
        hf_dem_free(&s);
        return 2;
    }
    char path[4200];
    fprintf(stderr,
            "run: %ld particles, k_n = %g N/m%s, dt = %g s%s (t_c = %g s), %ld steps\n",
            info.n_in, info.kn, info.kn_auto ? " (auto)" : "", info.dt,
            info.dt_auto ? " (auto)" : "", info.tc, info.steps);
    const double t0 = wall_now();
    st = hf_dem_run(&s, info.steps, &diag);
    const double wall_s = wall_now() - t0;
    int rc = 0;
    if (st != HF_OK) {
        snprintf(path, sizeof path, "%s/checkpoint.csv", out);
        hf_csv_write_particles(path, &s.p, 1, &diag);
        hf_diag_error(&diag, "the last state is in %s", path);
        rc = 1;
    }
    snprintf(path, sizeof path, "%s/final.csv", out);
    if (rc == 0 && hf_csv_write_particles(path, &s.p, 0, &diag) != HF_OK)
        rc = 1;
    snprintf(path, sizeof path, "%s/summary.json", out);
    if (write_summary(path, &cfg, &info, &s, wall_s, rc ? "failed" : "ok")) {
        hf_diag_error(&diag, "%s: cannot write", path);
        rc = 1;
    }
    flush_diag(&diag);
    if (rc == 0)
        fprintf(stderr,
                "run: %ld steps in %.3g s, %ld particles left, %ld out, largest overlap %.3g d\n",
                s.step, wall_s, (long)s.p.n, s.removed, s.max_overlap);
    hf_dem_free(&s);
    return rc;
}
