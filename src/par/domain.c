/*
 * The spatial decomposition of the DEM over MPI ranks (see domain.h for the design).
 *
 * Ghost cutoff. A pair (i, k) is listed when |x_i - x_k| < r_i + r_k + skin at the build, so
 * every partner of a particle of this slab lies within r_c = 2 r_max + skin of the slab in z:
 * the ghosts of rank r are the particles of other ranks with z in [cut_r - r_c,
 * cut_{r+1} + r_c). Until the next build no pair closer than r_i + r_k + margin appears that
 * the list lacks (the displacement test, reduced over all ranks, so all build together).
 *
 * Histories. On the rank that owns it, a particle's pairs are all listed; a pair across a
 * cut is listed on both ranks and computed identically on both. A build carries the
 * histories over through the global ids: the particle at k now was at pre[k] in the old list
 * (an id lookup over the old particles and ghosts), and hf_neigh_build finds each pair's
 * history there. What neither side listed before, a pair of two ghosts, comes with the
 * migrant: a particle that changes rank takes the histories of all its pairs from its old
 * owner, which listed them all.
 *
 * Cuts. Along z at the particle-count quantiles (bisection on the global counts below each
 * cut, 60 halvings: deterministic), recomputed at a build when the largest rank holds more
 * than 5 % above the mean. The exchanges are all-to-all (counts, then data), so a cut may move
 * any distance and a slab may be thinner than r_c.
 */
#include "par/domain.h"
#include "core/clock.h"

#include "io/checkpoint.h"
#include "par/par.h"
#include "par/par_mpi.h"

#include <math.h>
#include <mpi.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RECUT_IMBALANCE 1.05
#define HREC 6 /* a history record: migrant id, partner id, h[4] */

struct hf_domain {
    int rank, size;
    double *cut;        /* size + 1: slab r is [cut[r], cut[r + 1]) in z */
    int have_cuts;
    int replicated;     /* the next build starts from a set every rank holds whole */
    /* the forward plan of the last build */
    int *scnt, *rcnt;   /* ghosts sent to / received from each rank */
    size_t *sidx;       /* this rank's particles sent, by destination rank (SIZE_MAX: gone) */
    size_t sidx_cap, nsend, nrecv;
    double *sbuf, *rbuf;
    size_t sbuf_cap, rbuf_cap;
    MPI_Request *req;
    /* id -> index */
    int64_t *hkey;
    size_t *hval;
    size_t hcap;
    /* pair histories to install at the next build (a re-decomposed restart) */
    double *seed;
    size_t nseed;
    double imb_recut;   /* the imbalance the last re-cut left (a cut cannot split particles
                         * of the same z: a lattice's layers) */
    /* statistics */
    long builds, recuts, migrated;
    double imb_sum, imb_max, ghost_sum;
};

static int grow(void **a, size_t *cap, size_t want, size_t elem)
{
    if (want <= *cap)
        return 1;
    size_t c = want + want / 4 + 64;
    void *t = realloc(*a, c * elem);
    if (!t)
        return 0;
    *a = t;
    *cap = c;
    return 1;
}

hf_domain *hf_domain_new(void)
{
    hf_domain *d = calloc(1, sizeof *d);
    if (!d)
        return NULL;
    d->rank = hf_par_rank();
    d->size = hf_par_size();
    d->cut = malloc((size_t)(d->size + 1) * sizeof *d->cut);
    d->scnt = calloc((size_t)d->size, sizeof *d->scnt);
    d->rcnt = calloc((size_t)d->size, sizeof *d->rcnt);
    d->req = malloc(2 * (size_t)d->size * sizeof *d->req);
    if (!d->cut || !d->scnt || !d->rcnt || !d->req) {
        hf_domain_free(d);
        return NULL;
    }
    for (int r = 0; r <= d->size; r++)
        d->cut[r] = r == 0 ? -INFINITY : INFINITY;
    return d;
}

void hf_domain_free(hf_domain *d)
{
    if (!d)
        return;
    free(d->cut);
    free(d->scnt);
    free(d->rcnt);
    free(d->sidx);
    free(d->sbuf);
    free(d->rbuf);
    free(d->req);
    free(d->hkey);
    free(d->hval);
    free(d->seed);
    free(d);
}

void hf_domain_attach(hf_domain *d, hf_dem *s, int replicated)
{
    s->dom = d;
    s->ready = 0;
    d->replicated = replicated;
    d->have_cuts = 0;
}

/* ---- id -> index (open addressing; ids are >= 0) ---------------------------------------- */

static int hash_reset(hf_domain *d, size_t n)
{
    size_t c = 64;
    while (c < 2 * n + 2)
        c *= 2;
    if (c > d->hcap) {
        free(d->hkey);
        free(d->hval);
        d->hkey = malloc(c * sizeof *d->hkey);
        d->hval = malloc(c * sizeof *d->hval);
        if (!d->hkey || !d->hval) {
            d->hcap = 0;
            return 0;
        }
        d->hcap = c;
    }
    for (size_t k = 0; k < d->hcap; k++)
        d->hkey[k] = -1;
    return 1;
}

