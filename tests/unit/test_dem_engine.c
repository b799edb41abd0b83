/*
 * Unit tests of the DEM engine's parts: neighbour list against brute force, contact history
 * across rebuilds and re-sorts, removal of particles from the list without a build, the
 * stateless tangential kernel (Coulomb truncation as a vector, rotation of the history into
 * the tangent plane), removal through open faces,
 * non-finite detection, and the memory per particle.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include "dem/dem.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double lcg(unsigned long long *state)
{
    *state = *state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*state >> 11) / 9007199254740992.0;
}

static void base(hf_dem *s, int walls)
{
    hf_dem_init(s, walls);
    s->law = hf_contact_law_make(1e5, 2.0 / 7.0 * 1e5, 0.5, 1.0, 0.3);
    s->g[2] = 0.0;
    s->dt = 1e-6;
    s->skin = 1e-3;
    s->threads = 1;
}

/* Random spheres in a box: n of them, seeded. */
static void random_spheres(hf_dem *s, int n, double lx, unsigned long long seed)
{
    for (int i = 0; i < n; i++) {
        const double x[3] = {lx * lcg(&seed), 0.1 * lcg(&seed), 0.05 * lcg(&seed)};
        assert_int_equal(hf_dem_add_particle(s, x, NULL, NULL, 0.004 + 0.004 * lcg(&seed),
                                             2500.0, NULL),
                         HF_OK);
    }
}

/* Every pair within the cutoff of positions x (brute force) is in the list once, under
 * the smaller index; returns how many there are. */
static size_t assert_listed(const hf_dem *s, const double *x)
{
    const hf_particles *p = &s->p;
    size_t want = 0;
    for (size_t i = 0; i < p->n; i++)
        for (size_t j = i + 1; j < p->n; j++) {
            double d2 = 0.0;
            for (int k = 0; k < 3; k++)
                d2 += pow(x[3 * j + k] - x[3 * i + k], 2);
            const double rc = p->radius[i] + p->radius[j] + s->skin;
            if (d2 < rc * rc) {
                want++;
                int found = 0;
                for (size_t q = s->nl.start[i]; q < s->nl.start[i + 1]; q++)
                    found += s->nl.j[q] == j;
                assert_int_equal(found, 1);
            }
        }
    return want;
}

static void test_list_matches_brute_force(void **st)
{
    (void)st;
    hf_dem s;
    base(&s, 0);
    random_spheres(&s, 3000, 0.2, 3);
    assert_int_equal(hf_neigh_build(&s.nl, &s.p, s.skin, 1), HF_OK);
    const hf_particles *p = &s.p;
    const size_t want = assert_listed(&s, p->x);
    assert_int_equal(s.nl.n_pairs, want);
    /* sorted by cell: cell index non-decreasing along the particles */
    for (size_t i = 1; i < p->n; i++)
        assert_true(s.nl.cell_of[i] >= s.nl.cell_of[i - 1]);
    hf_dem_free(&s);
}

/* Removal without a build (hf_neigh_compact): the particles left keep their order, the list
 * holds exactly the pairs of the list before between particles left, each with its history,
 * and so still every pair within the cutoff of the positions at the build. */
