/* Internal: the particles of a DEM simulation as a struct of arrays (src/dem/particles.c).
 *
 * Vectors are stored interleaved, x[3 i + k] for component k of particle i. Indices change
 * when particles are re-sorted by cell or removed; the global id of a particle is fixed for
 * its life and is what contact history, output and restarts key on. */
#ifndef HF_DEM_PARTICLES_H
#define HF_DEM_PARTICLES_H

#include "hopperflow.h"

#include <stddef.h>
#include <stdint.h>

typedef struct hf_particles {
    size_t n;             /* particles held */
    size_t cap;           /* particles allocated */
    size_t n_wall_hist;   /* walls with a history slot per particle (3 doubles each) */
    double *x;            /* position, m (3n) */
    double *v;            /* velocity, m/s (3n); mid-step value while forces are computed */
    double *omega;        /* angular velocity, rad/s (3n) */
    double *f;            /* force, N (3n) */
    double *torque;       /* torque, N m (3n) */
    double *vp;           /* velocity predicted at the force time, m/s (3n), for damping */
    double *wp;           /* angular velocity predicted at the force time, rad/s (3n) */
    double *x0;           /* position at the last neighbour-list build, m (3n) */
    double *radius;       /* radius, m */
    double *mass;         /* mass, kg */
    double *inv_mass;     /* 1/mass, 1/kg */
    double *inv_inertia;  /* 1/I with I = (2/5) m r^2 (solid sphere), 1/(kg m^2) */
    int64_t *id;          /* global id, fixed for the life of the particle */
    double *whist;        /* wall contact history (HF_CONTACT_HIST doubles per wall) */
    int64_t next_id;      /* id the next added particle gets */
    /* ghosts (copies of other ranks' particles within reach, src/par/domain.c): ng of them at
     * indices g0 .. g0 + ng - 1, g0 >= n. Only x, v, omega, vp, wp, radius, mass, inv_mass,
     * inv_inertia and id are set; every loop over "the particles" runs over 0 .. n - 1 and
     * never sees them. ng = 0 on one rank. */
    size_t g0, ng;
} hf_particles;

/* Empty set with room for n_wall_hist wall histories per particle. */
void hf_particles_init(hf_particles *p, size_t n_wall_hist);
void hf_particles_free(hf_particles *p);
hf_status hf_particles_reserve(hf_particles *p, size_t cap);
/* Append a solid sphere of the given diameter and density; its id is returned in *id. */
hf_status hf_particles_add(hf_particles *p, const double x[3], const double v[3],
                           const double omega[3], double diameter, double density, int64_t *id);
/* Reorder: new particle k is old particle perm[k] (k < n). tmp holds 4n doubles. */
void hf_particles_permute(hf_particles *p, const size_t *perm, double *tmp);
/* Keep particles with keep[i] != 0, in their order; returns how many were removed. */
size_t hf_particles_compact(hf_particles *p, const unsigned char *keep);
/* A particle's complete state as doubles (the id by its bits), for moving it to another
 * rank: hf_particles_record_len doubles. pack writes particle i; unpack appends one. */
size_t hf_particles_record_len(const hf_particles *p);
void hf_particles_pack(const hf_particles *p, size_t i, double *rec);
hf_status hf_particles_unpack(hf_particles *p, const double *rec);
/* A ghost's state (HF_GHOST_LEN doubles: x, v, omega, vp, wp, radius, mass, inv_mass,
 * inv_inertia, id) and its per-step part (HF_GHOST_STEP_LEN: x, v, omega, vp, wp). */
#define HF_GHOST_LEN 20
#define HF_GHOST_STEP_LEN 15
void hf_particles_pack_ghost(const hf_particles *p, size_t i, double *rec, int full);
void hf_particles_unpack_ghost(hf_particles *p, size_t k, const double *rec, int full);

/* Bytes held per allocated particle by these arrays. */
size_t hf_particles_bytes_per_particle(const hf_particles *p);

#endif