static size_t hash_slot(const hf_domain *d, int64_t id)
{
    uint64_t h = (uint64_t)id * 0x9E3779B97F4A7C15ull;
    size_t k = (size_t)(h >> 17) & (d->hcap - 1);
    while (d->hkey[k] != -1 && d->hkey[k] != id)
        k = (k + 1) & (d->hcap - 1);
    return k;
}

static void hash_put(hf_domain *d, int64_t id, size_t v)
{
    const size_t k = hash_slot(d, id);
    d->hkey[k] = id;
    d->hval[k] = v;
}

static size_t hash_get(const hf_domain *d, int64_t id)
{
    const size_t k = hash_slot(d, id);
    return d->hkey[k] == id ? d->hval[k] : SIZE_MAX;
}

/* ---- exchanges --------------------------------------------------------------------------- */

/* All-to-all of doubles: scnt[r] doubles for rank r from sbuf (in rank order); returns the
 * received doubles (malloc'd, in rank order of the senders; at least one element) with rcnt
 * filled and their count in *nrecv. Out of memory, or over 2^31 doubles, aborts every rank:
 * a collective cannot be left half done. */
static double *exchange(const hf_domain *d, const double *sbuf, const int *scnt, int *rcnt,
                        size_t *nrecv)
{
    const int R = d->size;
    MPI_Alltoall(scnt, 1, MPI_INT, rcnt, 1, MPI_INT, hf_par_comm());
    int *sd = malloc((size_t)R * sizeof *sd), *rd = malloc((size_t)R * sizeof *rd);
    size_t tot = 0, stot = 0;
    for (int r = 0; r < R; r++) {
        if (sd)
            sd[r] = (int)stot;
        if (rd)
            rd[r] = (int)tot;
        stot += (size_t)scnt[r];
        tot += (size_t)rcnt[r];
    }
    double *rb = malloc((tot ? tot : 1) * sizeof *rb);
    if (!sd || !rd || !rb || tot > INT32_MAX || stot > INT32_MAX)
        hf_par_abort(1); /* out of memory in an exchange: nothing sensible is left to do */
    MPI_Alltoallv(sbuf, scnt, sd, MPI_DOUBLE, rb, rcnt, rd, MPI_DOUBLE, hf_par_comm());
    free(sd);
    free(rd);
    *nrecv = tot;
    return rb;
}

