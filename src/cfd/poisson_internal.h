/* Internal: the hypre back end of the pressure solver (poisson_hypre.c), driven by poisson.c
 * behind hf_poisson_* (not part of the API). */
#ifndef HF_CFD_POISSON_INTERNAL_H
#define HF_CFD_POISSON_INTERNAL_H

#include "cfd/cfd.h"

typedef struct hf_hypre hf_hypre;

/* hypre objects for an n[0] x n[1] x n[2] cell grid on one rank (MPI_COMM_SELF; MPI is
 * started here, once, when nobody has started it), or with o->distributed on the run's
 * ranks, each the box of its z-planes of cells (hf_hypre_solve still takes and gives the
 * whole b and x on every rank). HF_EINVAL on a bad setting or when MPI or
 * hypre cannot start, HF_ENOMEM. */
hf_status hf_hypre_create(hf_hypre **out, const int n[3], const hf_poisson_hypre_opts *o);
void hf_hypre_free(hf_hypre *h);
/* The 7-point matrix from the face coefficients (layout of cfd.h) and each cell's diagonal
 * diag (the sum of its six face coefficients plus any extra, such as the pin of a closed
 * component; diag <= 0: an inactive cell, an identity row), and the set-up of PCG and its
 * preconditioner. HF_EINVAL when hypre reports an error. */
hf_status hf_hypre_assemble(hf_hypre *h, const double *kx, const double *ky, const double *kz,
                            const double *diag);
/* PCG from x = 0 on b (inactive cells must hold 0) until the recursive residual
 * |r| < max(rtol |b|, atol) or max_iter iterations; *iters the count, *converged whether the
 * test was met. HF_EINVAL when hypre reports an error other than non-convergence. */
hf_status hf_hypre_solve(hf_hypre *h, const double *b, double *x, double rtol, double atol,
                         int max_iter, int *iters, int *converged);

/* A split grid's own system (gas_split.c; o->distributed): the matrix of this rank's box from
 * the face coefficients of its part of the grid (z-plane k of the arrays is the grid's plane
 * k + z0; the box's planes hf_par_part(n[2], r, R) .. are inside), each cell's diagonal the sum
 * of its six faces (written to diag, the box's cells, when not NULL); and PCG on the box: b and
 * x its cells' only, bn the norm of the whole b. Collective; the outcome is alike on every
 * rank. */
hf_status hf_hypre_assemble_part(hf_hypre *h, const double *kx, const double *ky,
                                 const double *kz, int z0, double *diag);
hf_status hf_hypre_solve_part(hf_hypre *h, const double *b, double *x, double bn, double rtol,
                              double atol, int max_iter, int *iters, int *converged);

#endif
