/*
 * The pressure-correction equation of the gas solver: conjugate gradients preconditioned by
 * a geometric multigrid V-cycle.
 *
 * Equation. gas.c assembles div(c grad p') = (rho_g / dt)(div u'* + deps/dt) (the discrete
 * form of Eq. 39 imposed on the predicted velocity, c = eps / (1 + dt beta / rho_g)) as the
 * symmetric positive (semi)definite 7-point system
 *
 *     (A x)_c = sum_{faces f of c} k_f (x_c - x_nb(f)) = b_c,     k_f = h c_f >= 0,
 *
 * with a boundary face acting as a Dirichlet neighbour x = 0 (open face, k = 2 h c) or not at
 * all (wall, k = 0). Solid cells have every k = 0 and drop out.
 *
 * Solver. PCG (Hestenes-Stiefel) stopped on the recursive residual, the true residual reported.
 * Preconditioner: one symmetric V-cycle. Coarsening by 2 x 2 x 2 agglomeration (a direction of
 * one cell is not coarsened; an odd count leaves a last coarse cell of one fine cell); coarse
 * face coefficients are the sum of the fine ones on the coarse face times (fine spacing /
 * coarse spacing) across it, i.e. the same operator re-discretised on the coarse cells (the
 * Galerkin product P^T A P with piecewise-constant P would be twice as stiff for the Laplacian
 * and converges worse). Restriction: sum of the children's residuals (P^T); prolongation:
 * injection (P). Smoother: red-black Gauss-Seidel, two sweeps red-then-black before and
 * black-then-red after, so that the cycle is a symmetric operator; on the coarsest level
 * (one cell, or at most 8 cells) 30 symmetric sweeps. With a symmetric convergent smoother and
 * SPD coarse operators the cycle is SPD, as PCG needs.
 * Singular case: each connected component of active cells that reaches no Dirichlet face
 * (a closed box, or a pocket sealed off by solid cells) has the constants as null space; b is
 * projected to zero mean over each such component, as are the residual and the
 * preconditioned residual each iteration, and x is returned with zero mean there.
 * Jacobi (diagonal) preconditioning is kept for comparison (test_cfd reports the scaling).
 * hypre (gas.pressure_solver = hypre, poisson_hypre.c): the same operator in hypre's
 * structured-grid PCG with PFMG, driven from here: the components, the right-hand side, the
 * projections and the true residual are this file's. hypre has no null-space projection, so
 * a closed component is pinned: its first cell gets its own diagonal once more (as if it had
 * a Dirichlet neighbour), which makes the operator regular; with b of zero mean on the
 * component the pinned system's solution has x = 0 in the pinned cell (the column sums of the
 * singular operator vanish, so sum b = k x_pin) and solves the singular one, and x is then
 * projected to zero mean as with the multigrid.
 * Departure: the paper does not say how its pressure equation was solved.
 */
#include "cfd/cfd.h"
#include "cfd/poisson_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MG_MAX_LEVELS 32
#define MG_PRE 2
#define MG_COARSE_SWEEPS 30

typedef struct mg_level {
    int n[3];
    size_t N;
    double *kx, *ky, *kz; /* face coefficients incl. boundary faces */
    double *diag;         /* sum of all face coefficients of the cell */
    double *x, *b, *r;    /* work (level > 0: x, b; all: r) */
} mg_level;

struct hf_poisson {
    int nlev;
    mg_level lev[MG_MAX_LEVELS];
    int singular;             /* some connected component of active cells has no Dirichlet face */
    int ncomp;                /* connected components of active cells (through faces k > 0) */
    int *label;               /* per cell: its component, -1 inactive */
    size_t *stack;            /* flood-fill work */
    unsigned char *comp_open; /* per component: touches a Dirichlet face */
    size_t *comp_count;       /* per component: cells */
    double *comp_sum;         /* per component: work */
    double *r, *z, *p, *q;    /* PCG work on level 0 */
    hf_poisson_solver solver; /* multigrid (default) or hypre */
    hf_hypre *hypre;          /* hypre's objects when solver = hypre */
    double *hdiag;            /* hypre: the diagonal with the pins of closed components */
};

