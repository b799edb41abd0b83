/*
 * Internal: the MPI layer (src/par/par.c). Everything hopperflow does with MPI outside the
 * decomposition (domain.c) goes through these calls: the cases see global sums, never MPI.
 *
 * MPI is started only when the program was launched by mpirun or srun (their environment
 * variables say so) or HF_MPI=1 is set: `hopperflow run` alone stays a plain process, with
 * no MPI start-up cost. Without MPI every call below is the one-rank identity.
 *
 * Sums are deterministic: the ranks' parts are gathered and added in rank order on every
 * rank, so the same input on the same rank count gives bitwise the same sums everywhere
 * (MPI_Allreduce's order is the library's choice). Maxima, minima and integer sums are exact
 * in any order and use MPI_Allreduce.
 */
#ifndef HF_PAR_PAR_H
#define HF_PAR_PAR_H

#include <stddef.h>

/* Start MPI when launched under mpirun/srun (see above); harmless to call once. */
void hf_par_init(int *argc, char ***argv);
/* End MPI if it was started. */
void hf_par_finalize(void);
/* Abort every rank with the exit status (after a message on this rank). */
void hf_par_abort(int status);
int hf_par_rank(void);
int hf_par_size(void);
/* 1 when MPI was started (even on one rank). */
int hf_par_active(void);
/* Split the ranks into groups of per_group consecutive ranks (a sweep's runs side by side):
 * from then on every call below except the world_ ones, and the decomposition, work within
 * this rank's group; hf_par_rank and hf_par_size are its rank and size there. Returns the
 * group's index, or -1 (no MPI, or per_group not dividing the ranks). */
int hf_par_split(int per_group);
int hf_par_world_rank(void);
int hf_par_world_size(void);
void hf_par_world_barrier(void);
/* 1 on every rank of the world when flag is non-zero on any. */
int hf_par_world_any(int flag);

/* In place over all ranks: v[0..n) summed in rank order (bitwise the same on every rank, and
 * the same bits whatever n: long arrays go through a reduce-scatter with O(n) memory), maxima,
 * minima, integer sums. */
void hf_par_sum(double *v, size_t n);
void hf_par_max(double *v, int n);
void hf_par_min(double *v, int n);
void hf_par_sum_long(long *v, int n);
/* 1 on every rank when flag is non-zero on any. */
int hf_par_any(int flag);
/* In place over all ranks: rank r's block v[bounds[r] .. bounds[r+1]) (bounds: size + 1
 * non-decreasing offsets) copied to every rank, so that each holds the whole v (a field of
 * the split gas grid gathered, src/cfd/gas_split.c). */
void hf_par_share(double *v, const size_t *bounds);
/* The r-th of R near-equal consecutive parts of [0, n): [n r / R, n (r + 1) / R). */
static inline size_t hf_par_part(size_t n, int r, int R)
{
    return (size_t)((unsigned long long)n * (unsigned long long)r / (unsigned long long)R);
}
/* bytes of buf from root to all. */
void hf_par_bcast(void *buf, size_t bytes, int root);
/* Gather variable-length byte blocks on root: *out (malloc'd, NULL elsewhere) holds the
 * ranks' blocks in rank order; returns its length on root, 0 elsewhere; (size_t)-1 when out
 * of memory (on root). */
size_t hf_par_gather_bytes(const void *buf, size_t bytes, void **out, int root);
/* Wait for all ranks. */
void hf_par_barrier(void);
/* Seconds spent in communication (these calls and the decomposition's), this rank. */
double hf_par_comm_seconds(void);
void hf_par_add_comm_seconds(double s);

#endif
