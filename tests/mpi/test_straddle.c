/*
 * A sheared, rolling contact carried back and forth across a subdomain cut (run under
 * mpirun on 2 or more ranks). Two spheres pressed together along x, spun against each other
 * about z (so the contact slides and rolls, with the tangential spring at its Coulomb limit
 * part of the time) and driven up and down along z through the cut between ranks 0 and 1,
 * while anchor spheres, far apart and far away, hold the cut where it is (their
 * counts keep the ranks within the 5 % that triggers a re-cut). Every step the same system
 * on one rank, without a decomposition, runs beside it in the same process: the pair's
 * force, torque and history must agree to round-off, and the pair must change rank many
 * times.
 */
#include "dem/dem.h"
#include "par/domain.h"
#include "par/par.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define D 1e-3
#define N_ANCHOR 200

typedef struct drive {
    const hf_dem *s;
} drive;

/* Press the pair together, spin it, and carry it along z: a_z = -w^2 Z sin(w t). */
static void drive_force(void *user, const hf_particles *p, double *f, double *torque)
{
    const drive *dr = user;
    const double w = 2.0 * M_PI * 500.0, Z = 3.0 * D, t = dr->s->time;
    const double spin = 5e-7 * sin(2.0 * M_PI * 300.0 * t); /* stick and slip in turn */
    for (size_t i = 0; i < p->n; i++) {
        if (p->id[i] > 1)
            continue;
        const double sgn = p->id[i] == 0 ? 1.0 : -1.0;
        f[3 * i] += sgn * 2e-3;
        f[3 * i + 2] += p->mass[i] * (-w * w * Z * sin(w * t)) ;
        torque[3 * i + 2] += spin; /* both the same way: the surfaces slide past each other */
        torque[3 * i + 1] += 0.2 * spin;
    }
}

static void setup(hf_dem *s, drive *dr)
{
    hf_dem_init(s, 1);
    s->g[2] = 0.0;
    s->law = hf_contact_law_make(2000.0, 2.0 / 7.0 * 2000.0, 0.6, 0.0, 0.3);
    s->law.mu_r = 0.05;
    const double v0 = 2.0 * M_PI * 500.0 * 3.0 * D; /* z(t) = Z sin(w t) */
    double x[3] = {0.0, 0.0, 0.0}, v[3] = {0.0, 0.0, v0}, w[3] = {0.0, 0.0, 0.0};
    hf_dem_add_particle(s, x, v, w, D, 2500.0, NULL);
    x[0] = 0.998 * D;
    hf_dem_add_particle(s, x, v, w, D, 2500.0, NULL);
    /* anchors below and above, along a far line: N_ANCHOR below and so many above that the
     * first cut falls at the pair, z = 0 (N = R (N_ANCHOR + 1) particles in all) */
    const int above = hf_par_size() * (N_ANCHOR + 1) - N_ANCHOR - 2;
    for (int k = 0; k < N_ANCHOR + above; k++) {
        const double z = k < N_ANCHOR ? -(20.0 * D + 3.0 * D * k)
                                      : 20.0 * D + 3.0 * D * (k - N_ANCHOR);
        double xa[3] = {50.0 * D, 0.0, z}, zero[3] = {0.0, 0.0, 0.0};
        hf_dem_add_particle(s, xa, zero, zero, D, 2500.0, NULL);
    }
    s->dt = 2e-6;
    s->skin = 0.2 * D;
    s->threads = 1;
    dr->s = s;
    s->hooks.force = drive_force;
    s->hooks.user = dr;
}

/* The pair's force, torque (on both) and history (on id 0), summed over the ranks that
 * own them; found: on how many ranks the pair is listed. */