static size_t nfx(const int n[3]) { return (size_t)(n[0] + 1) * n[1] * n[2]; }
static size_t nfy(const int n[3]) { return (size_t)n[0] * (n[1] + 1) * n[2]; }
static size_t nfz(const int n[3]) { return (size_t)n[0] * n[1] * (n[2] + 1); }

#define FX(L, i, j, k) ((L)->kx[(size_t)(i) + (size_t)((L)->n[0] + 1) * ((size_t)(j) + (size_t)(L)->n[1] * (size_t)(k))])
#define FY(L, i, j, k) ((L)->ky[(size_t)(i) + (size_t)(L)->n[0] * ((size_t)(j) + (size_t)((L)->n[1] + 1) * (size_t)(k))])
#define FZ(L, i, j, k) ((L)->kz[(size_t)(i) + (size_t)(L)->n[0] * ((size_t)(j) + (size_t)(L)->n[1] * (size_t)(k))])
#define CI(L, i, j, k) ((size_t)(i) + (size_t)(L)->n[0] * ((size_t)(j) + (size_t)(L)->n[1] * (size_t)(k)))

static void level_free(mg_level *L)
{
    free(L->kx); free(L->ky); free(L->kz); free(L->diag);
    free(L->x); free(L->b); free(L->r);
    memset(L, 0, sizeof *L);
}

static int level_alloc(mg_level *L, const int n[3])
{
    memcpy(L->n, n, sizeof L->n);
    L->N = (size_t)n[0] * n[1] * n[2];
    L->kx = calloc(nfx(n), sizeof(double));
    L->ky = calloc(nfy(n), sizeof(double));
    L->kz = calloc(nfz(n), sizeof(double));
    L->diag = calloc(L->N, sizeof(double));
    L->x = calloc(L->N, sizeof(double));
    L->b = calloc(L->N, sizeof(double));
    L->r = calloc(L->N, sizeof(double));
    return L->kx && L->ky && L->kz && L->diag && L->x && L->b && L->r;
}

void hf_poisson_free(hf_poisson *ps)
{
    if (!ps) return;
    for (int l = 0; l < ps->nlev; l++) level_free(&ps->lev[l]);
    free(ps->r); free(ps->z); free(ps->p); free(ps->q);
    free(ps->label); free(ps->stack); free(ps->comp_open); free(ps->comp_count); free(ps->comp_sum);
    hf_hypre_free(ps->hypre);
    free(ps->hdiag);
    free(ps);
}

hf_status hf_poisson_init(hf_poisson **out, const int n[3])
{
    if (!out || !n || n[0] < 1 || n[1] < 1 || n[2] < 1) return HF_EINVAL;
    *out = NULL;
    hf_poisson *ps = calloc(1, sizeof *ps);
    if (!ps) return HF_ENOMEM;
    int m[3] = {n[0], n[1], n[2]};
    for (;;) {
        if (!level_alloc(&ps->lev[ps->nlev], m)) { ps->nlev++; hf_poisson_free(ps); return HF_ENOMEM; }
        ps->nlev++;
        size_t N = (size_t)m[0] * m[1] * m[2];
        if (N <= 8 || ps->nlev == MG_MAX_LEVELS) break;
        for (int d = 0; d < 3; d++) m[d] = m[d] > 1 ? (m[d] + 1) / 2 : 1;
    }
    size_t N = ps->lev[0].N;
    ps->r = malloc(N * sizeof(double));
    ps->z = malloc(N * sizeof(double));
    ps->p = malloc(N * sizeof(double));
    ps->q = malloc(N * sizeof(double));
    ps->label = malloc(N * sizeof(int));
    ps->stack = malloc(N * sizeof(size_t));
    ps->comp_open = malloc(N);
    ps->comp_count = malloc(N * sizeof(size_t));
    ps->comp_sum = malloc(N * sizeof(double));
    if (!ps->r || !ps->z || !ps->p || !ps->q || !ps->label || !ps->stack || !ps->comp_open ||
        !ps->comp_count || !ps->comp_sum) {
        hf_poisson_free(ps);
        return HF_ENOMEM;
    }
    *out = ps;
    return HF_OK;
}

