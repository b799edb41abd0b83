/*
 * The pressure equation through hypre's structured-grid interface (gas.pressure_solver =
 * hypre; see poisson.c for the operator and docs/gas.md for the comparison with our own
 * multigrid).
 *
 * Grid: one box, the cells (0, 0, 0) .. (nx-1, ny-1, nz-1), on MPI_COMM_SELF; distributed
 * (hf_poisson_hypre_opts.distributed on several ranks): on the run's communicator
 * (hf_par_comm()), each rank the box of its z-planes of cells [k0, k1) (near-equal parts;
 * none when there are more ranks than planes). Every rank passes the whole b and gets the
 * whole x (its planes from hypre, the others shared from their ranks: hf_par_share); or, for
 * a split grid's part (gas_split.c: hf_hypre_assemble_part, hf_hypre_solve_part), the matrix
 * from the part's own coefficients and b and x of the rank's box alone. Matrix: the 7-point stencil (centre, -x, +x, -y, +y,
 * -z, +z), full storage; row c: diagonal diag_c (the sum of the six face coefficients, so a
 * boundary face with k > 0 is the Dirichlet neighbour x = 0 and one with k = 0 is Neumann,
 * plus poisson.c's pin of a closed component), off-diagonals -k_f towards the neighbours in
 * the grid, 0 across the box faces (hypre wants no coefficient leaving the grid). Inactive
 * cells (every k = 0) are identity rows with b = 0, so x = 0 there.
 *
 * Solver: HYPRE_StructPCG with the two-norm test, which stops when <r, r> / <b, b> <
 * max(rtol^2, atol^2 / <b, b>), i.e. |r| < max(rtol |b|, atol) on the recursive residual: the
 * test of our own PCG (there <=; the difference is a set of measure zero). b = 0 returns x = 0
 * as ours does. The preconditioner is one PFMG V-cycle (or one SMG cycle) from a zero guess
 * with tolerance 0; the true residual is computed by poisson.c from the returned x.
 * PCG and its preconditioner are set up again after every new matrix (the coefficients change
 * every gas step).
 */
#include "cfd/poisson_internal.h"
#include "par/par.h"
#include "par/par_mpi.h"

#include <HYPRE.h>
#include <HYPRE_struct_ls.h>
#include <HYPRE_utilities.h>
#include <math.h>
#include <mpi.h>
#include <stdlib.h>
#include <string.h>

struct hf_hypre {
    int n[3];
    size_t N;
    MPI_Comm comm;    /* MPI_COMM_SELF, or the run's ranks (distributed) */
    int k0, k1;       /* this rank's z-planes of cells [k0, k1) (all of them: 0, n[2]) */
    size_t *bounds;   /* distributed: the ranks' first cells, size + 1 (hf_par_share) */
    hf_poisson_hypre_opts o;
    HYPRE_StructGrid grid;
    HYPRE_StructStencil stencil;
    HYPRE_StructMatrix A;
    HYPRE_StructVector b, x;
    HYPRE_StructSolver pcg, pre;
    int have_solver;
    double *values; /* 7 values a cell of this rank's box, then reused */
};

void hf_poisson_hypre_default(hf_poisson_hypre_opts *o)
{
    o->precond = 0;    /* PFMG */
    o->relax_type = 2; /* symmetric red-black Gauss-Seidel */
    o->rap_type = 0;   /* Galerkin */
    o->skip_relax = 1; /* the fastest on the hopper's grids (docs/gas.md) */
    o->pre = 1;
    o->post = 1;
    o->distributed = 0;
}

/* MPI and hypre, started once per process. When this file started MPI, it ends it (and
 * hypre) at exit, unless somebody ended MPI first. */
static int mpi_ours, hypre_started;

static void finish_at_exit(void)
{
    int fin = 0;
    MPI_Finalized(&fin);
    if (fin) return;
    if (hypre_started) HYPRE_Finalize();
    if (mpi_ours) MPI_Finalize();
}

