/*
 * Neighbour search: cell lists + Verlet lists with a skin, contact history across rebuilds.
 *
 * At a build the particles are re-sorted by cell (counting sort, stable, so deterministic),
 * the half list holds every pair (i, j > i) with |x_i - x_j| < r_i + r_j + skin, and it stays
 * valid until some particle has moved more than (skin - margin)/2: two particles then have
 * closed at most skin - margin of the gap, so every pair within r_i + r_j + margin (the
 * distance at which the force loop starts the damping window, margin = dt vmax) is listed.
 * The tangential history of each touching pair is saved before the build under the pair's
 * indices then (owner, partner), and found again after it through the build's permutation
 * of the particles, which maps each particle to its index before: a
 * rebuild or re-sort never changes a contact, and no search over ids is needed.
 *
 * Particles that leave through an open face are removed by hf_neigh_compact, which drops
 * them from the particles and the list (their pairs go, the others keep their place and
 * history): the list stays valid under the same displacement test, so a removal costs one
 * pass over the list instead of a build. In a discharge a particle leaves every few tens of
 * steps, and a build costs several steps. A build, when the test asks for one, starts from
 * the compacted particles and list.
 */
#include "dem/dem.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void hf_neigh_init(hf_neigh *nl) { memset(nl, 0, sizeof *nl); }

void hf_neigh_free(hf_neigh *nl)
{
    free(nl->start);
    free(nl->j);
    free(nl->hist);
    free(nl->cell_start);
    free(nl->cell_of);
    free(nl->perm);
    free(nl->tmp);
    free(nl->kept);
    free(nl->kstart);
    free(nl->win_end);
    free(nl->gidx);
    free(nl->gcs);
    hf_neigh_init(nl);
}

static int grow(void **a, size_t *cap, size_t want, size_t elem)
{
    if (want <= *cap)
        return 1;
    size_t c = want + want / 4 + 16;
    void *t = realloc(*a, c * elem);
    if (!t)
        return 0;
    *a = t;
    *cap = c;
    return 1;
}

/* Save the non-zero histories of the current list by owner (kstart) and partner index, in
 * list order, before the particles are re-sorted. */
static hf_status save_history(hf_neigh *nl, const hf_particles *p)
{
    nl->n_kept = 0;
    if (!nl->start)
        return HF_OK;
    /* with pre (the domain moved particles before the build) every row the list holds */
    const size_t nb = nl->pre || nl->n_built < p->n ? nl->n_built : p->n;
    size_t cnt = 0;
    for (size_t q = 0; q < nl->start[nb]; q++) {
        const double *h = nl->hist + HF_CONTACT_HIST * q;
        cnt += (h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0 || h[3] != 0.0);
    }
    if (cnt > nl->cap_kept) {
        hf_neigh_kept *t = realloc(nl->kept, cnt * sizeof *t);
        if (!t)
            return HF_ENOMEM;
        nl->kept = t;
        nl->cap_kept = cnt;
    }
    const size_t need = (nl->n_built > p->n ? nl->n_built : p->n) + 1;
    if (!grow((void **)&nl->kstart, &nl->cap_kstart, need, sizeof *nl->kstart))
        return HF_ENOMEM;
    for (size_t a = 0; a < nb; a++) {
        nl->kstart[a] = nl->n_kept;
        for (size_t q = nl->start[a]; q < nl->start[a + 1]; q++) {
            const double *h = nl->hist + HF_CONTACT_HIST * q;
            if (h[0] == 0.0 && h[1] == 0.0 && h[2] == 0.0 && h[3] == 0.0)
                continue;
            hf_neigh_kept *k = &nl->kept[nl->n_kept++];
            k->partner = nl->j[q];
            memcpy(k->h, h, sizeof k->h);
        }
    }
    nl->kstart[nb] = nl->n_kept;
    for (size_t a = nb; a < nl->n_built; a++) /* particles the list never held: none kept */
        nl->kstart[a + 1] = nl->n_kept;
    return HF_OK;
}

/* Particle k within r_i + r_k + skin of the point (xi, yi, zi) of radius ri: a listed pair. */
static inline int in_reach(const double *x, const double *rad, size_t k, double xi, double yi,
                           double zi, double ri, double skin)
{
    const double ex = x[3 * k] - xi, ey = x[3 * k + 1] - yi, ez = x[3 * k + 2] - zi;
    const double rc = ri + rad[k] + skin;
    return ex * ex + ey * ey + ez * ez < rc * rc;
}