static int owner(const hf_domain *d, double z)
{
    int lo = 0, hi = d->size - 1; /* the r with cut[r] <= z < cut[r + 1] */
    while (lo < hi) {
        const int mid = (lo + hi + 1) / 2;
        if (z >= d->cut[mid])
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Cuts at the count quantiles of the particles' z (local counts are global when every rank
 * holds the whole set). */
static hf_status recut(hf_domain *d, const hf_particles *p, double zmin, double zmax,
                       long total, int local_is_global)
{
    const int R = d->size;
    d->cut[0] = -INFINITY;
    d->cut[R] = INFINITY;
    d->have_cuts = 1;
    d->recuts++;
    if (R == 1)
        return HF_OK;
    double *zs = malloc((p->n ? p->n : 1) * sizeof *zs);
    double *lo = malloc((size_t)R * sizeof *lo), *hi = malloc((size_t)R * sizeof *hi);
    long *c = malloc((size_t)R * sizeof *c);
    if (!zs || !lo || !hi || !c) {
        free(zs), free(lo), free(hi), free(c);
        return HF_ENOMEM;
    }
    for (size_t i = 0; i < p->n; i++)
        zs[i] = p->x[3 * i + 2];
    qsort(zs, p->n, sizeof *zs, cmp_double);
    if (!(zmax > zmin))
        zmax = zmin + 1.0;
    for (int k = 1; k < R; k++) {
        lo[k] = zmin;
        hi[k] = zmax + 1e-9 * (zmax - zmin);
    }
    for (int it = 0; it < 60; it++) {
        for (int k = 1; k < R; k++) {
            const double mid = 0.5 * (lo[k] + hi[k]);
            size_t a = 0, b = p->n; /* particles with z < mid */
            while (a < b) {
                const size_t m = (a + b) / 2;
                if (zs[m] < mid)
                    a = m + 1;
                else
                    b = m;
            }
            c[k - 1] = (long)a;
        }
        if (!local_is_global) {
            const double t0 = hf_clock_seconds();
            MPI_Allreduce(MPI_IN_PLACE, c, R - 1, MPI_LONG, MPI_SUM, hf_par_comm());
            hf_par_add_comm_seconds(hf_clock_seconds() - t0);
        }
        for (int k = 1; k < R; k++) {
            const double mid = 0.5 * (lo[k] + hi[k]);
            const long target = (long)((double)total * (double)k / (double)R);
            if (c[k - 1] < target)
                lo[k] = mid;
            else
                hi[k] = mid;
        }
    }
    for (int k = 1; k < R; k++)
        d->cut[k] = hi[k] > d->cut[k - 1] ? hi[k] : d->cut[k - 1];
    free(zs), free(lo), free(hi), free(c);
    return HF_OK;
}

void hf_domain_reduce_step(hf_domain *d, double *v2max, double *d2max, int *invalid, int *bad)
{
    (void)d;
    double r[4] = {isfinite(*v2max) ? *v2max : 0.0, isfinite(*d2max) ? *d2max : 0.0,
                   *invalid ? 1.0 : 0.0, *bad || !isfinite(*v2max) ? 1.0 : 0.0};
    const double t0 = hf_clock_seconds();
    MPI_Allreduce(MPI_IN_PLACE, r, 4, MPI_DOUBLE, MPI_MAX, hf_par_comm());
    hf_par_add_comm_seconds(hf_clock_seconds() - t0);
    if (!*bad && isfinite(*v2max))
        *v2max = r[0];
    *d2max = r[1];
    *invalid = r[2] > 0.0;
    *bad = r[3] > 0.0;
}

/* ---- the build ---------------------------------------------------------------------------- */

/* The histories of the migrants' pairs (a pair is held in the row of one of them), each as
 * a record (migrant id, partner id, h oriented on the migrant) for the migrant's new rank:
 * counted into hc[dest] (hbuf NULL) or written at hbuf + ho[dest], which advances. Returns
 * the records. */
static size_t migrant_histories(const hf_neigh *nl, const hf_particles *p, size_t n_old,
                                size_t ng_old, const unsigned char *keep, const int *dest,
                                int *hc, size_t *ho, double *hbuf)
{
    const size_t nb = nl->start ? nl->n_built : 0;
    size_t nh = 0;
    for (size_t a = 0; a < nb && a < n_old; a++)
        for (size_t q = nl->start[a]; q < nl->start[a + 1]; q++) {
            const double *h = nl->hist + HF_CONTACT_HIST * q;
            if (h[0] == 0.0 && h[1] == 0.0 && h[2] == 0.0 && h[3] == 0.0)
                continue;
            const size_t j = nl->j[q];
            if (j >= n_old && ng_old == 0)
                continue; /* a ghost overwritten by particles added since */
            for (int side = 0; side < 2; side++) {
                const size_t m = side ? j : a, o = side ? a : j; /* migrant, partner */
                if (side ? !(j < n_old && j < nb && !keep[j]) : keep[a])
                    continue;
                nh++;
                if (!hbuf) {
                    hc[dest[m]] += HREC;
                    continue;
                }
                double *w = hbuf + ho[dest[m]];
                const double sgn = side ? -1.0 : 1.0;
                memcpy(w, p->id + m, 8);
                memcpy(w + 1, p->id + o, 8);
                w[2] = sgn * h[0], w[3] = sgn * h[1], w[4] = sgn * h[2], w[5] = h[3];
                ho[dest[m]] += HREC;
            }
        }
    return nh;
}

/* Install history records (HREC doubles each) into the list of s for the pairs it holds. */
static hf_status install_histories(hf_domain *d, hf_dem *s, const double *rec, size_t nrec)
{
    hf_particles *p = &s->p;
    if (!hash_reset(d, p->n + p->ng))
        return HF_ENOMEM;
    for (size_t i = 0; i < p->n; i++)
        hash_put(d, p->id[i], i);
    for (size_t k = 0; k < p->ng; k++)
        hash_put(d, p->id[p->g0 + k], p->g0 + k);
    for (size_t k = 0; k < nrec; k++) {
        int64_t a, b;
        memcpy(&a, rec + HREC * k, 8);
        memcpy(&b, rec + HREC * k + 1, 8);
        const size_t ia = hash_get(d, a), ib = hash_get(d, b);
        if (ia != SIZE_MAX && ib != SIZE_MAX)
            hf_neigh_set_history(&s->nl, ia, ib, rec + HREC * k + 2);
    }
    return HF_OK;
}

hf_status hf_domain_rebuild(hf_domain *d, hf_dem *s)
{
    hf_particles *p = &s->p;
    hf_neigh *nl = &s->nl;
    const int R = d->size, me = d->rank;
    double t_comm = 0.0;
    const size_t n_old = p->n;
    const size_t nb = nl->start ? nl->n_built : 0; /* rows of the old list */
    /* the old ghosts, unless particles added since have overwritten them */
    const size_t g0_old = p->g0, ng_old = p->g0 >= p->n ? p->ng : 0;
    hf_status st = HF_OK;
    const size_t rl = hf_particles_record_len(p);
    const int local_is_global = d->replicated;

    /* 1. the old indices by id */
    if (!hash_reset(d, n_old + ng_old))
        return HF_ENOMEM;
    for (size_t i = 0; i < n_old; i++)
        hash_put(d, p->id[i], i < nb ? i : SIZE_MAX);
    for (size_t k = 0; k < ng_old; k++)
        hash_put(d, p->id[g0_old + k], g0_old + k);

    /* 2. the global extent, the largest radius, the count */
    double ext[3] = {0.0, INFINITY, -INFINITY}; /* r_max, z_min, z_max */
    for (size_t i = 0; i < n_old; i++) {
        const double z = p->x[3 * i + 2];
        ext[0] = p->radius[i] > ext[0] ? p->radius[i] : ext[0];
        ext[1] = z < ext[1] ? z : ext[1];
        ext[2] = z > ext[2] ? z : ext[2];
    }
    long total = (long)n_old;
    double t0 = hf_clock_seconds();
    if (!local_is_global) {
        double m[3] = {ext[0], -ext[1], ext[2]};
        MPI_Allreduce(MPI_IN_PLACE, m, 3, MPI_DOUBLE, MPI_MAX, hf_par_comm());
        ext[0] = m[0], ext[1] = -m[1], ext[2] = m[2];
        MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_LONG, MPI_SUM, hf_par_comm());
    }
    long nmax = (long)n_old;
    if (!local_is_global)
        MPI_Allreduce(MPI_IN_PLACE, &nmax, 1, MPI_LONG, MPI_MAX, hf_par_comm());
    t_comm += hf_clock_seconds() - t0;
    const double rc = 2.0 * ext[0] + s->skin;
    const double mean = (double)total / (double)R;
    /* re-cut when the largest rank holds 5 % above the mean, and 2 % more than the last cut
     * left (where the cut cannot do better, as between the layers of a lattice, it is not
     * redone every build) */
    const double limit = fmax(RECUT_IMBALANCE, 1.02 * d->imb_recut);
    int recutting = 0;
    if (!d->have_cuts || (total > 0 && (double)nmax > limit * mean && !local_is_global)) {
        st = recut(d, p, ext[1], ext[2], total, local_is_global);
        if (st != HF_OK)
            return st;
        recutting = 1;
    }

    /* 3. migrants: particles with their records and their pairs' histories */
    int *dest = malloc((n_old ? n_old : 1) * sizeof *dest);
    int *pc = calloc((size_t)R, sizeof *pc), *hc = calloc((size_t)R, sizeof *hc);
    unsigned char *keep = malloc(n_old ? n_old : 1);
    if (!dest || !pc || !hc || !keep) {
        free(dest), free(pc), free(hc), free(keep);
        return HF_ENOMEM;
    }
    size_t nmig = 0;
    for (size_t i = 0; i < n_old; i++) {
        dest[i] = owner(d, p->x[3 * i + 2]);
        keep[i] = dest[i] == me;
        if (!keep[i] && !local_is_global) {
            pc[dest[i]] += (int)rl;
            nmig++;
        }
    }
    const size_t nh = !local_is_global && nmig ? migrant_histories(nl, p, n_old, ng_old, keep,
                                                                   dest, hc, NULL, NULL)
                                               : 0;
    size_t *po = calloc((size_t)R + 1, sizeof *po), *ho = calloc((size_t)R + 1, sizeof *ho);
    double *pbuf = malloc((nmig * rl + 1) * sizeof *pbuf);
    double *hbuf = malloc((nh * HREC + 1) * sizeof *hbuf);
    if (!po || !ho || !pbuf || !hbuf) {
        free(dest), free(pc), free(hc), free(keep), free(po), free(ho), free(pbuf), free(hbuf);
        return HF_ENOMEM;
    }
    for (int r = 0; r < R; r++) {
        po[r + 1] = po[r] + (size_t)pc[r];
        ho[r + 1] = ho[r] + (size_t)hc[r];
    }
    if (!local_is_global) {
        for (size_t i = 0; i < n_old; i++)
            if (!keep[i]) {
                hf_particles_pack(p, i, pbuf + po[dest[i]]);
                po[dest[i]] += rl;
            }
        if (nmig)
            migrant_histories(nl, p, n_old, ng_old, keep, dest, NULL, ho, hbuf);
    }
    free(po);
    free(ho);
    int *rcnt = malloc((size_t)R * sizeof *rcnt);
    size_t np_in = 0, nh_in = 0;
    double *pin = NULL, *hin = NULL;
    if (!rcnt)
        return HF_ENOMEM;
    t0 = hf_clock_seconds();
    if (!local_is_global) {
        pin = exchange(d, pbuf, pc, rcnt, &np_in);
        hin = exchange(d, hbuf, hc, rcnt, &nh_in);
    }
    t_comm += hf_clock_seconds() - t0;
    free(pbuf);
    free(hbuf);
    free(pc);
    free(hc);
    free(dest);
    d->migrated += (long)nmig;

    /* 4. the new owned set: those kept (in order), then the migrants received (in rank
     * order); pre: each one's index in the old list */
    size_t *pre = NULL, cap_pre = 0;
    size_t m = 0;
    if (!grow((void **)&pre, &cap_pre, n_old + np_in / (rl ? rl : 1) + 1, sizeof *pre)) {
        free(keep), free(rcnt), free(pin), free(hin);
        return HF_ENOMEM;
    }
    for (size_t i = 0; i < n_old; i++)
        if (keep[i])
            pre[m++] = i < nb ? i : SIZE_MAX;
    hf_particles_compact(p, keep);
    free(keep);
    for (size_t k = 0; k + rl <= np_in; k += rl) {
        st = hf_particles_unpack(p, pin + k);
        if (st != HF_OK)
            break;
        pre[m++] = hash_get(d, p->id[p->n - 1]);
    }
    free(pin);
    d->replicated = 0;
    const size_t n = p->n;

    /* 5. ghosts: this rank's particles within r_c of another slab, to that rank */
    int *sc = d->scnt;
    memset(sc, 0, (size_t)R * sizeof *sc);
    size_t nsend = 0;
    for (size_t i = 0; i < n && st == HF_OK; i++) {
        const double z = p->x[3 * i + 2];
        for (int r = me - 1; r >= 0 && z < d->cut[r + 1] + rc; r--)
            sc[r]++, nsend++;
        for (int r = me + 1; r < R && z >= d->cut[r] - rc; r++)
            sc[r]++, nsend++;
    }
    if (!grow((void **)&d->sidx, &d->sidx_cap, nsend + 1, sizeof *d->sidx) ||
        !grow((void **)&d->sbuf, &d->sbuf_cap, HF_GHOST_LEN * nsend + 1, sizeof *d->sbuf))
        st = HF_ENOMEM;
    size_t *off = calloc((size_t)R + 1, sizeof *off);
    if (!off)
        st = HF_ENOMEM;
    if (st == HF_OK) {
        for (int r = 0; r < R; r++)
            off[r + 1] = off[r] + (size_t)sc[r];
        for (size_t i = 0; i < n; i++) {
            const double z = p->x[3 * i + 2];
            for (int r = me - 1; r >= 0 && z < d->cut[r + 1] + rc; r--)
                d->sidx[off[r]++] = i;
            for (int r = me + 1; r < R && z >= d->cut[r] - rc; r++)
                d->sidx[off[r]++] = i;
        }
        for (size_t k = 0; k < nsend; k++)
            hf_particles_pack_ghost(p, d->sidx[k], d->sbuf + HF_GHOST_LEN * k, 1);
    }
    free(off);
    d->nsend = nsend;
    int *gsc = malloc((size_t)R * sizeof *gsc);
    if (!gsc)
        st = HF_ENOMEM;
    if (st != HF_OK) {
        free(pre), free(rcnt), free(hin), free(gsc);
        return st;
    }
    for (int r = 0; r < R; r++)
        gsc[r] = HF_GHOST_LEN * sc[r];
    size_t ng_in = 0;
    t0 = hf_clock_seconds();
    double *gin = exchange(d, d->sbuf, gsc, rcnt, &ng_in);
    t_comm += hf_clock_seconds() - t0;
    free(gsc);
    const size_t ng = ng_in / HF_GHOST_LEN;
    for (int r = 0; r < R; r++)
        d->rcnt[r] = rcnt[r] / HF_GHOST_LEN;
    free(rcnt);
    d->nrecv = ng;
    st = hf_particles_reserve(p, n + ng + 1);
    if (st == HF_OK && !grow((void **)&pre, &cap_pre, n + ng + 1, sizeof *pre))
        st = HF_ENOMEM;
    if (st != HF_OK) {
        free(pre), free(hin), free(gin);
        return st;
    }
    p->g0 = n;
    p->ng = ng;
    for (size_t k = 0; k < ng; k++) {
        hf_particles_unpack_ghost(p, n + k, gin + HF_GHOST_LEN * k, 1);
        pre[n + k] = hash_get(d, p->id[n + k]);
    }
    free(gin);

    /* 6. the list, the histories carried over through pre */
    nl->pre = pre;
    st = hf_neigh_build(nl, p, s->skin, hf_dem_threads(s));
    nl->pre = NULL;
    free(pre);
    if (st == HF_OK && n) {
        /* the build re-sorted the particles: the sent indices follow them */
        size_t *inv = malloc(n * sizeof *inv);
        if (!inv) {
            st = HF_ENOMEM;
        } else {
            for (size_t k = 0; k < n; k++)
                inv[nl->perm[k]] = k;
            for (size_t k = 0; k < nsend; k++)
                d->sidx[k] = inv[d->sidx[k]];
            free(inv);
        }
    }

    /* 7. the migrants' histories (and those of a re-decomposed restart) into the new list */
    if (st == HF_OK && nh_in)
        st = install_histories(d, s, hin, nh_in / HREC);
    if (st == HF_OK && d->nseed)
        st = install_histories(d, s, d->seed, d->nseed);
    free(d->seed);
    d->seed = NULL;
    d->nseed = 0;
    free(hin);

    /* every rank must agree that the build worked */
    t0 = hf_clock_seconds();
    int bad = st != HF_OK;
    MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_LOR, hf_par_comm());
    long cnt[2] = {(long)n, (long)n};
    MPI_Allreduce(MPI_IN_PLACE, cnt, 1, MPI_LONG, MPI_MAX, hf_par_comm());
    MPI_Allreduce(MPI_IN_PLACE, cnt + 1, 1, MPI_LONG, MPI_SUM, hf_par_comm());
    t_comm += hf_clock_seconds() - t0;
    const double imb = cnt[1] > 0 ? (double)cnt[0] * (double)R / (double)cnt[1] : 1.0;
    d->imb_sum += imb;
    d->imb_max = imb > d->imb_max ? imb : d->imb_max;
    if (recutting)
        d->imb_recut = imb;
    d->ghost_sum += (double)ng;
    d->builds++;
    hf_par_add_comm_seconds(t_comm);
    if (bad && st == HF_OK)
        st = HF_ENONFINITE; /* another rank's build failed: its message says why */
    return st;
}

