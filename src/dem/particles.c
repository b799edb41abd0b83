/*
 * Particles as a struct of arrays (see particles.h).
 *
 * Solid spheres: m = rho pi d^3 / 6, I = (2/5) m r^2 (the principal moment of Eq. 34).
 */
#include "dem/particles.h"
#include "dem/contact.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void hf_particles_init(hf_particles *p, size_t n_wall_hist)
{
    memset(p, 0, sizeof *p);
    p->n_wall_hist = n_wall_hist;
}

#define VEC_FIELDS(X) X(x) X(v) X(omega) X(f) X(torque) X(vp) X(wp) X(x0)
#define SCALAR_FIELDS(X) X(radius) X(mass) X(inv_mass) X(inv_inertia)

void hf_particles_free(hf_particles *p)
{
#define FREE(a) free(p->a);
    VEC_FIELDS(FREE)
    SCALAR_FIELDS(FREE)
#undef FREE
    free(p->id);
    free(p->whist);
    size_t nw = p->n_wall_hist;
    hf_particles_init(p, nw);
}

static int grow(void **a, size_t elem, size_t cap)
{
    void *t = realloc(*a, elem * (cap ? cap : 1));
    if (!t)
        return 0;
    *a = t;
    return 1;
}

hf_status hf_particles_reserve(hf_particles *p, size_t cap)
{
    if (cap <= p->cap)
        return HF_OK;
    int ok = 1;
#define GROWV(a) ok = ok && grow((void **)&p->a, 3 * sizeof(double), cap);
#define GROWS(a) ok = ok && grow((void **)&p->a, sizeof(double), cap);
    VEC_FIELDS(GROWV)
    SCALAR_FIELDS(GROWS)
#undef GROWV
#undef GROWS
    ok = ok && grow((void **)&p->id, sizeof(int64_t), cap);
    ok = ok && grow((void **)&p->whist, HF_CONTACT_HIST * sizeof(double) * (p->n_wall_hist ? p->n_wall_hist : 1),
                    cap);
    if (!ok)
        return HF_ENOMEM;
    p->cap = cap;
    return HF_OK;
}

hf_status hf_particles_add(hf_particles *p, const double x[3], const double v[3],
                           const double omega[3], double diameter, double density, int64_t *id)
{
    if (!(diameter > 0.0) || !(density > 0.0) || !isfinite(diameter) || !isfinite(density))
        return HF_EDOM;
    if (p->n == p->cap) {
        hf_status s = hf_particles_reserve(p, p->cap ? 2 * p->cap : 64);
        if (s != HF_OK)
            return s;
    }
    size_t i = p->n++;
    const double r = 0.5 * diameter;
    const double m = density * M_PI * diameter * diameter * diameter / 6.0;
    for (int k = 0; k < 3; k++) {
        p->x[3 * i + k] = x[k];
        p->x0[3 * i + k] = x[k];
        p->v[3 * i + k] = v ? v[k] : 0.0;
        p->vp[3 * i + k] = p->v[3 * i + k];
        p->omega[3 * i + k] = omega ? omega[k] : 0.0;
        p->wp[3 * i + k] = p->omega[3 * i + k];
        p->f[3 * i + k] = 0.0;
        p->torque[3 * i + k] = 0.0;
    }
    p->radius[i] = r;
    p->mass[i] = m;
    p->inv_mass[i] = 1.0 / m;
    p->inv_inertia[i] = 1.0 / (0.4 * m * r * r);
    p->id[i] = p->next_id++;
    for (size_t k = 0; k < HF_CONTACT_HIST * p->n_wall_hist; k++)
        p->whist[HF_CONTACT_HIST * p->n_wall_hist * i + k] = 0.0;
    if (id)
        *id = p->id[i];
    return HF_OK;
}

static void permute_d(double *a, size_t n, size_t w, const size_t *perm, double *tmp)
{
    for (size_t k = 0; k < n; k++)
        memcpy(tmp + w * k, a + w * perm[k], w * sizeof(double));
    memcpy(a, tmp, n * w * sizeof(double));
}

void hf_particles_permute(hf_particles *p, const size_t *perm, double *tmp)
{
    const size_t n = p->n;
#define PV(a) permute_d(p->a, n, 3, perm, tmp);
#define PS(a) permute_d(p->a, n, 1, perm, tmp);
    VEC_FIELDS(PV)
    SCALAR_FIELDS(PS)
#undef PV
#undef PS
    /* ids through tmp as well (same size as a double) */
    int64_t *ti = (int64_t *)(void *)tmp;
    for (size_t k = 0; k < n; k++)
        ti[k] = p->id[perm[k]];
    memcpy(p->id, ti, n * sizeof(int64_t));
    /* wall histories: HF_CONTACT_HIST per wall, one wall at a time (tmp holds 4n) */
    const size_t nw = p->n_wall_hist, H = HF_CONTACT_HIST;
    for (size_t w = 0; w < nw; w++) {
        for (size_t k = 0; k < n; k++)
            memcpy(tmp + H * k, p->whist + H * (nw * perm[k] + w), H * sizeof(double));
        for (size_t k = 0; k < n; k++)
            memcpy(p->whist + H * (nw * k + w), tmp + H * k, H * sizeof(double));
    }
}

