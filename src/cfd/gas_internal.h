/* Internal view of the gas state shared by gas.c and probe.c (not part of the API). */
#ifndef HF_CFD_GAS_INTERNAL_H
#define HF_CFD_GAS_INTERNAL_H

#include "cfd/cfd.h"

#include <stdint.h>

#define GV 2 /* vertex ghost depth */
#define GRADP_INNER (1u << 12) /* gmask: the 8 cells of the vertex are inside and fluid */

/* A ghost vertex of the vertex fields: its padded index, its source inside and the point on
 * its face (for an inflow face), gas.c's fill_vertex_ghosts_in. */
struct ghost {
    size_t g, s, f;
};

struct hf_gas {
    hf_cfd_grid grid;
    hf_gas_params par;
    int n[3];
    double h;
    int NV[3], NC[3];           /* padded dims: vertices n+1+2GV, cells n+2 */
    size_t nvp, ncp;            /* padded counts */
    size_t nfx, nfy, nfz;       /* face counts */
    unsigned char *fix;         /* per padded vertex: bit d set = component d held fixed */
    double *ufix[3];            /* per padded vertex: the value a fixed component is held at
                                   (0 except the normal component on an inflow face) */
    struct ghost *gent;         /* the vertex ghosts, face by face (gas.c's ghost_map) */
    size_t gface[7];            /* the first entry of each face, and the end */
    size_t *gz;                 /* x and y faces (4): the first entry of each padded z-plane,
                                   NV[2] + 1 each */
    uint16_t *gmask;            /* per padded vertex: the cell pairs of the probes' pressure
                                   gradient that are fluid (bit 4 d + 2 b + a), GRADP_INNER */
    unsigned char *inflow_free; /* per padded vertex: 1 when it touches no solid cell (an
                                   inflow face's vertex then holds the inflow velocity) */
    double *u[3], *ua[3], *us[3], *un[3], *R0[3], *R1[3], *w[3];
    double *md[3];              /* the pressure-invisible part (I - S_c) u'_c (mode_damping) */
    double *fex[3], *beta, *epsv, *epsv_prev; /* epsv: vertex means of eps (end of step), of eps_prev */
    double *eps, *eps_prev, *deps, *p, *pc;
    double *sig[6];             /* eps_c D^c_i w_j for (i,j) = 01,02,10,12,20,21, padded cells */
    double *F[3], *Fs[3], *kf[3];
    double *s_new, *s_used;     /* continuity source deps/dt of this / the last step, padded */
    double *rhs, *sol;
    double *csum, *cabs;        /* per pressure component: sum of V deps/dt, of |V deps/dt| */
    int have_deps;
    double dvis;                /* this step's implicit viscous diagonal, 1/s (0: explicit) */
    hf_poisson *ps;
    int kv0, kv1;               /* this rank's z-planes of vertices [kv0, kv1) for the explicit
                                   terms (all of them, 0 .. n[2] + 1, unless distributed) */
    size_t *vb;                 /* distributed: the ranks' first padded vertex of their planes,
                                   size + 1 (hf_par_share); NULL on one rank */
    hf_gas_stats stats;
    double t;
    double p_ref, x_ref[3];     /* hydrostatic reference */
};

/* The probes' masks from the solid cells (probe.c; once, at init). */
void hf_gas_probe_masks(hf_gas *g);

static inline size_t VI(const hf_gas *g, int i, int j, int k)
{
    return (size_t)(i + GV) + (size_t)g->NV[0] * ((size_t)(j + GV) + (size_t)g->NV[1] * (size_t)(k + GV));
}
static inline size_t CP(const hf_gas *g, int i, int j, int k)
{
    return (size_t)(i + 1) + (size_t)g->NC[0] * ((size_t)(j + 1) + (size_t)g->NC[1] * (size_t)(k + 1));
}
static inline size_t FXI(const hf_gas *g, int i, int j, int k)
{
    return (size_t)i + (size_t)(g->n[0] + 1) * ((size_t)j + (size_t)g->n[1] * (size_t)k);
}
static inline size_t FYI(const hf_gas *g, int i, int j, int k)
{
    return (size_t)i + (size_t)g->n[0] * ((size_t)j + (size_t)(g->n[1] + 1) * (size_t)k);
}
static inline size_t FZI(const hf_gas *g, int i, int j, int k)
{
    return (size_t)i + (size_t)g->n[0] * ((size_t)j + (size_t)g->n[1] * (size_t)k);
}
static inline size_t FI(const hf_gas *g, int d, int i, int j, int k)
{
    return d == 0 ? FXI(g, i, j, k) : d == 1 ? FYI(g, i, j, k) : FZI(g, i, j, k);
}
static inline int solid_at(const hf_gas *g, int i, int j, int k)
{
    return g->grid.solid[hf_cfd_cell_index(&g->grid, i, j, k)];
}

#endif