hf_status hf_domain_forward(hf_domain *d, hf_dem *s)
{
    hf_particles *p = &s->p;
    const int R = d->size;
    const double t0 = hf_clock_seconds();
    if (!grow((void **)&d->sbuf, &d->sbuf_cap, HF_GHOST_STEP_LEN * d->nsend + 1,
              sizeof *d->sbuf) ||
        !grow((void **)&d->rbuf, &d->rbuf_cap, HF_GHOST_STEP_LEN * d->nrecv + 1,
              sizeof *d->rbuf))
        return HF_ENOMEM;
    for (size_t k = 0; k < d->nsend; k++) {
        double *w = d->sbuf + HF_GHOST_STEP_LEN * k;
        if (d->sidx[k] == SIZE_MAX) { /* removed: far from everything */
            for (int c = 0; c < HF_GHOST_STEP_LEN; c++)
                w[c] = c < 3 ? 1e30 : 0.0;
        } else {
            hf_particles_pack_ghost(p, d->sidx[k], w, 0);
        }
    }
    int nreq = 0;
    size_t so = 0, ro = 0;
    for (int r = 0; r < R; r++) {
        if (d->rcnt[r]) {
            MPI_Irecv(d->rbuf + HF_GHOST_STEP_LEN * ro, HF_GHOST_STEP_LEN * d->rcnt[r],
                      MPI_DOUBLE, r, 17, hf_par_comm(), &d->req[nreq++]);
            ro += (size_t)d->rcnt[r];
        }
    }
    for (int r = 0; r < R; r++) {
        if (d->scnt[r]) {
            MPI_Isend(d->sbuf + HF_GHOST_STEP_LEN * so, HF_GHOST_STEP_LEN * d->scnt[r],
                      MPI_DOUBLE, r, 17, hf_par_comm(), &d->req[nreq++]);
            so += (size_t)d->scnt[r];
        }
    }
    MPI_Waitall(nreq, d->req, MPI_STATUSES_IGNORE);
    for (size_t k = 0; k < d->nrecv; k++)
        hf_particles_unpack_ghost(p, p->g0 + k, d->rbuf + HF_GHOST_STEP_LEN * k, 0);
    hf_par_add_comm_seconds(hf_clock_seconds() - t0);
    return HF_OK;
}

