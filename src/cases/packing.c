/* Random sequential addition: each candidate centre is accepted when no sphere placed so far
 * lies within the exclusion distance. A cell grid of edge >= that distance means only the
 * 27 cells around the candidate need looking at. Which cells hold which sphere does not
 * change the outcome, only the cost. */
#include "cases/packing.h"

#include "dem/contact.h"
#include "dem/dem.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

hf_status hf_rsa_init(hf_rsa *g, const double lo[3], const double hi[3], double cell, long cap,
                      double d2)
{
    memset(g, 0, sizeof *g);
    g->cell = cell;
    g->cap = cap;
    g->d2 = d2;
    size_t ncell = 1;
    for (int k = 0; k < 3; k++) {
        g->lo[k] = lo[k] - cell;
        g->n[k] = (int)ceil((hi[k] - g->lo[k]) / cell) + 2;
        ncell *= (size_t)g->n[k];
    }
    g->head = malloc(ncell * sizeof *g->head);
    g->next = malloc((size_t)(cap > 0 ? cap : 1) * sizeof *g->next);
    g->pos = malloc(3 * (size_t)(cap > 0 ? cap : 1) * sizeof *g->pos);
    if (!g->head || !g->next || !g->pos) {
        hf_rsa_free(g);
        return HF_ENOMEM;
    }
    for (size_t c = 0; c < ncell; c++)
        g->head[c] = -1;
    return HF_OK;
}

int hf_rsa_try(hf_rsa *g, const double p[3])
{
    if (g->placed >= g->cap)
        return 0;
    int c[3];
    for (int k = 0; k < 3; k++) {
        c[k] = (int)((p[k] - g->lo[k]) / g->cell);
        if (c[k] < 1 || c[k] > g->n[k] - 2)
            return 0; /* outside the region the grid was made for */
    }
    for (int a = c[0] - 1; a <= c[0] + 1; a++)
        for (int b = c[1] - 1; b <= c[1] + 1; b++)
            for (int z = c[2] - 1; z <= c[2] + 1; z++)
                for (long q = g->head[((size_t)z * g->n[1] + b) * g->n[0] + a]; q >= 0;
                     q = g->next[q]) {
                    const double dx = g->pos[3 * q] - p[0], dy = g->pos[3 * q + 1] - p[1],
                                 dz = g->pos[3 * q + 2] - p[2];
                    if (dx * dx + dy * dy + dz * dz < g->d2)
                        return 0;
                }
    const size_t cell = ((size_t)c[2] * g->n[1] + c[1]) * g->n[0] + c[0];
    memcpy(g->pos + 3 * g->placed, p, 3 * sizeof *p);
    g->next[g->placed] = g->head[cell];
    g->head[cell] = g->placed;
    g->placed++;
    return 1;
}

void hf_rsa_free(hf_rsa *g)
{
    free(g->head);
    free(g->next);
    free(g->pos);
    memset(g, 0, sizeof *g);
}

double hf_fill_dt_fraction(const hf_config *cfg, const hf_contact_law *law)
{
    if (cfg->fill.dt_fraction > 0.0)
        return cfg->fill.dt_fraction;
    /* With rotation the tangential oscillator of a pair has mass (2/7) m* (solid spheres),
     * so its damping ratio is zeta_t = ct_frac zeta sqrt(k_n / (k_t 2/7)) (3.5 ct_frac zeta
     * with the default k_t = 2/7 k_n); a particle with n contacts needs n 2 zeta_t omega dt < 2
     * with omega dt ~ pi f: f < 1 / (n pi zeta_t), here with n = 8, more contacts than a
     * particle of a poured frictional bed has. (At f = 0.05 a bed with e = 0.3, zeta_t = 1.25,
     * never settled: 6 * 2 * 1.25 * pi * 0.05 = 2.4; this rule gives it f = 0.032. The
     * default bed, e = 0.5, zeta_t = 0.75, settles at f = 0.05 in the same simulated time as
     * at 1/(12 pi zeta_t) = 0.035, to the same solid fraction: 0.578 and 0.577.) */
    const double zeta_t =
        law->kt > 0.0 ? law->ct_frac * law->zeta * sqrt(law->kn / (law->kt * 2.0 / 7.0)) : 0.0;
    return zeta_t > 0.0 ? fmin(0.05, 1.0 / (8.0 * M_PI * zeta_t)) : 0.05;
}

hf_status hf_rsa_add_to_dem(const hf_rsa *g, hf_dem *s, double d, double rho)
{
    const double zero[3] = {0.0, 0.0, 0.0};
    hf_status st = HF_OK;
    for (long i = 0; i < g->placed && st == HF_OK; i++)
        st = hf_dem_add_particle(s, g->pos + 3 * i, zero, zero, d, rho, NULL);
    return st;
}