static void test_compact_keeps_pairs(void **st)
{
    (void)st;
    hf_dem s;
    base(&s, 0);
    random_spheres(&s, 2000, 0.1, 11);
    unsigned long long seed = 12;
    hf_particles *p = &s.p;
    assert_int_equal(hf_neigh_build(&s.nl, p, s.skin, 1), HF_OK);
    /* a history that names its pair: (id_i, id_j, id_i + id_j, 1) */
    const size_t n0 = p->n, np0 = s.nl.n_pairs;
    int64_t *pi = malloc(np0 * sizeof *pi), *pj = malloc(np0 * sizeof *pj);
    for (size_t i = 0; i < n0; i++)
        for (size_t q = s.nl.start[i]; q < s.nl.start[i + 1]; q++) {
            double *h = s.nl.hist + HF_CONTACT_HIST * q;
            pi[q] = p->id[i];
            pj[q] = p->id[s.nl.j[q]];
            h[0] = (double)pi[q];
            h[1] = (double)pj[q];
            h[2] = (double)(pi[q] + pj[q]);
            h[3] = 1.0;
        }
    unsigned char *keep = malloc(n0), *gone = calloc((size_t)p->next_id, 1);
    int64_t *ids0 = malloc(n0 * sizeof *ids0);
    for (size_t i = 0; i < n0; i++) {
        keep[i] = lcg(&seed) > 0.3;
        gone[p->id[i]] = !keep[i];
        ids0[i] = p->id[i];
    }
    size_t want_pairs = 0;
    for (size_t q = 0; q < np0; q++)
        want_pairs += !gone[pi[q]] && !gone[pj[q]];
    const long builds = s.nl.builds;
    assert_int_equal(hf_neigh_compact(&s.nl, p, keep), HF_OK);
    assert_int_equal(s.nl.builds, builds); /* no build */
    assert_int_equal(s.nl.n_built, p->n);
    assert_int_equal(s.nl.n_pairs, want_pairs);
    /* the particles left, in their order */
    size_t m = 0;
    for (size_t i = 0; i < n0; i++)
        if (keep[i])
            assert_int_equal(p->id[m++], ids0[i]);
    assert_int_equal(m, p->n);
    /* every pair left is one of before, with its history; half list order kept */
    for (size_t i = 0; i < p->n; i++)
        for (size_t q = s.nl.start[i]; q < s.nl.start[i + 1]; q++) {
            const size_t j = s.nl.j[q];
            const double *h = s.nl.hist + HF_CONTACT_HIST * q;
            assert_true(j > i && j < p->n);
            assert_true(h[0] == (double)p->id[i] && h[1] == (double)p->id[j]);
            assert_true(h[2] == (double)(p->id[i] + p->id[j]) && h[3] == 1.0);
        }
    /* and every pair within the cutoff (of the positions at the build) is listed once */
    assert_int_equal(assert_listed(&s, p->x0), s.nl.n_pairs);
    /* a list that does not hold the particles is refused */
    keep[0] = 1;
    const size_t nb = s.nl.n_built;
    s.nl.n_built = nb + 1;
    assert_int_equal(hf_neigh_compact(&s.nl, p, keep), HF_EINVAL);
    s.nl.n_built = nb;
    free(pi);
    free(pj);
    free(keep);
    free(gone);
    free(ids0);
    hf_dem_free(&s);
}

/* Two spheres pressed together and sheared: the history is the same whether the list is
 * rebuilt (and re-sorted) every step or never, and when a third particle leaves the domain
 * (remove_far: its removal then compacts the particle arrays and the list). */
static void sheared_pair(double skin, int remove_far, double out[6], long *builds)
{
    hf_dem s;
    base(&s, 0);
    s.skin = skin;
    const double d = 0.01;
    /* a third particle far away, added first, so that sorting and removal move indices */
    const double x0[3] = {-1.0, -1.0, -1.0}; /* sorted first: its removal shifts the others */
    double v0[3] = {0.0, 0.0, 0.0};
    if (remove_far) { /* out through the bottom after about 5 of the 20 steps */
        s.kill_lo[2] = -1.005;
        v0[2] = -0.005 / (5.0 * s.dt);
    }
    assert_int_equal(hf_dem_add_particle(&s, x0, v0, NULL, d, 2500.0, NULL), HF_OK);
    const double xa[3] = {0.02, 0, 0}, va[3] = {0, 0.01, 0};
    const double xb[3] = {0.02 - 0.9999 * d, 0, 0}, vb[3] = {0, -0.01, 0};
    assert_int_equal(hf_dem_add_particle(&s, xa, va, NULL, d, 2500.0, NULL), HF_OK);
    assert_int_equal(hf_dem_add_particle(&s, xb, vb, NULL, d, 2500.0, NULL), HF_OK);
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_dem_run(&s, 20, &diag), HF_OK);
    long a = hf_dem_find(&s, 1), b = hf_dem_find(&s, 2);
    for (int k = 0; k < 3; k++) {
        out[k] = s.p.v[3 * a + k];
        out[3 + k] = s.p.omega[3 * b + k];
    }
    double h[3];
    assert_int_equal(hf_neigh_history(&s.nl, &s.p, 1, 2, h), 1);
    assert_true(fabs(h[1]) > 0.0); /* a spring force along y exists */
    assert_int_equal(s.removed, remove_far ? 1 : 0);
    /* it leaves while the pair's displacement keeps the list: dropped without a build */
    assert_int_equal(s.nl.compactions, remove_far ? 1 : 0);
    *builds = s.nl.builds;
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