hf_status hf_neigh_build(hf_neigh *nl, hf_particles *p, double skin, int threads)
{
    hf_status st = save_history(nl, p);
    if (st != HF_OK)
        return st;
    /* the histories are found again through each particle's index before the build, perm */
    const size_t n_old = nl->start ? nl->n_built : 0;
    const size_t n = p->n, ng = p->ng, g0 = p->g0;
    const int nthr = threads > 1 ? threads : 1;
    nl->n_built = n;
    nl->n_pairs = 0;
    nl->builds++;
    nl->win_nt = 0;
    nl->wreach_ok = 0;
    if (n > nl->cap_n || !nl->start) {
        size_t c = n + n / 4 + 16;
        size_t *a = realloc(nl->start, (c + 1) * sizeof *a);
        if (!a)
            return HF_ENOMEM;
        nl->start = a;
        size_t *b = realloc(nl->cell_of, c * sizeof *b);
        if (!b)
            return HF_ENOMEM;
        nl->cell_of = b;
        size_t *d = realloc(nl->perm, c * sizeof *d);
        if (!d)
            return HF_ENOMEM;
        nl->perm = d;
        double *t = realloc(nl->tmp, 4 * c * sizeof *t);
        if (!t)
            return HF_ENOMEM;
        nl->tmp = t;
        nl->cap_n = c;
    }
    nl->start[0] = 0;
    if (n == 0)
        return HF_OK;

    /* grid over the bounding box (of the owned particles and the ghosts) */
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double rmax = 0.0;
    for (size_t m = 0; m < n + ng; m++) {
        const size_t i = m < n ? m : g0 + (m - n);
        for (int k = 0; k < 3; k++) {
            const double xk = p->x[3 * i + k];
            lo[k] = xk < lo[k] ? xk : lo[k];
            hi[k] = xk > hi[k] ? xk : hi[k];
        }
        rmax = p->radius[i] > rmax ? p->radius[i] : rmax;
    }
    for (int k = 0; k < 3; k++)
        if (!isfinite(lo[k]) || !isfinite(hi[k]))
            return HF_ENONFINITE; /* the caller reports which particle */
    double cell = 2.0 * rmax + skin;
    double nc[3];
    for (;;) {
        double total = 1.0;
        for (int k = 0; k < 3; k++) {
            nc[k] = floor((hi[k] - lo[k]) / cell) + 1.0;
            total *= nc[k];
        }
        if (total <= 2.0 * (double)(n + ng) + 1000.0)
            break;
        cell *= 1.25; /* sparse system: fewer, larger cells */
    }
    const size_t ncell = (size_t)(nc[0] * nc[1] * nc[2]);
    if (!grow((void **)&nl->cell_start, &nl->n_cells_cap, ncell + 1, sizeof(size_t)))
        return HF_ENOMEM;
    nl->cell = cell;
    for (int k = 0; k < 3; k++) {
        nl->lo[k] = lo[k];
        nl->nc[k] = (int)nc[k];
    }
    const int nx = nl->nc[0], ny = nl->nc[1], nz = nl->nc[2];

    /* counting sort by cell (stable) and re-sort of the particles */
    size_t *cs = nl->cell_start;
    memset(cs, 0, (ncell + 1) * sizeof *cs);
    for (size_t i = 0; i < n; i++) {
        int c[3];
        for (int k = 0; k < 3; k++) {
            c[k] = (int)((p->x[3 * i + k] - lo[k]) / cell);
            if (c[k] >= nl->nc[k])
                c[k] = nl->nc[k] - 1;
        }
        const size_t id = ((size_t)c[2] * (size_t)ny + (size_t)c[1]) * (size_t)nx + (size_t)c[0];
        nl->cell_of[i] = id;
        cs[id + 1]++;
    }
    for (size_t c = 0; c < ncell; c++)
        cs[c + 1] += cs[c];
    for (size_t i = 0; i < n; i++)
        nl->perm[cs[nl->cell_of[i]]++] = i;
    /* cs[c] now holds the end of cell c; shift back to starts */
    for (size_t c = ncell; c > 0; c--)
        cs[c] = cs[c - 1];
    cs[0] = 0;
    hf_particles_permute(p, nl->perm, nl->tmp);
    for (size_t k = 0; k < n; k++)
        nl->cell_of[k] = 0;
    for (size_t c = 0; c < ncell; c++)
        for (size_t k = cs[c]; k < cs[c + 1]; k++)
            nl->cell_of[k] = c;
    memcpy(p->x0, p->x, 3 * n * sizeof(double));
    /* the ghosts by cell (their data stay where the domain put them) */
    if (!grow((void **)&nl->gcs, &nl->cap_gcs, ncell + 1, sizeof(size_t)) ||
        !grow((void **)&nl->gidx, &nl->cap_gidx, 2 * ng + 1, sizeof(size_t)))
        return HF_ENOMEM;
    size_t *gcs = nl->gcs, *gcell = nl->gidx + ng;
    memset(gcs, 0, (ncell + 1) * sizeof *gcs);
    for (size_t m = 0; m < ng; m++) {
        int c[3];
        for (int k = 0; k < 3; k++) {
            c[k] = (int)((p->x[3 * (g0 + m) + k] - lo[k]) / cell);
            if (c[k] >= nl->nc[k])
                c[k] = nl->nc[k] - 1;
        }
        gcell[m] = ((size_t)c[2] * (size_t)ny + (size_t)c[1]) * (size_t)nx + (size_t)c[0];
        gcs[gcell[m] + 1]++;
    }
    for (size_t c = 0; c < ncell; c++)
        gcs[c + 1] += gcs[c];
    for (size_t m = 0; m < ng; m++)
        nl->gidx[gcs[gcell[m]]++] = g0 + m;
    for (size_t c = ncell; c > 0; c--)
        gcs[c] = gcs[c - 1];
    gcs[0] = 0;

    /* two passes over the 27 neighbouring cells: count, then fill */
    size_t *cnt = nl->start + 1;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) {
            for (size_t i = 0; i < n; i++)
                nl->start[i + 1] += nl->start[i];
            nl->n_pairs = nl->start[n];
            size_t capj = nl->cap_pairs, caph = nl->cap_pairs;
            if (!grow((void **)&nl->j, &capj, nl->n_pairs, sizeof(uint32_t)) ||
                !grow((void **)&nl->hist, &caph, nl->n_pairs, HF_CONTACT_HIST * sizeof(double)))
                return HF_ENOMEM;
            nl->cap_pairs = capj < caph ? capj : caph;
        }
        const double *x = p->x, *rad = p->radius;
        const size_t *cstart = cs, *gstart = gcs, *gidx = nl->gidx;
        uint32_t *jl = nl->j;
        const size_t *st0 = nl->start;
        const int np = pass;