int hf_poisson_levels(const hf_poisson *ps) { return ps->nlev; }

hf_status hf_poisson_set_solver(hf_poisson *ps, hf_poisson_solver solver,
                                const hf_poisson_hypre_opts *o)
{
    if (!ps || (solver != HF_POISSON_MULTIGRID && solver != HF_POISSON_HYPRE)) return HF_EINVAL;
    hf_hypre_free(ps->hypre);
    ps->hypre = NULL;
    ps->solver = HF_POISSON_MULTIGRID;
    if (solver == HF_POISSON_MULTIGRID) return HF_OK;
    hf_poisson_hypre_opts d;
    hf_poisson_hypre_default(&d);
    if (!ps->hdiag && !(ps->hdiag = malloc(ps->lev[0].N * sizeof(double)))) return HF_ENOMEM;
    hf_status st = hf_hypre_create(&ps->hypre, ps->lev[0].n, o ? o : &d);
    if (st != HF_OK) return st;
    ps->solver = HF_POISSON_HYPRE;
    return HF_OK;
}

hf_poisson_solver hf_poisson_get_solver(const hf_poisson *ps) { return ps->solver; }

static void level_diag(mg_level *L)
{
    const int nx = L->n[0], ny = L->n[1], nz = L->n[2];
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++)
                L->diag[CI(L, i, j, k)] = FX(L, i, j, k) + FX(L, i + 1, j, k) + FY(L, i, j, k) +
                                          FY(L, i, j + 1, k) + FZ(L, i, j, k) + FZ(L, i, j, k + 1);
}

/* Coarse coefficients from the fine ones: sum over the fine faces on the coarse face, times
 * the ratio of normal spacings (1/2 where that direction is coarsened). */
static void coarsen(const mg_level *F, mg_level *C)
{
    const int cx = C->n[0] < F->n[0], cy = C->n[1] < F->n[1], cz = C->n[2] < F->n[2];
    memset(C->kx, 0, nfx(C->n) * sizeof(double));
    memset(C->ky, 0, nfy(C->n) * sizeof(double));
    memset(C->kz, 0, nfz(C->n) * sizeof(double));
    /* x faces: a fine face at i maps to a coarse face when i is a coarse face position. */
    for (int k = 0; k < F->n[2]; k++)
        for (int j = 0; j < F->n[1]; j++)
            for (int i = 0; i <= F->n[0]; i++) {
                int I;
                if (cx) {
                    if (i == F->n[0]) I = C->n[0];
                    else if (i % 2) continue;
                    else I = i / 2;
                } else I = i;
                FX(C, I, cy ? j / 2 : j, cz ? k / 2 : k) += FX(F, i, j, k) * (cx ? 0.5 : 1.0);
            }
    for (int k = 0; k < F->n[2]; k++)
        for (int j = 0; j <= F->n[1]; j++) {
            int J;
            if (cy) {
                if (j == F->n[1]) J = C->n[1];
                else if (j % 2) continue;
                else J = j / 2;
            } else J = j;
            for (int i = 0; i < F->n[0]; i++)
                FY(C, cx ? i / 2 : i, J, cz ? k / 2 : k) += FY(F, i, j, k) * (cy ? 0.5 : 1.0);
        }
    for (int k = 0; k <= F->n[2]; k++) {
        int K;
        if (cz) {
            if (k == F->n[2]) K = C->n[2];
            else if (k % 2) continue;
            else K = k / 2;
        } else K = k;
        for (int j = 0; j < F->n[1]; j++)
            for (int i = 0; i < F->n[0]; i++)
                FZ(C, cx ? i / 2 : i, cy ? j / 2 : j, K) += FZ(F, i, j, k) * (cz ? 0.5 : 1.0);
    }
    level_diag(C);
}

/* Connected components of the active cells through faces with k > 0 (flood fill), and
 * whether each reaches a Dirichlet (open) boundary face. A component that does not is a
 * closed pocket: its operator is singular and its right-hand side is projected to zero mean. */