static int start_once(void)
{
    if (hypre_started) return 1;
    int init = 0, fin = 0;
    MPI_Initialized(&init);
    MPI_Finalized(&fin);
    if (fin) return 0;
    if (!init) {
        if (MPI_Init(NULL, NULL) != MPI_SUCCESS) return 0;
        mpi_ours = 1;
    }
    if (HYPRE_Init() != 0) return 0;
    hypre_started = 1;
    if (mpi_ours) atexit(finish_at_exit);
    return 1;
}

static void drop_solver(hf_hypre *h)
{
    if (!h->have_solver) return;
    HYPRE_StructPCGDestroy(h->pcg);
    if (h->o.precond == 0) HYPRE_StructPFMGDestroy(h->pre);
    else if (h->o.precond == 1) HYPRE_StructSMGDestroy(h->pre);
    h->have_solver = 0;
}

void hf_hypre_free(hf_hypre *h)
{
    if (!h) return;
    drop_solver(h);
    if (h->x) HYPRE_StructVectorDestroy(h->x);
    if (h->b) HYPRE_StructVectorDestroy(h->b);
    if (h->A) HYPRE_StructMatrixDestroy(h->A);
    if (h->stencil) HYPRE_StructStencilDestroy(h->stencil);
    if (h->grid) HYPRE_StructGridDestroy(h->grid);
    free(h->values);
    free(h->bounds);
    free(h);
}