static void pair_state(const hf_dem *s, double out[16], int *owner0)
{
    memset(out, 0, 16 * sizeof *out);
    *owner0 = 0;
    for (size_t i = 0; i < s->p.n; i++)
        if (s->p.id[i] <= 1) {
            const int b = (int)s->p.id[i] * 6;
            for (int c = 0; c < 3; c++) {
                out[b + c] = s->p.f[3 * i + c];
                out[b + 3 + c] = s->p.torque[3 * i + c];
            }
            if (s->p.id[i] == 0)
                *owner0 = hf_par_rank() + 1;
        }
    double h[3];
    if (hf_dem_find(s, 0) >= 0 && hf_neigh_history(&s->nl, &s->p, 0, 1, h))
        for (int c = 0; c < 3; c++)
            out[12 + c] = h[c];
    out[15] = 0.0;
    if (hf_dem_find(s, 0) >= 0) { /* the normal force, h[3], for the Coulomb test */
        const long i = hf_dem_find(s, 0);
        for (size_t q = s->nl.start[i]; q < s->nl.start[i + 1]; q++)
            if (s->p.id[s->nl.j[q]] == 1)
                out[15] = s->nl.hist[HF_CONTACT_HIST * q + 3];
        for (size_t k = 0; k < s->p.n + s->p.ng; k++) {
            const size_t j = k < s->p.n ? k : s->p.g0 + (k - s->p.n);
            if (s->p.id[j] != 1 || j >= s->p.n)
                continue;
            for (size_t q = s->nl.start[j]; q < s->nl.start[j + 1]; q++)
                if (s->nl.j[q] == (size_t)i)
                    out[15] = s->nl.hist[HF_CONTACT_HIST * q + 3];
        }
    }
}

int main(int argc, char **argv)
{
    hf_par_init(&argc, &argv);
    const int R = hf_par_size(), root = hf_par_rank() == 0;
    hf_diag diag;
    hf_diag_init(&diag);
    hf_dem one, many;
    drive d1, d2;
    setup(&one, &d1);
    setup(&many, &d2);
    hf_domain *dom = hf_domain_new();
    hf_domain_attach(dom, &many, 1);
    int fails = 0, crossings = 0, last_owner = -1, slid = 0;
    double worst = 0.0, scale = 0.0;
    for (int step = 0; step < 5000; step++) {
        if (hf_dem_run(&one, 1, &diag) != HF_OK || hf_dem_run(&many, 1, &diag) != HF_OK) {
            fprintf(stderr, "run failed: %s\n", diag.text ? diag.text : "");
            hf_par_abort(1);
        }
        double a[16], b[16];
        int o1, o2;
        pair_state(&one, a, &o1);
        pair_state(&many, b, &o2);
        /* the serial one is the same on every rank; the distributed one summed over owners */
        double hb[3] = {b[12], b[13], b[14]};
        hf_par_sum(b, 12);
        /* history: from the owner of id 0 only */
        double h0[3] = {o2 ? hb[0] : 0.0, o2 ? hb[1] : 0.0, o2 ? hb[2] : 0.0};
        hf_par_sum(h0, 3);
        for (int c = 0; c < 3; c++)
            b[12 + c] = h0[c];
        long own = o2;
        hf_par_sum_long(&own, 1);
        if (last_owner >= 0 && own != last_owner)
            crossings++;
        last_owner = (int)own;
        for (int c = 0; c < 15; c++) {
            scale = fabs(a[c]) > scale ? fabs(a[c]) : scale;
            const double e = fabs(a[c] - b[c]);
            worst = e > worst ? e : worst;
        }
        const double ht = sqrt(a[12] * a[12] + a[13] * a[13] + a[14] * a[14]);
        slid |= a[15] > 0.0 && ht > 0.999 * 0.3 * a[15];
    }
    const double rel = worst / scale;
    if (root)
        printf("straddle on %d ranks: %d crossings of the cut, largest difference %.3g of the "
               "largest component, contact at its Coulomb limit: %s\n",
               R, crossings, rel, slid ? "yes" : "no");
    if (rel > 1e-10)
        fails++, root ? fprintf(stderr, "FAIL: force/torque/history differ by %.3g\n", rel) : 0;
    if (R > 1 && crossings < 8)
        fails++, root ? fprintf(stderr, "FAIL: only %d crossings\n", crossings) : 0;
    hf_dem_free(&one);
    hf_dem_free(&many);
    hf_domain_free(dom);
    hf_diag_free(&diag);
    hf_par_finalize();
    return fails ? 1 : 0;
}