void hf_domain_removed(hf_domain *d, const size_t *new_of, size_t nb)
{
    for (size_t k = 0; k < d->nsend; k++)
        if (d->sidx[k] != SIZE_MAX)
            d->sidx[k] = d->sidx[k] < nb ? new_of[d->sidx[k]] : SIZE_MAX;
}

hf_domain_stats hf_domain_stats_get(const hf_domain *d)
{
    hf_domain_stats st;
    memset(&st, 0, sizeof st);
    st.ranks = d->size;
    st.builds = d->builds;
    st.recuts = d->recuts;
    long mig = d->migrated;
    MPI_Allreduce(MPI_IN_PLACE, &mig, 1, MPI_LONG, MPI_SUM, hf_par_comm());
    st.migrated = mig;
    st.imbalance = d->builds ? d->imb_sum / (double)d->builds : 1.0;
    st.imbalance_max = d->imb_max;
    double g[2] = {d->builds ? d->ghost_sum / (double)d->builds : 0.0, hf_par_comm_seconds()};
    double gs = g[0];
    MPI_Allreduce(MPI_IN_PLACE, &gs, 1, MPI_DOUBLE, MPI_SUM, hf_par_comm());
    MPI_Allreduce(MPI_IN_PLACE, g + 1, 1, MPI_DOUBLE, MPI_MAX, hf_par_comm());
    st.ghosts = gs / (double)d->size;
    st.comm_seconds = g[1];
    return st;
}