static void label_components(hf_poisson *ps)
{
    const mg_level *L = &ps->lev[0];
    const int nx = L->n[0], ny = L->n[1], nz = L->n[2];
    const size_t sxy = (size_t)nx * ny;
    for (size_t c = 0; c < L->N; c++) ps->label[c] = -1;
    ps->ncomp = 0;
    ps->singular = 0;
    for (size_t c0 = 0; c0 < L->N; c0++) {
        if (ps->label[c0] >= 0 || !(L->diag[c0] > 0.0)) continue;
        int id = ps->ncomp++;
        size_t top = 0, count = 0;
        unsigned char open = 0;
        ps->stack[top++] = c0;
        ps->label[c0] = id;
        while (top) {
            size_t c = ps->stack[--top];
            count++;
            int i = (int)(c % nx), j = (int)((c / nx) % ny), k = (int)(c / sxy);
            if ((i == 0 && FX(L, 0, j, k) > 0) || (i == nx - 1 && FX(L, nx, j, k) > 0) ||
                (j == 0 && FY(L, i, 0, k) > 0) || (j == ny - 1 && FY(L, i, ny, k) > 0) ||
                (k == 0 && FZ(L, i, j, 0) > 0) || (k == nz - 1 && FZ(L, i, j, nz) > 0))
                open = 1;
            size_t nb[6];
            int m = 0;
            if (i > 0 && FX(L, i, j, k) > 0) nb[m++] = c - 1;
            if (i < nx - 1 && FX(L, i + 1, j, k) > 0) nb[m++] = c + 1;
            if (j > 0 && FY(L, i, j, k) > 0) nb[m++] = c - nx;
            if (j < ny - 1 && FY(L, i, j + 1, k) > 0) nb[m++] = c + nx;
            if (k > 0 && FZ(L, i, j, k) > 0) nb[m++] = c - sxy;
            if (k < nz - 1 && FZ(L, i, j, k + 1) > 0) nb[m++] = c + sxy;
            for (int q = 0; q < m; q++)
                if (ps->label[nb[q]] < 0) {
                    ps->label[nb[q]] = id;
                    ps->stack[top++] = nb[q];
                }
        }
        ps->comp_open[id] = open;
        ps->comp_count[id] = count;
        if (!open) ps->singular = 1;
    }
}

int hf_poisson_component(const hf_poisson *ps, size_t cell) { return ps->label[cell]; }
int hf_poisson_component_closed(const hf_poisson *ps, int id)
{
    return id >= 0 && id < ps->ncomp && !ps->comp_open[id];
}

hf_status hf_poisson_set_coeffs(hf_poisson *ps, const double *kx, const double *ky,
                                const double *kz)
{
    mg_level *L = &ps->lev[0];
    size_t a = nfx(L->n), b = nfy(L->n), c = nfz(L->n);
    for (size_t f = 0; f < a; f++) if (!(kx[f] >= 0.0) || !isfinite(kx[f])) return HF_EINVAL;
    for (size_t f = 0; f < b; f++) if (!(ky[f] >= 0.0) || !isfinite(ky[f])) return HF_EINVAL;
    for (size_t f = 0; f < c; f++) if (!(kz[f] >= 0.0) || !isfinite(kz[f])) return HF_EINVAL;
    memcpy(L->kx, kx, a * sizeof(double));
    memcpy(L->ky, ky, b * sizeof(double));
    memcpy(L->kz, kz, c * sizeof(double));
    level_diag(L);
    label_components(ps);
    if (ps->solver == HF_POISSON_HYPRE) {
        /* pin the first cell of each closed component (see the top of the file) */
        memcpy(ps->hdiag, L->diag, L->N * sizeof(double));
        for (int id = 0; id < ps->ncomp; id++) ps->comp_sum[id] = 0.0;
        for (size_t q = 0; q < L->N; q++) {
            int id = ps->label[q];
            if (id >= 0 && !ps->comp_open[id] && ps->comp_sum[id] == 0.0) {
                ps->comp_sum[id] = 1.0;
                ps->hdiag[q] += L->diag[q];
            }
        }
        return hf_hypre_assemble(ps->hypre, L->kx, L->ky, L->kz, ps->hdiag);
    }
    for (int l = 1; l < ps->nlev; l++) coarsen(&ps->lev[l - 1], &ps->lev[l]);
    return HF_OK;
}

