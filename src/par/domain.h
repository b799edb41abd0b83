/*
 * Internal: the spatial decomposition of the DEM over MPI ranks (src/par/domain.c).
 *
 * Slabs along z (the hopper's axis), cut so that every rank owns the same number of
 * particles, and cut again as the run goes (the bed empties from below). Each rank holds its
 * own particles at 0 .. n - 1 and, at g0 .. g0 + ng - 1, ghosts: copies of the particles of
 * other ranks within the ghost cutoff r_c = 2 r_max + skin of its slab. A pair across a cut
 * is computed on both ranks (Newton's third law across ranks by both sides, no reverse
 * communication): each keeps its particle's force, and the pair's history lives on both,
 * identical (the law is exactly antisymmetric: the same pair seen from either side gives the
 * negated force to the last bit). Data flow of a step (dem.c):
 *   kick, drift, removal (each rank its own) -> one reduction (largest speed and displacement,
 *   list validity, non-finite) -> a build on all ranks, or the forward exchange of the ghosts'
 *   positions and velocities -> forces -> kick.
 * A build (hf_domain_rebuild) re-cuts when the particle counts drift apart by more than 5 %,
 * migrates particles that left their slab (each with its wall histories and the histories of
 * all its pairs, keyed by global ids), sends the ghosts afresh, builds the neighbour list (the
 * histories of pairs kept carried over through the ids), and installs the migrants' pair
 * histories.
 */
#ifndef HF_PAR_DOMAIN_H
#define HF_PAR_DOMAIN_H

#include "dem/dem.h"

#include <stddef.h>

typedef struct hf_domain hf_domain;

/* A decomposition over the ranks of the run (hf_par_size()); NULL when out of memory. */
hf_domain *hf_domain_new(void);
void hf_domain_free(hf_domain *d);

/* Attach to s (s->dom = d). replicated: every rank holds the same complete set of particles
 * (read from the same file, made by the same seed): at the first build each keeps its own.
 * Otherwise the particles are wherever they are (for instance all on rank 0) and the first
 * build moves them to their owners. */
void hf_domain_attach(hf_domain *d, hf_dem *s, int replicated);

/* The step's reduction: in place, the largest of v2max and d2max over the ranks; *invalid and
 * *bad (0 or 1) ORed. One MPI call. */
void hf_domain_reduce_step(hf_domain *d, double *v2max, double *d2max, int *invalid, int *bad);
/* Rebalance if needed, migrate, ghosts, neighbour list (with the history carried over). */
hf_status hf_domain_rebuild(hf_domain *d, hf_dem *s);
/* The ghosts' positions and velocities from their owners (every step without a build). */
hf_status hf_domain_forward(hf_domain *d, hf_dem *s);
/* After hf_neigh_compact removed particles (new_of: old index -> new or SIZE_MAX, nb old
 * particles): the ghosts other ranks hold of them are sent far away from then on. */
void hf_domain_removed(hf_domain *d, const size_t *new_of, size_t nb);

/* Collective: every rank's own particles (in rank order, each rank's in its order) into
 * all on root (initialised here on every rank, empty elsewhere; free with
 * hf_particles_free). Also on one rank without a decomposition (a copy). */
hf_status hf_domain_gather(const hf_dem *s, hf_particles *all, int root);

/* The decomposition's state (cuts, ghosts, exchange plan, statistics) into / from a
 * checkpoint image, beside hf_dem_save's: save on every rank into its own image; load into
 * d and s (s loaded by hf_dem_load first, from the same rank's image, on the same number of
 * ranks), attaching d to s. */
struct hf_ckpt;
hf_status hf_domain_save(const hf_domain *d, const hf_dem *s, struct hf_ckpt *c);
hf_status hf_domain_load(hf_domain *d, hf_dem *s, const struct hf_ckpt *c, hf_diag *diag);

/* Restart on another number of ranks: the particles of every image (rank images of a run
 * on several ranks, or the one image of a run on one) into s on every rank, with their pair
 * histories by ids and the counters summed (on rank 0); with d, attached as a replicated set
 * (the first build keeps each rank's own and installs the histories); without, built and
 * installed here (one rank). s set up as for hf_dem_load. */
hf_status hf_domain_load_merged(hf_dem *s, const struct hf_ckpt *const *img, int n_img,
                                hf_domain *d, hf_diag *diag);

/* What the decomposition measured (summary.json). */
typedef struct hf_domain_stats {
    int ranks;
    long builds;        /* builds on this decomposition */
    long recuts;        /* builds that moved the cuts */
    long migrated;      /* particles moved between ranks (all ranks) */
    double imbalance;   /* mean over builds of (largest rank's particles / mean) */
    double imbalance_max; /* the largest */
    double ghosts;      /* mean ghosts a rank over builds */
    double comm_seconds; /* this rank's seconds in communication */
} hf_domain_stats;
/* Collective (every rank must call it). */
hf_domain_stats hf_domain_stats_get(const hf_domain *d);

#endif
