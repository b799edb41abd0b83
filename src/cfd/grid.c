/*
 * The gas grid: a uniform Cartesian box of cubic cells, its boundary conditions per box face
 * and the solid mask. A cell is solid when the caller's predicate says it is solid or
 * intersects a solid boundary; the gas solver then holds u' = 0 on every vertex of that cell
 * (the paper's "zero-velocity no-slip condition on computational cells intersecting with any
 * solid boundaries", Sec. III B).
 */
#include "cfd/cfd.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

hf_status hf_cfd_grid_init(hf_cfd_grid *g, const int n[3], const double lo[3], double h,
                           const hf_cfd_bc bc[6], hf_cfd_solid_fn solid, void *ctx)
{
    if (!g || !n || !lo) return HF_EINVAL;
    memset(g, 0, sizeof *g);
    if (!(h > 0.0) || !isfinite(h)) return HF_EINVAL;
    for (int d = 0; d < 3; d++) {
        if (n[d] < 1 || n[d] > (1 << 20) || !isfinite(lo[d])) return HF_EINVAL;
        g->n[d] = n[d];
        g->lo[d] = lo[d];
        g->hi[d] = lo[d] + n[d] * h;
    }
    g->h = h;
    if (bc) {
        for (int f = 0; f < 6; f++) {
            if (bc[f].type != HF_CFD_BC_WALL && bc[f].type != HF_CFD_BC_SLIP &&
                bc[f].type != HF_CFD_BC_OPEN && bc[f].type != HF_CFD_BC_INFLOW)
                return HF_EINVAL;
            if (bc[f].type == HF_CFD_BC_OPEN && !isfinite(bc[f].p)) return HF_EINVAL;
            if (bc[f].type == HF_CFD_BC_INFLOW && !isfinite(bc[f].p)) return HF_EINVAL;
            g->bc[f] = bc[f];
        }
        /* an inflow needs an open face for the gas to leave by (else the pressure equation
         * has no solution) */
        int inflow = 0, open = 0;
        for (int f = 0; f < 6; f++) {
            inflow |= bc[f].type == HF_CFD_BC_INFLOW;
            open |= bc[f].type == HF_CFD_BC_OPEN;
        }
        if (inflow && !open) return HF_EINVAL;
    }
    g->n_cells = (size_t)n[0] * n[1] * n[2];
    g->n_vertices = (size_t)(n[0] + 1) * (n[1] + 1) * (n[2] + 1);
    g->solid = calloc(g->n_cells, 1);
    g->solid_slip = 0;
    if (!g->solid) return HF_ENOMEM;
    if (solid) {
        for (int k = 0; k < n[2]; k++)
            for (int j = 0; j < n[1]; j++)
                for (int i = 0; i < n[0]; i++) {
                    double a[3] = {lo[0] + i * h, lo[1] + j * h, lo[2] + k * h};
                    double b[3] = {a[0] + h, a[1] + h, a[2] + h};
                    g->solid[hf_cfd_cell_index(g, i, j, k)] = solid(a, b, ctx) != 0;
                }
    }
    return HF_OK;
}

int hf_cfd_vertex_fluid_cells(const hf_cfd_grid *g, int i, int j, int k)
{
    int fluid = 0;
    for (int q = 0; q < 8; q++) {
        int c[3] = {i - 1 + (q & 1), j - 1 + (q >> 1 & 1), k - 1 + (q >> 2)};
        for (int d = 0; d < 3; d++) c[d] = c[d] < 0 ? 0 : c[d] >= g->n[d] ? g->n[d] - 1 : c[d];
        fluid += !g->solid[hf_cfd_cell_index(g, c[0], c[1], c[2])];
    }
    return fluid;
}

void hf_cfd_grid_free(hf_cfd_grid *g)
{
    if (!g) return;
    free(g->solid);
    g->solid = NULL;
}