#pragma omp parallel for schedule(static) num_threads(nthr) if (nthr > 1)
        for (size_t i = 0; i < n; i++) {
            const size_t c = nl->cell_of[i];
            const int cx = (int)(c % (size_t)nx), cy = (int)((c / (size_t)nx) % (size_t)ny),
                      cz = (int)(c / ((size_t)nx * (size_t)ny));
            size_t m = 0, w = np ? st0[i] : 0;
            const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2], ri = rad[i];
            for (int dz = -1; dz <= 1; dz++) {
                const int z = cz + dz;
                if (z < 0 || z >= nz)
                    continue;
                for (int dy = -1; dy <= 1; dy++) {
                    const int y = cy + dy;
                    if (y < 0 || y >= ny)
                        continue;
                    for (int dx = -1; dx <= 1; dx++) {
                        const int xx = cx + dx;
                        if (xx < 0 || xx >= nx)
                            continue;
                        const size_t cc = ((size_t)z * (size_t)ny + (size_t)y) * (size_t)nx +
                                          (size_t)xx;
                        size_t k0 = cstart[cc], k1 = cstart[cc + 1];
                        if (k0 <= i)
                            k0 = i + 1;
                        /* the owned particles after i in the cell, then its ghosts */
                        for (size_t k = k0; k < k1; k++)
                            if (in_reach(x, rad, k, xi, yi, zi, ri, skin)) {
                                if (np)
                                    jl[w++] = (uint32_t)k;
                                else
                                    m++;
                            }
                        for (size_t gq = gstart[cc]; gq < gstart[cc + 1]; gq++)
                            if (in_reach(x, rad, gidx[gq], xi, yi, zi, ri, skin)) {
                                if (np)
                                    jl[w++] = (uint32_t)gidx[gq];
                                else
                                    m++;
                            }
                    }
                }
            }
            if (!np)
                cnt[i] = m;
        }
    }
    /* carry the history over: for the pair (i, j) now, the particles' indices a, b before
     * the build; the pair was listed under the smaller one, in the saved order */
    if (nl->n_kept) {
        const size_t *pre = nl->pre;
        for (size_t i = 0; i < n; i++) {
            const size_t a = pre ? pre[nl->perm[i]] : nl->perm[i];
            for (size_t q = nl->start[i]; q < nl->start[i + 1]; q++) {
                double *h = nl->hist + HF_CONTACT_HIST * q;
                const size_t jq = nl->j[q];
                const size_t b = jq >= n ? pre[n + (jq - g0)] : pre ? pre[nl->perm[jq]]
                                                                     : nl->perm[jq];
                const size_t own = a < b ? a : b, other = a < b ? b : a;
                h[0] = h[1] = h[2] = h[3] = 0.0;
                if (own >= n_old) /* also a particle the list did not hold (SIZE_MAX) */
                    continue;
                for (size_t k = nl->kstart[own]; k < nl->kstart[own + 1]; k++) {
                    if (nl->kept[k].partner != other)
                        continue;
                    const double sgn = a == own ? 1.0 : -1.0; /* held as the force on own */
                    for (int c = 0; c < 3; c++)
                        h[c] = sgn * nl->kept[k].h[c];
                    h[3] = nl->kept[k].h[3]; /* a scalar: no orientation */
                    break;
                }
            }
        }
    } else if (nl->n_pairs) {
        memset(nl->hist, 0, nl->n_pairs * HF_CONTACT_HIST * sizeof(double));
    }
    return HF_OK;
}

