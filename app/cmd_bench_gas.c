/*
 * `hopperflow bench gas [FILE] [--set ...] [--scale S] [--bed FILE] [--steps N] [--threads T]`
 *
 * Times the hopper with gas: the default case (or FILE) with gas.enabled = yes at run.scale
 * 1e-3 unless given, from a settled bed (--bed; without it the bed is filled first, which
 * takes minutes for the default case), over N DEM steps of the discharge (default 20 000).
 * Prints the time split: the DEM (contacts, walls, neighbours, integration), the coupling's
 * hooks (drag, pressure-gradient force, torque) and the gas steps (voidage, forces, solver),
 * and the share of the gas and coupling. Never fails on timing.
 */
#include "commands.h"

#include "cases/hopper.h"
#include "cases/hopper_gas.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: hopperflow bench gas [FILE] [--set section.key=value]... [--scale S] [--bed FILE]\n"
    "                            [--steps N] [--threads T]\n"
    "\n"
    "Time the hopper with gas (default case, gas on, scale 1e-3 unless set) over N DEM steps\n"
    "(default 20000) of the discharge, from a settled bed (--bed DIR/bed.chk of a run of the\n"
    "same geometry; without it the bed is filled first). Prints the split between the DEM,\n"
    "the coupling and the gas solver. Timing never makes it fail.\n";

int hf_cmd_bench_gas(int argc, char **argv)
{
    hf_cli_config cc;
    memset(&cc, 0, sizeof cc);
    cc.sets[cc.n_sets++] = "gas.enabled=yes";
    cc.sets[cc.n_sets++] = "output.vtk=no";
    const char *bed = NULL;
    long steps = 20000;
    int threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const int r = hf_cli_common_option(&cc, argc, argv, &i);
        if (r < 0)
            return 2;
        if (r > 0)
            continue;
        char *end;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            fputs(help, stdout);
            return 0;
        } else if (!strcmp(a, "--bed") && i + 1 < argc) {
            bed = argv[++i];
        } else if ((!strcmp(a, "--steps") || !strcmp(a, "--threads")) && i + 1 < argc) {
            const long v = strtol(argv[++i], &end, 10);
            if (*end || v < 1) {
                fprintf(stderr, "error: %s needs a positive integer, got '%s'\n", a, argv[i]);
                return 2;
            }
            if (a[2] == 's')
                steps = v;
            else
                threads = (int)v;
        } else {
            fprintf(stderr, "error: unknown argument '%s' for bench gas\n%s", a, help);
            return 2;
        }
    }
    if (!cc.scale)
        cc.scale = "1e-3";
    hf_config cfg;
    if (hf_cli_load_case(&cc, &cfg, "default"))
        return 2;
    hf_diag diag;
    hf_diag_init(&diag);
    hf_hopper *h = calloc(1, sizeof *h);
    hf_status st = h ? hf_hopper_setup(&cfg, h, &diag) : HF_ENOMEM;
    if (st == HF_OK && cfg.case_.type != HF_CASE_HOPPER) {
        hf_diag_error(&diag, "bench gas: the case must be a hopper");
        st = HF_EINVAL;
    }
    int rc = 0;
    if (st == HF_OK) {
        h->dem.threads = threads;
        h->cfg.run.duration = (double)steps * h->dt;
        fprintf(stderr, "bench gas: D0 = %g m, d = %g m (scale %g), %s\n", h->geo.D0, h->geo.d,
                cfg.run.scale, bed ? bed : "filling the bed first");
        st = bed ? hf_hopper_load_bed(h, bed, NULL, &diag) : hf_hopper_fill(h, NULL, &diag);
    }
    if (st == HF_OK)
        st = hf_hopper_discharge(h, NULL, &diag);
    if (diag.text)
        fputs(diag.text, stderr);
    if (st != HF_OK) {
        rc = st == HF_EINVAL || st == HF_EIO || st == HF_ECORRUPT ? 2 : 1;
    } else {
        const hf_hopper_gas *g = h->gas;
        const double total = g->run.time_stepping + g->run.time_gas;
        const double dem = g->run.time_stepping - g->run.time_coupling;
        const double ps = (double)h->discharge_steps * (double)h->n_initial;
        printf("bench gas        %ld particles, %ld DEM steps (dt %.3g s), %ld gas steps, "
               "gas grid %d x %d x %d\n",
               h->n_initial, h->discharge_steps, h->dt, g->run.gas_steps, g->grid.n[0],
               g->grid.n[1], g->grid.n[2]);
        printf("time             %.3g s: DEM %.3g s (%.1f %%), coupling hooks %.3g s (%.1f %%), "
               "gas steps %.3g s (%.1f %%)\n",
               total, dem, 100.0 * dem / total, g->run.time_coupling,
               100.0 * g->run.time_coupling / total, g->run.time_gas, 100.0 * g->run.time_gas / total);
        printf("gas + coupling   %.1f %% of the discharge's time; %.3g particle-steps/s\n",
               100.0 * (g->run.time_gas + g->run.time_coupling) / total, ps / total);
    }
    hf_diag_free(&diag);
    if (h)
        hf_hopper_free(h);
    free(h);
    return rc;
}
