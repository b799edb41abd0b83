/*
 * Reproducer of the gas blow-up found by issue 21's bigger fluidised bed (16 x 4 cells,
 * 19 225 particles of 0.5 mm sand at 0.8 m/s: "gas step 6000 failed ... (non-finite value)"
 * after 33 minutes). The gas alone, no particles, about 1 s on one core:
 *
 *   gcc -O2 -std=c11 -Iinclude -Isrc tools/repro_gas_channel.c build/libhopperflow.a \
 *       -lm -fopenmp -o build/repro_gas_channel
 *   build/repro_gas_channel NY FRACTION STEPS MODE
 *
 * A column of 16 x NY x 14 cells of 1.6 mm (slip sides, the inflow face at the bottom at
 * 0.8 m/s, open top), voidage 0.4-0.7 at random in the lowest 8 layers (a packed bed) and 1
 * above, the drag beta = 150 eta (1 - eps) / (eps^2 d^2) at every vertex (particles at rest)
 * except one vertical line of vertices, whose beta is FRACTION of that: MODE 0 the four corner
 * edges (where two slip faces meet), 1 a line on an x face (i = 0, j = 2), 2 an interior line
 * (i = 5, j = 2), 3 a line on a y face (i = 5, j = 0). The step is hf_gas_stable_dt (at most
 * 2e-4 s), re-evaluated every step. Found (docs/coupling.md, "fluidised_bed"):
 *   4 0.5 20000 0   steady (the corner line carries 2.7 U: a channel, no growth)
 *   4 0   6000  0   non-finite after ~3000 steps; 4 0.05 6000 0: likewise
 *   4 0   4000  1   and 4 0 4000 2: non-finite (the interior line: a steady jet of 11 m/s for
 *                   ~400 steps, then the tangential velocity of the jet's exit vertex on the
 *                   open top face grows, with the opposite sign on the vertex below it)
 *   4 0   4000  3   and 1 0 4000 0 (the thin 8 x 1 beds' geometry): stable
 * (All of these with hf_gas_params.mode_damping = 0, the fifth argument, as before the fix;
 * with the default 0.25 every one of them stays bounded, docs/gas.md "Pressure-invisible
 * modes".)
 *   build/repro_gas_channel NY FRACTION STEPS MODE [MODE_DAMPING]
 * Exit status 2 when the gas step fails.
 */
#include "cfd/cfd.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
int main(int argc, char **argv)
{
    int ny = argc > 1 ? atoi(argv[1]) : 4;
    double cornerf = argc > 2 ? atof(argv[2]) : 0.5;
    long nsteps = argc > 3 ? atol(argv[3]) : 20000;
    int mode = argc > 4 ? atoi(argv[4]) : 0;
    int n[3] = {16, ny, 14};
    double lo[3] = {0, 0, 0}, h = 1.6e-3;
    hf_cfd_bc bc[6];
    memset(bc, 0, sizeof bc);
    for (int f = 0; f < 4; f++) bc[f].type = HF_CFD_BC_SLIP;
    bc[4].type = HF_CFD_BC_INFLOW; bc[4].p = 0.8;
    bc[5].type = HF_CFD_BC_OPEN; bc[5].p = 0;
    hf_cfd_grid g; memset(&g, 0, sizeof g);
    if (hf_cfd_grid_init(&g, n, lo, h, bc, NULL, NULL) != HF_OK) return 1;
    hf_gas *gas; hf_gas_params gp; hf_gas_params_default(&gp); gp.gravity[2] = -9.81;
    if (getenv("HF_PROJECT_STAGES")) gp.project_stages = 1; /* also fails (tried) */
    if (argc > 5) gp.mode_damping = atof(argv[5]);
    if (hf_gas_init(&gas, &g, &gp) != HF_OK) return 1;
    double *eps = malloc(g.n_cells * sizeof *eps), *beta = malloc(g.n_vertices * sizeof *beta);
    srand(1);
    for (size_t c = 0; c < g.n_cells; c++) {
        int k = (int)(c / (size_t)(n[0] * n[1]));
        eps[c] = k < 8 ? 0.4 + 0.3 * rand() / (double)RAND_MAX : 1.0;
    }
    hf_gas_set_voidage(gas, eps, NULL);
    for (int k = 0; k <= n[2]; k++) for (int j = 0; j <= n[1]; j++) for (int i = 0; i <= n[0]; i++) {
        size_t v = hf_cfd_vertex_index(&g, i, j, k);
        int cnt = 0;
        double e, s = 0;
        for (int c = -1; c <= 0; c++) for (int b = -1; b <= 0; b++) for (int a = -1; a <= 0; a++) {
            int ci = i + a, cj = j + b, ck = k + c;
            ci = ci < 0 ? 0 : ci >= n[0] ? n[0] - 1 : ci;
            cj = cj < 0 ? 0 : cj >= n[1] ? n[1] - 1 : cj;
            ck = ck < 0 ? 0 : ck >= n[2] ? n[2] - 1 : ck;
            s += eps[hf_cfd_cell_index(&g, ci, cj, ck)]; cnt++;
        }
        e = s / cnt;
        double bb = e < 0.999 ? 150 * 1.8e-5 * (1 - e) / (e * e * 5e-4 * 5e-4) : 0;
        int corner = mode == 0 ? ((i == 0 || i == n[0]) && (j == 0 || j == n[1])) : mode == 1 ? (i == 0 && j == 2) : mode == 2 ? (i == 5 && j == 2) : (i == 5 && j == 0);
        beta[v] = corner ? cornerf * bb : bb;
    }
    hf_gas_set_forces(gas, NULL, beta);
    double t = 0;
    for (long s = 0; s < nsteps; s++) {
        double dt = hf_gas_stable_dt(gas);
        if (dt > 2e-4) dt = 2e-4;
        hf_status st = hf_gas_step(gas, dt);
        t += dt;
        if (st != HF_OK) { printf("FAIL step %ld t %g st %d\n", s, t, st); return 2; }
        if (s % (nsteps / 20) == 0 || s == nsteps - 1) {
            double um = 0; int at[3] = {0};
            for (int k = 0; k <= n[2]; k++) for (int j = 0; j <= n[1]; j++) for (int i = 0; i <= n[0]; i++) {
                double u[3]; hf_gas_vertex_velocity(gas, i, j, k, u);
                double a = fabs(u[0]) + fabs(u[1]) + fabs(u[2]);
                if (a > um) { um = a; at[0] = i; at[1] = j; at[2] = k; }
            }
            double uc[3]; hf_gas_vertex_velocity(gas, 0, 0, 5, uc);
            printf("step %ld t %.4f dt %.2e umax %.4g @%d,%d,%d corner(0,0,5) uz %.4g\n", s, t, dt, um, at[0], at[1], at[2], uc[2]);
        }
    }
    return 0;
}