static void apply_level(const mg_level *L, const double *x, double *y)
{
    const int nx = L->n[0], ny = L->n[1], nz = L->n[2];
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++) {
                size_t c = CI(L, i, j, k);
                if (!(L->diag[c] > 0.0)) { y[c] = 0.0; continue; }
                double s = L->diag[c] * x[c];
                if (i > 0) s -= FX(L, i, j, k) * x[c - 1];
                if (i < nx - 1) s -= FX(L, i + 1, j, k) * x[c + 1];
                if (j > 0) s -= FY(L, i, j, k) * x[c - nx];
                if (j < ny - 1) s -= FY(L, i, j + 1, k) * x[c + nx];
                if (k > 0) s -= FZ(L, i, j, k) * x[c - (size_t)nx * ny];
                if (k < nz - 1) s -= FZ(L, i, j, k + 1) * x[c + (size_t)nx * ny];
                y[c] = s;
            }
}

void hf_poisson_apply(const hf_poisson *ps, const double *x, double *y)
{
    apply_level(&ps->lev[0], x, y);
}

/* One Gauss-Seidel half sweep over the cells of one colour. */
static void gs_colour(const mg_level *L, const double *b, double *x, int colour)
{
    const int nx = L->n[0], ny = L->n[1], nz = L->n[2];
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++) {
            int i0 = (j + k + colour) & 1;
            for (int i = i0; i < nx; i += 2) {
                size_t c = CI(L, i, j, k);
                double d = L->diag[c];
                if (!(d > 0.0)) { x[c] = 0.0; continue; }
                double s = b[c];
                if (i > 0) s += FX(L, i, j, k) * x[c - 1];
                if (i < nx - 1) s += FX(L, i + 1, j, k) * x[c + 1];
                if (j > 0) s += FY(L, i, j, k) * x[c - nx];
                if (j < ny - 1) s += FY(L, i, j + 1, k) * x[c + nx];
                if (k > 0) s += FZ(L, i, j, k) * x[c - (size_t)nx * ny];
                if (k < nz - 1) s += FZ(L, i, j, k + 1) * x[c + (size_t)nx * ny];
                x[c] = s / d;
            }
        }
}

static void vcycle(hf_poisson *ps, int l, const double *b, double *x)
{
    mg_level *L = &ps->lev[l];
    memset(x, 0, L->N * sizeof(double));
    if (l == ps->nlev - 1) {
        if (L->N == 1) { x[0] = L->diag[0] > 0.0 ? b[0] / L->diag[0] : 0.0; return; }
        for (int s = 0; s < MG_COARSE_SWEEPS; s++) gs_colour(L, b, x, 0), gs_colour(L, b, x, 1);
        for (int s = 0; s < MG_COARSE_SWEEPS; s++) gs_colour(L, b, x, 1), gs_colour(L, b, x, 0);
        return;
    }
    for (int s = 0; s < MG_PRE; s++) gs_colour(L, b, x, 0), gs_colour(L, b, x, 1);
    apply_level(L, x, L->r);
    for (size_t c = 0; c < L->N; c++) L->r[c] = b[c] - L->r[c];
    mg_level *C = &ps->lev[l + 1];
    memset(C->b, 0, C->N * sizeof(double));
    const int cx = C->n[0] < L->n[0], cy = C->n[1] < L->n[1], cz = C->n[2] < L->n[2];
    for (int k = 0; k < L->n[2]; k++)
        for (int j = 0; j < L->n[1]; j++)
            for (int i = 0; i < L->n[0]; i++)
                C->b[CI(C, cx ? i / 2 : i, cy ? j / 2 : j, cz ? k / 2 : k)] += L->r[CI(L, i, j, k)];
    vcycle(ps, l + 1, C->b, C->x);
    for (int k = 0; k < L->n[2]; k++)
        for (int j = 0; j < L->n[1]; j++)
            for (int i = 0; i < L->n[0]; i++) {
                size_t c = CI(L, i, j, k);
                if (L->diag[c] > 0.0) x[c] += C->x[CI(C, cx ? i / 2 : i, cy ? j / 2 : j, cz ? k / 2 : k)];
            }
    for (int s = 0; s < MG_PRE; s++) gs_colour(L, b, x, 1), gs_colour(L, b, x, 0);
}