hf_status hf_domain_gather(const hf_dem *s, hf_particles *all, int root)
{
    const hf_particles *p = &s->p;
    hf_particles_init(all, p->n_wall_hist);
    const size_t rl = hf_particles_record_len(p);
    double *buf = malloc((p->n * rl + 1) * sizeof *buf);
    int ok = buf != NULL;
    for (size_t i = 0; ok && i < p->n; i++)
        hf_particles_pack(p, i, buf + rl * i);
    if (!hf_par_any(!ok)) {
        void *got = NULL;
        const size_t bytes = hf_par_gather_bytes(buf, p->n * rl * sizeof *buf, &got, root);
        free(buf);
        if (bytes == (size_t)-1)
            return HF_ENOMEM;
        hf_status st = HF_OK;
        const double *g = got;
        const size_t m = got ? bytes / sizeof(double) / rl : 0;
        if (m)
            st = hf_particles_reserve(all, m);
        for (size_t k = 0; st == HF_OK && k < m; k++)
            st = hf_particles_unpack(all, g + rl * k);
        free(got);
        all->next_id = p->next_id;
        return st;
    }
    free(buf);
    return HF_ENOMEM;
}

/* ---- checkpoints -------------------------------------------------------------------------- */

/* The decomposition's state in an image: the cuts, the forward plan, the ghosts (full
 * records, at s->p.g0) and the statistics, so that a run resumed on the same ranks takes
 * bitwise the same steps. */