size_t hf_particles_compact(hf_particles *p, const unsigned char *keep)
{
    size_t m = 0;
    const size_t nw = p->n_wall_hist;
    for (size_t i = 0; i < p->n; i++) {
        if (!keep[i])
            continue;
        if (m != i) {
#define CV(a) memcpy(p->a + 3 * m, p->a + 3 * i, 3 * sizeof(double));
#define CS(a) p->a[m] = p->a[i];
            VEC_FIELDS(CV)
            SCALAR_FIELDS(CS)
#undef CV
#undef CS
            p->id[m] = p->id[i];
            memcpy(p->whist + HF_CONTACT_HIST * nw * m, p->whist + HF_CONTACT_HIST * nw * i,
                   HF_CONTACT_HIST * nw * sizeof(double));
        }
        m++;
    }
    size_t removed = p->n - m;
    p->n = m;
    return removed;
}

size_t hf_particles_record_len(const hf_particles *p)
{
    return 8 * 3 + 4 + 1 + HF_CONTACT_HIST * p->n_wall_hist;
}

void hf_particles_pack(const hf_particles *p, size_t i, double *rec)
{
#define PKV(a) memcpy(rec, p->a + 3 * i, 3 * sizeof(double)), rec += 3;
#define PKS(a) *rec++ = p->a[i];
    VEC_FIELDS(PKV)
    SCALAR_FIELDS(PKS)
#undef PKV
#undef PKS
    memcpy(rec++, p->id + i, sizeof(double));
    const size_t nh = HF_CONTACT_HIST * p->n_wall_hist;
    memcpy(rec, p->whist + nh * i, nh * sizeof(double));
}

hf_status hf_particles_unpack(hf_particles *p, const double *rec)
{
    if (p->n == p->cap) {
        hf_status s = hf_particles_reserve(p, p->cap ? 2 * p->cap : 64);
        if (s != HF_OK)
            return s;
    }
    const size_t i = p->n++;
#define UKV(a) memcpy(p->a + 3 * i, rec, 3 * sizeof(double)), rec += 3;
#define UKS(a) p->a[i] = *rec++;
    VEC_FIELDS(UKV)
    SCALAR_FIELDS(UKS)
#undef UKV
#undef UKS
    memcpy(p->id + i, rec++, sizeof(double));
    const size_t nh = HF_CONTACT_HIST * p->n_wall_hist;
    memcpy(p->whist + nh * i, rec, nh * sizeof(double));
    return HF_OK;
}

void hf_particles_pack_ghost(const hf_particles *p, size_t i, double *rec, int full)
{
    memcpy(rec, p->x + 3 * i, 3 * sizeof(double));
    memcpy(rec + 3, p->v + 3 * i, 3 * sizeof(double));
    memcpy(rec + 6, p->omega + 3 * i, 3 * sizeof(double));
    memcpy(rec + 9, p->vp + 3 * i, 3 * sizeof(double));
    memcpy(rec + 12, p->wp + 3 * i, 3 * sizeof(double));
    if (!full)
        return;
    rec[15] = p->radius[i];
    rec[16] = p->mass[i];
    rec[17] = p->inv_mass[i];
    rec[18] = p->inv_inertia[i];
    memcpy(rec + 19, p->id + i, sizeof(double));
}

void hf_particles_unpack_ghost(hf_particles *p, size_t k, const double *rec, int full)
{
    memcpy(p->x + 3 * k, rec, 3 * sizeof(double));
    memcpy(p->v + 3 * k, rec + 3, 3 * sizeof(double));
    memcpy(p->omega + 3 * k, rec + 6, 3 * sizeof(double));
    memcpy(p->vp + 3 * k, rec + 9, 3 * sizeof(double));
    memcpy(p->wp + 3 * k, rec + 12, 3 * sizeof(double));
    if (!full)
        return;
    p->radius[k] = rec[15];
    p->mass[k] = rec[16];
    p->inv_mass[k] = rec[17];
    p->inv_inertia[k] = rec[18];
    memcpy(p->id + k, rec + 19, sizeof(double));
}

size_t hf_particles_bytes_per_particle(const hf_particles *p)
{
    return 8 * 3 * sizeof(double) + 4 * sizeof(double) + sizeof(int64_t) +
           HF_CONTACT_HIST * sizeof(double) * p->n_wall_hist;
}