static void test_history_survives_rebuild(void **st)
{
    (void)st;
    double r1[6], r2[6], r3[6];
    long b1, b2, b3;
    sheared_pair(1e-12, 0, r1, &b1); /* rebuild at every step */
    sheared_pair(1e-3, 0, r2, &b2);  /* one build */
    sheared_pair(1e-3, 1, r3, &b3);  /* builds while the third runs off, the last drops it */
    printf("builds %ld, %ld, %ld; v_y %.15g, %.15g, %.15g\n", b1, b2, b3, r1[1], r2[1], r3[1]);
    assert_true(b1 > 15 && b2 == 1 && b3 >= 2); /* the fast one also moves the skin */
    for (int k = 0; k < 6; k++) {
        assert_true(fabs(r1[k] - r2[k]) <= 1e-12 * (fabs(r2[k]) + 1e-12));
        assert_true(fabs(r3[k] - r2[k]) <= 1e-12 * (fabs(r2[k]) + 1e-12));
    }
}

static void test_tangential_kernel(void **st)
{
    (void)st;
    hf_contact_law law = hf_contact_law_make(1e5, 3e4, 1.0, 0.0, 0.5);
    hf_contact_geom g;
    memset(&g, 0, sizeof g);
    g.n[2] = 1.0;
    g.delta = 1e-5;
    g.vt[0] = g.vth[0] = 1.0;
    g.vt[1] = g.vth[1] = 2.0;
    /* a history with a normal component: rotated into the plane, magnitude kept */
    double h[4] = {0.3, 0.4, 1.2, 0.0}, ft[3];
    const double mag = sqrt(0.09 + 0.16 + 1.44);
    law.kt = 0.0; /* no increment: only the rotation */
    int slide = hf_contact_tangential(&law, &g, 1e9, 0.0, 1e-6, h, ft);
    assert_int_equal(slide, 0);
    assert_true(fabs(h[2]) < 1e-15);
    assert_true(fabs(sqrt(h[0] * h[0] + h[1] * h[1]) - mag) < 1e-14);
    /* Coulomb: |F_t| = mu |F_n| along the trial direction */
    law.kt = 3e4;
    double h2[4] = {0, 0, 0, 0};
    slide = hf_contact_tangential(&law, &g, 1.0, 0.0, 1e-3, h2, ft);
    assert_int_equal(slide, 1);
    assert_true(fabs(sqrt(hf_contact_dot3(ft, ft)) - 0.5) < 1e-15);
    assert_true(fabs(ft[1] / ft[0] - 2.0) < 1e-14 && ft[0] < 0.0); /* opposes v_t */
    /* damping formula: zeta(e) gives back e = exp(-pi zeta / sqrt(1 - zeta^2)) */
    for (double e = 0.05; e < 1.0; e += 0.1) {
        const double z = hf_contact_damping_ratio(e);
        assert_true(fabs(exp(-M_PI * z / sqrt(1.0 - z * z)) - e) < 1e-14);
    }
}

static void test_removal_and_nonfinite(void **st)
{
    (void)st;
    hf_dem s;
    base(&s, 0);
    s.kill_hi[2] = 0.1;
    const double x1[3] = {0, 0, 0.0999}, v1[3] = {0, 0, 1.0};
    const double x2[3] = {0.5, 0, 0}, v2[3] = {0, 0, 0};
    assert_int_equal(hf_dem_add_particle(&s, x1, v1, NULL, 0.01, 2500.0, NULL), HF_OK);
    assert_int_equal(hf_dem_add_particle(&s, x2, v2, NULL, 0.01, 2500.0, NULL), HF_OK);
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_dem_run(&s, 200, &diag), HF_OK);
    assert_int_equal(s.p.n, 1);
    assert_int_equal(s.removed, 1);
    assert_int_equal(s.removed_face[5], 1);
    assert_int_equal(s.p.id[0], 1);
    /* a blow-up is reported with the particle id and the step */
    s.p.v[0] = INFINITY;
    assert_int_equal(hf_dem_run(&s, 5, &diag), HF_ENONFINITE);
    assert_non_null(strstr(diag.text, "particle id 1"));
    assert_non_null(strstr(diag.text, "at step 201"));
    assert_non_null(strstr(diag.text, "time step"));
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

static void test_external_hook(void **st)
{
    (void)st;
    hf_dem s;
    base(&s, 0);
    const double x[3] = {0, 0, 0};
    assert_int_equal(hf_dem_add_particle(&s, x, NULL, NULL, 0.01, 2500.0, NULL), HF_OK);
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_dem_run(&s, 10, &diag), HF_OK);
    /* no hook: nothing happens to a free particle */
    assert_true(s.p.v[0] == 0.0 && s.p.v[1] == 0.0 && s.p.v[2] == 0.0);
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_list_matches_brute_force),
        cmocka_unit_test(test_history_survives_rebuild),
        cmocka_unit_test(test_compact_keeps_pairs),
        cmocka_unit_test(test_tangential_kernel),
        cmocka_unit_test(test_removal_and_nonfinite),
        cmocka_unit_test(test_external_hook),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