hf_status hf_domain_save(const hf_domain *d, const hf_dem *s, hf_ckpt *c)
{
    const hf_particles *p = &s->p;
    const int64_t hdr[8] = {d->size, d->rank, d->have_cuts, (int64_t)d->nsend,
                            (int64_t)d->nrecv, (int64_t)p->g0, (int64_t)p->ng, d->builds};
    const double stats[6] = {(double)d->recuts, (double)d->migrated, d->imb_sum, d->imb_max,
                             d->ghost_sum, d->imb_recut};
    hf_status st = hf_ckpt_put(c, "domain.header", hdr, sizeof hdr);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.stats", stats, sizeof stats);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.cuts", d->cut, (size_t)(d->size + 1) * sizeof *d->cut);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.scnt", d->scnt, (size_t)d->size * sizeof *d->scnt);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.rcnt", d->rcnt, (size_t)d->size * sizeof *d->rcnt);
    uint64_t *si = malloc((d->nsend + 1) * sizeof *si);
    double *g = malloc((HF_GHOST_LEN * p->ng + 1) * sizeof *g);
    if (!si || !g)
        st = HF_ENOMEM;
    for (size_t k = 0; st == HF_OK && k < d->nsend; k++)
        si[k] = d->sidx[k] == SIZE_MAX ? UINT64_MAX : (uint64_t)d->sidx[k];
    for (size_t k = 0; st == HF_OK && k < p->ng; k++)
        hf_particles_pack_ghost(p, p->g0 + k, g + HF_GHOST_LEN * k, 1);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.sidx", si, d->nsend * sizeof *si);
    if (st == HF_OK)
        st = hf_ckpt_put(c, "domain.ghosts", g, HF_GHOST_LEN * p->ng * sizeof *g);
    free(si);
    free(g);
    return st;
}