hf_status hf_hypre_create(hf_hypre **out, const int n[3], const hf_poisson_hypre_opts *o)
{
    if (!out || !n || !o || n[0] < 1 || n[1] < 1 || n[2] < 1) return HF_EINVAL;
    if (o->precond < 0 || o->precond > 2 || o->relax_type < 0 || o->relax_type > 3 ||
        o->rap_type < 0 || o->rap_type > 1 || o->skip_relax < 0 || o->skip_relax > 1 ||
        o->pre < 0 || o->pre > 10 || o->post < 0 || o->post > 10 ||
        (o->distributed != 0 && o->distributed != 1))
        return HF_EINVAL;
    *out = NULL;
    if (!start_once()) return HF_EINVAL;
    hf_hypre *h = calloc(1, sizeof *h);
    if (!h) return HF_ENOMEM;
    memcpy(h->n, n, sizeof h->n);
    h->N = (size_t)n[0] * n[1] * n[2];
    h->o = *o;
    h->comm = MPI_COMM_SELF;
    h->k0 = 0;
    h->k1 = n[2];
    const int R = o->distributed ? hf_par_size() : 1;
    if (R > 1) {
        const int r = hf_par_rank();
        h->comm = hf_par_comm();
        h->k0 = (int)hf_par_part((size_t)n[2], r, R);
        h->k1 = (int)hf_par_part((size_t)n[2], r + 1, R);
        h->bounds = malloc(((size_t)R + 1) * sizeof *h->bounds);
        if (!h->bounds) { free(h); return HF_ENOMEM; }
        for (int q = 0; q <= R; q++)
            h->bounds[q] = hf_par_part((size_t)n[2], q, R) * (size_t)n[0] * (size_t)n[1];
    }
    const size_t nbox = (size_t)(h->k1 - h->k0) * (size_t)n[0] * (size_t)n[1];
    h->values = malloc(7 * (nbox ? nbox : 1) * sizeof(double)); /* (this rank's box only) */
    if (!h->values) { free(h->bounds); free(h); return HF_ENOMEM; }
    HYPRE_Int lo[3] = {0, 0, h->k0}, hi[3] = {n[0] - 1, n[1] - 1, h->k1 - 1};
    int err = HYPRE_StructGridCreate(h->comm, 3, &h->grid);
    if (h->k1 > h->k0) /* (a rank with no planes holds no box) */
        err |= HYPRE_StructGridSetExtents(h->grid, lo, hi);
    err |= HYPRE_StructGridAssemble(h->grid);
    err |= HYPRE_StructStencilCreate(3, 7, &h->stencil);
    static HYPRE_Int off[7][3] = {{0, 0, 0}, {-1, 0, 0}, {1, 0, 0}, {0, -1, 0},
                                  {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
    for (HYPRE_Int e = 0; e < 7; e++) err |= HYPRE_StructStencilSetElement(h->stencil, e, off[e]);
    err |= HYPRE_StructMatrixCreate(h->comm, h->grid, h->stencil, &h->A);
    err |= HYPRE_StructMatrixInitialize(h->A);
    err |= HYPRE_StructVectorCreate(h->comm, h->grid, &h->b);
    err |= HYPRE_StructVectorInitialize(h->b);
    err |= HYPRE_StructVectorCreate(h->comm, h->grid, &h->x);
    err |= HYPRE_StructVectorInitialize(h->x);
    if (err) {
        HYPRE_ClearAllErrors();
        hf_hypre_free(h);
        return HF_EINVAL;
    }
    *out = h;
    return HF_OK;
}

#define FXI(i, j, k) ((size_t)(i) + (size_t)(nx + 1) * ((size_t)(j) + (size_t)ny * (size_t)(k)))
#define FYI(i, j, k) ((size_t)(i) + (size_t)nx * ((size_t)(j) + (size_t)(ny + 1) * (size_t)(k)))
#define FZI(i, j, k) ((size_t)(i) + (size_t)nx * ((size_t)(j) + (size_t)ny * (size_t)(k)))

/* The 7 matrix values of this rank's box into h->values, from face coefficients whose z-plane
 * k is the grid's plane k + z0 (the whole grid's arrays: z0 = 0; a part of a split grid: its
 * first plane) and a diagonal over the box's cells (diag NULL: the sum of the six faces, kept
 * in out_diag when not NULL). */
static void fill_values(hf_hypre *h, const double *kx, const double *ky, const double *kz,
                        int z0, const double *diag, double *out_diag)
{
    const int nx = h->n[0], ny = h->n[1], nz = h->n[2];
    double *v = h->values;
    size_t c = (size_t)h->k0 * (size_t)nx * (size_t)ny, q = 0;
    for (int k = h->k0; k < h->k1; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++, c++, q++, v += 7) {
                const int l = k - z0;
                const double d = diag ? diag[c]
                                      : kx[FXI(i, j, l)] + kx[FXI(i + 1, j, l)] + ky[FYI(i, j, l)] +
                                            ky[FYI(i, j + 1, l)] + kz[FZI(i, j, l)] +
                                            kz[FZI(i, j, l + 1)];
                if (out_diag) out_diag[q] = d;
                if (!(d > 0.0)) {
                    v[0] = 1.0;
                    v[1] = v[2] = v[3] = v[4] = v[5] = v[6] = 0.0;
                    continue;
                }
                v[0] = d;
                v[1] = i > 0 ? -kx[FXI(i, j, l)] : 0.0;
                v[2] = i < nx - 1 ? -kx[FXI(i + 1, j, l)] : 0.0;
                v[3] = j > 0 ? -ky[FYI(i, j, l)] : 0.0;
                v[4] = j < ny - 1 ? -ky[FYI(i, j + 1, l)] : 0.0;
                v[5] = k > 0 ? -kz[FZI(i, j, l)] : 0.0;
                v[6] = k < nz - 1 ? -kz[FZI(i, j, l + 1)] : 0.0;
            }
}

static hf_status setup(hf_hypre *h);

hf_status hf_hypre_assemble(hf_hypre *h, const double *kx, const double *ky, const double *kz,
                            const double *diag)
{
    fill_values(h, kx, ky, kz, 0, diag, NULL);
    return setup(h);
}

hf_status hf_hypre_assemble_part(hf_hypre *h, const double *kx, const double *ky,
                                 const double *kz, int z0, double *diag)
{
    fill_values(h, kx, ky, kz, z0, NULL, diag);
    return setup(h);
}

/* The matrix from h->values, and PCG with its preconditioner set up on it. */
static hf_status setup(hf_hypre *h)
{
    const int nx = h->n[0], ny = h->n[1];
    HYPRE_Int lo[3] = {0, 0, h->k0}, hi[3] = {nx - 1, ny - 1, h->k1 - 1};
    HYPRE_Int ent[7] = {0, 1, 2, 3, 4, 5, 6};
    const int mine = h->k1 > h->k0;
    drop_solver(h);
    int err = mine ? HYPRE_StructMatrixSetBoxValues(h->A, lo, hi, 7, ent, h->values) : 0;
    err |= HYPRE_StructMatrixAssemble(h->A);
    /* PCG's set-up wants the vectors; their values do not matter here */
    memset(h->values, 0, (size_t)(h->k1 - h->k0) * (size_t)nx * (size_t)ny * sizeof(double));
    if (mine) err |= HYPRE_StructVectorSetBoxValues(h->b, lo, hi, h->values);
    err |= HYPRE_StructVectorAssemble(h->b);
    if (mine) err |= HYPRE_StructVectorSetBoxValues(h->x, lo, hi, h->values);
    err |= HYPRE_StructVectorAssemble(h->x);
    err |= HYPRE_StructPCGCreate(h->comm, &h->pcg);
    err |= HYPRE_StructPCGSetTwoNorm(h->pcg, 1);
    err |= HYPRE_StructPCGSetRelChange(h->pcg, 0);
    err |= HYPRE_StructPCGSetLogging(h->pcg, 0);
    err |= HYPRE_StructPCGSetPrintLevel(h->pcg, 0);
    if (h->o.precond == 0) {
        err |= HYPRE_StructPFMGCreate(h->comm, &h->pre);
        err |= HYPRE_StructPFMGSetMaxIter(h->pre, 1);
        err |= HYPRE_StructPFMGSetTol(h->pre, 0.0);
        err |= HYPRE_StructPFMGSetZeroGuess(h->pre);
        err |= HYPRE_StructPFMGSetRelaxType(h->pre, h->o.relax_type);
        err |= HYPRE_StructPFMGSetRAPType(h->pre, h->o.rap_type);
        err |= HYPRE_StructPFMGSetNumPreRelax(h->pre, h->o.pre);
        err |= HYPRE_StructPFMGSetNumPostRelax(h->pre, h->o.post);
        err |= HYPRE_StructPFMGSetSkipRelax(h->pre, h->o.skip_relax);
        err |= HYPRE_StructPCGSetPrecond(h->pcg, HYPRE_StructPFMGSolve, HYPRE_StructPFMGSetup,
                                         h->pre);
    } else if (h->o.precond == 1) {
        err |= HYPRE_StructSMGCreate(h->comm, &h->pre);
        err |= HYPRE_StructSMGSetMemoryUse(h->pre, 0);
        err |= HYPRE_StructSMGSetMaxIter(h->pre, 1);
        err |= HYPRE_StructSMGSetTol(h->pre, 0.0);
        err |= HYPRE_StructSMGSetZeroGuess(h->pre);
        err |= HYPRE_StructSMGSetNumPreRelax(h->pre, h->o.pre);
        err |= HYPRE_StructSMGSetNumPostRelax(h->pre, h->o.post);
        err |= HYPRE_StructPCGSetPrecond(h->pcg, HYPRE_StructSMGSolve, HYPRE_StructSMGSetup,
                                         h->pre);
    }
    h->have_solver = 1;
    err |= HYPRE_StructPCGSetup(h->pcg, h->A, h->b, h->x);
    if (err) {
        HYPRE_ClearAllErrors();
        drop_solver(h);
        return HF_EINVAL;
    }
    return HF_OK;
}

/* PCG on this rank's box: b and x its cells' (bn: |b| over the whole grid); *err_out the
 * error of getting x back (left to the caller, who may have a collective to reach first). */
static hf_status solve_box(hf_hypre *h, const double *b, double *x, double bn, double rtol,
                           double atol, int max_iter, int *iters, int *converged, int *err_out)
{
    HYPRE_Int lo[3] = {0, 0, h->k0}, hi[3] = {h->n[0] - 1, h->n[1] - 1, h->k1 - 1};
    const int mine = h->k1 > h->k0;
    const size_t nc = (size_t)(h->k1 - h->k0) * (size_t)h->n[0] * (size_t)h->n[1];
    memset(h->values, 0, nc * sizeof(double));
    int err = mine ? HYPRE_StructVectorSetBoxValues(h->x, lo, hi, h->values) : 0;
    err |= HYPRE_StructVectorAssemble(h->x);
    memcpy(h->values, b, nc * sizeof(double));
    if (mine) err |= HYPRE_StructVectorSetBoxValues(h->b, lo, hi, h->values);
    err |= HYPRE_StructVectorAssemble(h->b);
    err |= HYPRE_StructPCGSetTol(h->pcg, rtol);
    err |= HYPRE_StructPCGSetAbsoluteTol(h->pcg, atol);
    err |= HYPRE_StructPCGSetMaxIter(h->pcg, max_iter);
    if (err) { HYPRE_ClearAllErrors(); return HF_EINVAL; }
    /* non-convergence is an error flag of its own (HYPRE_ERROR_CONV); the test below decides */
    int serr = HYPRE_StructPCGSolve(h->pcg, h->A, h->b, h->x);
    HYPRE_Int it = 0;
    HYPRE_Real rel = 0.0;
    HYPRE_StructPCGGetNumIterations(h->pcg, &it);
    HYPRE_StructPCGGetFinalRelativeResidualNorm(h->pcg, &rel);
    HYPRE_ClearAllErrors();
    if (serr & ~HYPRE_ERROR_CONV) return HF_EINVAL;
    *iters = (int)it;
    /* hypre's own test, as PCG's last recursive residual met it (the slack covers the square
     * root of its <r, r> / <b, b>) */
    *converged = bn == 0.0 || rel * bn <= fmax(rtol * bn, atol) * (1.0 + 1e-12);
    *err_out = mine ? HYPRE_StructVectorGetBoxValues(h->x, lo, hi, x) : 0;
    return HF_OK;
}

hf_status hf_hypre_solve(hf_hypre *h, const double *b, double *x, double rtol, double atol,
                         int max_iter, int *iters, int *converged)
{
    if (!h->have_solver) return HF_EINVAL;
    const size_t c0 = (size_t)h->k0 * (size_t)h->n[0] * (size_t)h->n[1];
    double bb = 0.0;
    for (size_t c = 0; c < h->N; c++) bb += b[c] * b[c];
    int err = 0;
    hf_status st = solve_box(h, b + c0, x + c0, sqrt(bb), rtol, atol, max_iter, iters,
                             converged, &err);
    if (st != HF_OK) return st;
    /* (every rank reaches the share: an error is reported after it, on every rank) */
    if (h->bounds) {
        err = hf_par_any(err != 0);
        hf_par_share(x, h->bounds);
    }
    if (err) { HYPRE_ClearAllErrors(); return HF_EINVAL; }
    return HF_OK;
}

hf_status hf_hypre_solve_part(hf_hypre *h, const double *b, double *x, double bn, double rtol,
                              double atol, int max_iter, int *iters, int *converged)
{
    if (!h->have_solver) return HF_EINVAL;
    int err = 0;
    hf_status st = solve_box(h, b, x, bn, rtol, atol, max_iter, iters, converged, &err);
    if (hf_par_any(st != HF_OK || err != 0)) {
        HYPRE_ClearAllErrors();
        return HF_EINVAL;
    }
    return HF_OK;
}
