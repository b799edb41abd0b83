/*
 * The gas alone on a box grid: seconds a step and the memory a rank holds, on one rank or
 * split over the ranks of mpirun (hf_gas_params.distributed; docs/architecture.md).
 *
 *   bench_gas_grid [NX NY NZ [STEPS [multigrid|hypre]]]        (default 32 32 96 20 multigrid)
 *   mpirun -np R bench_gas_grid ...
 *
 * The case: gas driven up through a porous bed in the lower half (voidage 0.45-0.55, changing
 * every step, an implicit drag and an explicit force on it), an inflow face at the bottom at
 * 0.3 m/s, an open top, slip sides, cells of 2 mm, air. Prints rank 0's figures: the time a
 * step (after two untimed steps), the pressure solver's iterations, the memory the gas holds
 * on each rank (the largest; malloc's bytes in use, hypre's included), and a checksum of the pressure that must be the same
 * for any rank count with the multigrid solver.
 */
#include "cfd/cfd.h"
#include "core/clock.h"
#include "par/par.h"

#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Bytes in use from malloc (the heap's and the mmap'd blocks'), MB: what the program holds,
 * not what the process was once given (freed blocks may stay resident). */
static double held_mb(void)
{
    const struct mallinfo2 m = mallinfo2();
    return (double)(m.uordblks + m.hblkhd) / (1024.0 * 1024.0);
}

static double voidage(double z, double y, double x, int s)
{
    if (z > 0.5 + 0.05 * sin(0.02 * s + 3.0 * y)) return 1.0;
    return 0.5 + 0.05 * sin(5.0 * z + 2.0 * y + 0.01 * s) * cos(4.0 * x);
}

int main(int argc, char **argv)
{
    hf_par_init(&argc, &argv);
    int n[3] = {32, 32, 96}, steps = 20, solver = HF_POISSON_MULTIGRID;
    for (int d = 0; d < 3 && d + 1 < argc; d++) n[d] = atoi(argv[d + 1]);
    if (argc > 4) steps = atoi(argv[4]);
    if (argc > 5) solver = strcmp(argv[5], "hypre") ? HF_POISSON_MULTIGRID : HF_POISSON_HYPRE;
    if (n[0] < 1 || n[1] < 1 || n[2] < 1 || steps < 1) {
        fprintf(stderr, "usage: bench_gas_grid [NX NY NZ [STEPS [multigrid|hypre]]]\n");
        hf_par_finalize();
        return 2;
    }
    const double h = 2e-3, lo[3] = {0.0, 0.0, 0.0};
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0.0}, {HF_CFD_BC_SLIP, 0.0}, {HF_CFD_BC_SLIP, 0.0},
                       {HF_CFD_BC_SLIP, 0.0}, {HF_CFD_BC_INFLOW, 0.3}, {HF_CFD_BC_OPEN, 0.0}};
    hf_cfd_grid g;
    if (hf_cfd_grid_init(&g, n, lo, h, bc, NULL, NULL) != HF_OK) return 1;
    hf_gas_params gp;
    hf_gas_params_default(&gp);
    gp.distributed = hf_par_size() > 1;
    gp.pressure_solver = solver;
    const size_t nc = g.n_cells, nv = g.n_vertices;
    double *eps = malloc(nc * sizeof *eps), *beta = malloc(nv * sizeof *beta),
           *f = calloc(3 * nv, sizeof *f);
    const double m0 = held_mb(); /* (the driver's own arrays not counted) */
    hf_gas *gas = NULL;
    if (hf_gas_init(&gas, &g, &gp) != HF_OK) {
        fprintf(stderr, "bench_gas_grid: the gas could not be made\n");
        hf_par_finalize();
        return 1;
    }
    double t_step = 0.0, mem = 0.0;
    long it0 = 0;
    for (int s = 0; s < steps + 2; s++) {
        for (int k = 0; k < n[2]; k++)
            for (int j = 0; j < n[1]; j++)
                for (int i = 0; i < n[0]; i++)
                    eps[hf_cfd_cell_index(&g, i, j, k)] =
                        voidage((k + 0.5) / n[2], (j + 0.5) / n[1], (i + 0.5) / n[0], s);
        for (int k = 0; k <= n[2]; k++)
            for (int j = 0; j <= n[1]; j++)
                for (int i = 0; i <= n[0]; i++) {
                    const size_t v = hf_cfd_vertex_index(&g, i, j, k);
                    const double e = voidage((double)k / n[2], (double)j / n[1], (double)i / n[0], s);
                    beta[v] = e < 1.0 ? 3e3 * (1.0 - e) : 0.0;
                    f[3 * v + 2] = e < 1.0 ? -5.0 : 0.0;
                }
        if (hf_gas_set_voidage(gas, eps, NULL) != HF_OK || hf_gas_set_forces(gas, f, beta) != HF_OK)
            return 1;
        hf_par_barrier();
        const double t0 = hf_clock_seconds();
        if (hf_gas_step(gas, 2e-4) != HF_OK) {
            fprintf(stderr, "bench_gas_grid: step %d failed\n", s);
            return 1;
        }
        hf_par_barrier();
        if (s == 1) {
            it0 = hf_gas_get_stats(gas)->iterations_total;
            mem = held_mb() - m0;
        }
        if (s >= 2) t_step += hf_clock_seconds() - t0;
    }
    double sum = 0.0;
    for (int k = 0; k < n[2]; k++)
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++) sum += hf_gas_cell_pressure(gas, i, j, k) * (1 + (i + j + k) % 5);
    hf_par_max(&mem, 1);
    hf_par_max(&t_step, 1);
    if (hf_par_rank() == 0)
        printf("bench_gas_grid %d x %d x %d cells, %d rank(s), %s: %.4g s a step, %.1f "
               "iterations a step, %.1f MB of memory a rank (the largest), pressure checksum "
               "%.17g\n",
               n[0], n[1], n[2], hf_par_size(), solver == HF_POISSON_HYPRE ? "hypre" : "multigrid",
               t_step / steps, (double)(hf_gas_get_stats(gas)->iterations_total - it0) / steps,
               mem, sum);
    free(eps);
    free(beta);
    free(f);
    hf_gas_free(gas);
    hf_cfd_grid_free(&g);
    hf_par_finalize();
    return 0;
}