static double dot(const double *a, const double *b, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* Remove the mean over each closed component (and zero the inactive cells). */
static void project_mean(const hf_poisson *ps, double *v)
{
    const mg_level *L = &ps->lev[0];
    for (int c = 0; c < ps->ncomp; c++) ps->comp_sum[c] = 0.0;
    for (size_t i = 0; i < L->N; i++)
        if (ps->label[i] >= 0) ps->comp_sum[ps->label[i]] += v[i];
    for (int c = 0; c < ps->ncomp; c++) ps->comp_sum[c] = ps->comp_open[c] ? 0.0 : ps->comp_sum[c] / (double)ps->comp_count[c];
    for (size_t i = 0; i < L->N; i++) v[i] = ps->label[i] >= 0 ? v[i] - ps->comp_sum[ps->label[i]] : 0.0;
}

static void precondition(hf_poisson *ps, int precond, const double *r, double *z)
{
    const mg_level *L = &ps->lev[0];
    if (precond == 1) {
        for (size_t i = 0; i < L->N; i++) z[i] = L->diag[i] > 0.0 ? r[i] / L->diag[i] : 0.0;
    } else {
        vcycle(ps, 0, r, z);
    }
    if (ps->singular) project_mean(ps, z);
}

hf_status hf_poisson_solve(hf_poisson *ps, const double *b, double *x, double rtol, double atol,
                           int max_iter, int precond, int *iters, double *relres,
                           double *absres)
{
    const mg_level *L = &ps->lev[0];
    const size_t N = L->N;
    double *r = ps->r, *z = ps->z, *p = ps->p, *q = ps->q;
    for (size_t i = 0; i < N; i++) {
        if (!isfinite(b[i])) return HF_ENONFINITE;
        r[i] = L->diag[i] > 0.0 ? b[i] : 0.0;
        x[i] = 0.0;
    }
    if (ps->singular) project_mean(ps, r);
    double bnorm = sqrt(dot(r, r, N));
    double tol = fmax(rtol * bnorm, atol);
    int it = 0;
    hf_status st = HF_OK;
    double rr = bnorm * bnorm;
    if (ps->solver == HF_POISSON_HYPRE && sqrt(rr) > tol) {
        int conv = 1;
        st = hf_hypre_solve(ps->hypre, r, x, rtol, atol, max_iter, &it, &conv);
        if (st == HF_OK && !conv) st = HF_ECONVERGE;
        if (st == HF_EINVAL) return st;
    } else if (sqrt(rr) > tol) {
        precondition(ps, precond, r, z);
        memcpy(p, z, N * sizeof(double));
        double rz = dot(r, z, N);
        for (;;) {
            if (it >= max_iter) { st = HF_ECONVERGE; break; }
            apply_level(L, p, q);
            double pq = dot(p, q, N);
            if (!(pq > 0.0)) { st = HF_ECONVERGE; break; }
            double alpha = rz / pq;
            for (size_t i = 0; i < N; i++) { x[i] += alpha * p[i]; r[i] -= alpha * q[i]; }
            if (ps->singular) project_mean(ps, r);
            it++;
            rr = dot(r, r, N);
            if (sqrt(rr) <= tol) break;
            precondition(ps, precond, r, z);
            double rz1 = dot(r, z, N);
            double beta = rz1 / rz;
            rz = rz1;
            for (size_t i = 0; i < N; i++) p[i] = z[i] + beta * p[i];
        }
    }
    if (ps->singular) project_mean(ps, x);
    /* true residual */
    apply_level(L, x, q);
    for (size_t i = 0; i < N; i++) q[i] = (L->diag[i] > 0.0 ? b[i] : 0.0) - q[i];
    if (ps->singular) project_mean(ps, q);
    double tr = sqrt(dot(q, q, N));
    if (iters) *iters = it;
    if (absres) *absres = tr;
    if (relres) *relres = bnorm > 0.0 ? tr / bnorm : 0.0;
    for (size_t i = 0; i < N; i++)
        if (!isfinite(x[i])) return HF_ENONFINITE;
    return st;
}