hf_status hf_neigh_compact(hf_neigh *nl, hf_particles *p, const unsigned char *keep)
{
    const size_t n = p->n, nb = nl->start ? nl->n_built : 0;
    if (nb > n)
        return HF_EINVAL; /* a list of particles that p does not hold */
    /* the list holds particles 0 .. nb - 1 (those added since have no pairs yet) */
    size_t *new_of = nl->perm; /* scratch of the build, n_built entries */
    size_t m = 0;
    for (size_t a = 0; a < nb; a++)
        new_of[a] = keep[a] ? m++ : SIZE_MAX;
    /* in place, front to back: particle a's pairs move to new_of[a] <= a, so nothing is
     * overwritten before it is read (start[a], start[a + 1] are read before start[new_of[a]]
     * is written) */
    size_t w = 0;
    for (size_t a = 0; a < nb; a++) {
        const size_t q0 = nl->start[a], q1 = nl->start[a + 1];
        if (!keep[a])
            continue;
        nl->start[new_of[a]] = w;
        nl->cell_of[new_of[a]] = nl->cell_of[a];
        for (size_t q = q0; q < q1; q++) {
            const size_t j = nl->j[q];
            if (j < nb && !keep[j])
                continue;
            nl->j[w] = (uint32_t)(j < nb ? new_of[j] : j); /* a ghost stays where it is */
            if (w != q)
                memcpy(nl->hist + HF_CONTACT_HIST * w, nl->hist + HF_CONTACT_HIST * q,
                       HF_CONTACT_HIST * sizeof(double));
            w++;
        }
    }
    if (nl->start) {
        nl->start[m] = w;
        nl->n_built = m;
        nl->n_pairs = w;
    }
    hf_particles_compact(p, keep);
    nl->win_nt = 0;
    nl->wreach_ok = 0;
    nl->compactions++;
    return HF_OK;
}

int hf_neigh_needs_build(const hf_neigh *nl, size_t n, double skin, double margin,
                         double d2max)
{
    if (!nl->start || nl->n_built != n)
        return 1;
    const double half = 0.5 * (skin - margin);
    if (half <= 0.0)
        return 1;
    return d2max > half * half;
}

int hf_neigh_set_history(hf_neigh *nl, size_t a, size_t b, const double h[4])
{
    const size_t n = nl->n_built;
    for (int side = 0; side < 2; side++) {
        const size_t i = side ? b : a, j = side ? a : b;
        if (i >= n)
            continue;
        for (size_t q = nl->start[i]; q < nl->start[i + 1]; q++) {
            if (nl->j[q] != j)
                continue;
            double *hq = nl->hist + HF_CONTACT_HIST * q;
            const double sgn = side ? -1.0 : 1.0;
            for (int c = 0; c < 3; c++)
                hq[c] = sgn * h[c];
            hq[3] = h[3];
            return 1;
        }
    }
    return 0;
}

int hf_neigh_history(const hf_neigh *nl, const hf_particles *p, int64_t a, int64_t b,
                     double h[3])
{
    for (size_t i = 0; i < p->n; i++) {
        if (p->id[i] != a && p->id[i] != b)
            continue;
        for (size_t q = nl->start[i]; q < nl->start[i + 1]; q++) {
            const int64_t other = p->id[nl->j[q]];
            if (other != (p->id[i] == a ? b : a))
                continue;
            const double sgn = p->id[i] == a ? 1.0 : -1.0;
            for (int c = 0; c < 3; c++)
                h[c] = sgn * nl->hist[HF_CONTACT_HIST * q + c];
            return 1;
        }
    }
    h[0] = h[1] = h[2] = 0.0;
    return 0;
}