hf_status hf_domain_load(hf_domain *d, hf_dem *s, const hf_ckpt *c, hf_diag *diag)
{
    int64_t hdr[8];
    double stats[6];
    hf_status st = hf_ckpt_get_exact(c, "domain.header", hdr, sizeof hdr, diag);
    if (st == HF_OK && (hdr[0] != d->size || hdr[1] != d->rank)) {
        hf_diag_error(diag, "domain checkpoint: written by rank %lld of %lld, read by rank %d "
                            "of %d", (long long)hdr[1], (long long)hdr[0], d->rank, d->size);
        st = HF_ECORRUPT;
    }
    if (st == HF_OK)
        st = hf_ckpt_get_exact(c, "domain.stats", stats, sizeof stats, diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(c, "domain.cuts", d->cut, (size_t)(d->size + 1) * sizeof *d->cut,
                               diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(c, "domain.scnt", d->scnt, (size_t)d->size * sizeof *d->scnt,
                               diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(c, "domain.rcnt", d->rcnt, (size_t)d->size * sizeof *d->rcnt,
                               diag);
    if (st != HF_OK)
        return st;
    const size_t nsend = (size_t)hdr[3], nrecv = (size_t)hdr[4], g0 = (size_t)hdr[5],
                 ng = (size_t)hdr[6];
    hf_particles *p = &s->p;
    const void *raw;
    size_t bytes;
    if (g0 < p->n || ng != nrecv || hf_ckpt_get(c, "domain.sidx", &raw, &bytes) != HF_OK ||
        bytes != nsend * sizeof(uint64_t)) {
        hf_diag_error(diag, "domain checkpoint: the ghost layout does not match the particles");
        return HF_ECORRUPT;
    }
    if (!grow((void **)&d->sidx, &d->sidx_cap, nsend + 1, sizeof *d->sidx))
        return HF_ENOMEM;
    const uint64_t *si = raw;
    for (size_t k = 0; k < nsend; k++) {
        d->sidx[k] = si[k] == UINT64_MAX ? SIZE_MAX : (size_t)si[k];
        if (d->sidx[k] != SIZE_MAX && d->sidx[k] >= p->n) {
            hf_diag_error(diag, "domain checkpoint: a ghost sent of particle %zu of %zu",
                          d->sidx[k], p->n);
            return HF_ECORRUPT;
        }
    }
    if (hf_ckpt_get(c, "domain.ghosts", &raw, &bytes) != HF_OK ||
        bytes != HF_GHOST_LEN * ng * sizeof(double)) {
        hf_diag_error(diag, "domain checkpoint: the ghosts record does not match its header");
        return HF_ECORRUPT;
    }
    if ((st = hf_particles_reserve(p, g0 + ng + 1)) != HF_OK)
        return st;
    const double *g = raw;
    for (size_t k = 0; k < ng; k++)
        hf_particles_unpack_ghost(p, g0 + k, g + HF_GHOST_LEN * k, 1);
    p->g0 = g0;
    p->ng = ng;
    d->nsend = nsend;
    d->nrecv = nrecv;
    d->have_cuts = (int)hdr[2];
    d->builds = hdr[7];
    d->recuts = (long)stats[0];
    d->migrated = (long)stats[1];
    d->imb_sum = stats[2];
    d->imb_max = stats[3];
    d->ghost_sum = stats[4];
    d->imb_recut = stats[5];
    d->replicated = 0;
    s->dom = d;
    return HF_OK;
}

hf_status hf_domain_load_merged(hf_dem *s, const hf_ckpt *const *img, int n_img, hf_domain *d,
                                hf_diag *diag)
{
    hf_particles all;
    hf_particles_init(&all, s->p.n_wall_hist);
    double *rec = NULL;
    size_t nrec = 0, cap = 0;
    hf_status st = HF_OK;
    long removed = 0, rim = 0, faces[6] = {0, 0, 0, 0, 0, 0};
    double mass[6] = {0, 0, 0, 0, 0, 0}, vol[6] = {0, 0, 0, 0, 0, 0}, ov = 0.0;
    hf_dem first;
    hf_dem_clone_config(s, &first);
    for (int r = 0; r < n_img && st == HF_OK; r++) {
        hf_dem t;
        hf_dem_clone_config(s, &t);
        st = hf_dem_load(&t, img[r], diag);
        /* the ids of the image's ghosts (a run on several ranks) */
        const void *raw = NULL;
        size_t gbytes = 0;
        if (st == HF_OK && hf_ckpt_get(img[r], "domain.ghosts", &raw, &gbytes) == HF_OK) {
            int64_t hdr[8];
            if (hf_ckpt_get_exact(img[r], "domain.header", hdr, sizeof hdr, diag) == HF_OK &&
                gbytes == HF_GHOST_LEN * (size_t)hdr[6] * sizeof(double) &&
                hf_particles_reserve(&t.p, (size_t)hdr[5] + (size_t)hdr[6] + 1) == HF_OK &&
                (size_t)hdr[5] >= t.p.n) {
                for (size_t k = 0; k < (size_t)hdr[6]; k++)
                    hf_particles_unpack_ghost(&t.p, (size_t)hdr[5] + k,
                                              (const double *)raw + HF_GHOST_LEN * k, 1);
            } else {
                hf_diag_error(diag, "checkpoint: the ghosts of rank %d do not match it", r);
                st = HF_ECORRUPT;
            }
        }
        /* the pairs' histories by ids, the particles appended */
        for (size_t i = 0; st == HF_OK && t.nl.start && i < t.nl.n_built && i < t.p.n; i++)
            for (size_t q = t.nl.start[i]; q < t.nl.start[i + 1]; q++) {
                const double *h = t.nl.hist + HF_CONTACT_HIST * q;
                if (h[0] == 0.0 && h[1] == 0.0 && h[2] == 0.0 && h[3] == 0.0)
                    continue;
                if (!grow((void **)&rec, &cap, HREC * (nrec + 1), sizeof *rec)) {
                    st = HF_ENOMEM;
                    break;
                }
                double *w = rec + HREC * nrec++;
                memcpy(w, t.p.id + i, 8);
                memcpy(w + 1, t.p.id + t.nl.j[q], 8);
                memcpy(w + 2, h, 4 * sizeof(double));
            }
        const size_t rl = hf_particles_record_len(&t.p);
        double *buf = malloc(rl * sizeof *buf);
        for (size_t i = 0; st == HF_OK && i < t.p.n; i++) {
            if (!buf) {
                st = HF_ENOMEM;
                break;
            }
            hf_particles_pack(&t.p, i, buf);
            st = hf_particles_unpack(&all, buf);
        }
        free(buf);
        if (st == HF_OK) {
            removed += t.removed;
            rim += t.rim_contacts;
            for (int k = 0; k < 6; k++) {
                faces[k] += t.removed_face[k];
                mass[k] += t.removed_mass[k];
                vol[k] += t.removed_volume[k];
            }
            ov = t.max_overlap > ov ? t.max_overlap : ov;
            all.next_id = t.p.next_id > all.next_id ? t.p.next_id : all.next_id;
            if (r == 0) { /* the counters every rank shares */
                first.step = t.step;
                first.time = t.time;
                first.nl.builds = t.nl.builds;
                for (int w = 0; w < t.n_walls; w++)
                    first.walls[w].plug = t.walls[w].plug;
            }
        }
        hf_dem_free(&t);
    }
    if (st != HF_OK) {
        hf_particles_free(&all);
        free(rec);
        hf_dem_free(&first);
        return st;
    }
    /* install: every rank holds the whole set; rank 0 the sums of the counters */
    const int root = hf_par_rank() == 0;
    hf_particles_free(&s->p);
    hf_neigh_free(&s->nl);
    s->p = all;
    s->step = first.step;
    s->time = first.time;
    for (int w = 0; w < s->n_walls; w++)
        s->walls[w].plug = first.walls[w].plug;
    s->removed = root ? removed : 0;
    s->rim_contacts = root ? rim : 0;
    for (int k = 0; k < 6; k++) {
        s->removed_face[k] = root ? faces[k] : 0;
        s->removed_mass[k] = root ? mass[k] : 0.0;
        s->removed_volume[k] = root ? vol[k] : 0.0;
    }
    s->max_overlap = ov;
    s->ready = 0;
    const long builds = first.nl.builds;
    hf_dem_free(&first);
    if (d) { /* the first build keeps each rank's own and installs the histories */
        hf_domain_attach(d, s, 1);
        free(d->seed);
        d->seed = rec;
        d->nseed = nrec;
        s->nl.builds = builds;
        return HF_OK;
    }
    /* one rank: build, install; the build of the first step carries them over */
    hf_domain tmp;
    memset(&tmp, 0, sizeof tmp);
    st = hf_neigh_build(&s->nl, &s->p, s->skin, hf_dem_threads(s));
    if (st == HF_OK)
        st = install_histories(&tmp, s, rec, nrec);
    s->nl.builds = builds;
    free(tmp.hkey);
    free(tmp.hval);
    free(rec);
    return st;
}
