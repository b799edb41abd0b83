/*
 * One impact per wall type (walls.c): plane (tilted), inner cylinder, base plate, orifice rim,
 * lid, and the plug. Each wall uses its own law; e = 0.5 impacts rebound with e along the
 * wall normal within the impact tolerance 2e-3 (test_dem_impact.c: second order in dt at
 * t_c/50). The rim impact (e = 1, frictionless) reflects the velocity about the normal from
 * the centre to the rim point, exact for a rigid contact; the normal turns during the contact
 * by about pi delta_max / r (here delta_max = 1e-4 r), so TOL_RIM = 2e-3 on the direction and
 * 2e-4 on the speed (energy, elastic).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <cmocka.h>

#include "dem_fixture.h"

static const double D = 0.01, RHO = 2500.0, KN = 1e5, V0 = 0.5;
#define TOL 2e-3

/* One sphere at x with velocity v against wall w (law set here) until it has left. */
static void impact_k(hf_wall w, double kn, double e, double mu, const double x[3],
                     const double v[3], double vout[3], long *rim)
{
    hf_contact_law law = hf_contact_law_make(kn, 2.0 / 7.0 * kn, e, 1.0, mu);
    w.law = law;
    const double m = sphere_mass(D, RHO);
    const double tc = hf_contact_time(kn, m, law.zeta);
    hf_dem s;
    fixture_init(&s, 1, hf_contact_law_make(KN, 2.0 / 7.0 * KN, 0.9, 1.0, 0.0), tc / 50.0);
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_dem_add_particle(&s, x, v, NULL, D, RHO, NULL), HF_OK);
    assert_int_equal(hf_dem_add_wall(&s, &w, &diag), HF_OK);
    /* start 0.2 d away: 0.002 m at 0.5 m/s is 4 ms, the contact ~ 0.35 ms */
    assert_int_equal(hf_dem_run(&s, (long)(0.01 / s.dt), &diag), HF_OK);
    for (int k = 0; k < 3; k++)
        vout[k] = s.p.v[k];
    *rim = s.rim_contacts;
    hf_dem_free(&s);
    hf_diag_free(&diag);
}

static void impact(hf_wall w, double e, double mu, const double x[3], const double v[3],
                   double vout[3], long *rim)
{
    impact_k(w, KN, e, mu, x, v, vout, rim);
}

static void expect_rebound(const double n[3], const double vout[3], double e)
{
    /* v_in = -V0 n, expected v_out = e V0 n */
    for (int k = 0; k < 3; k++)
        assert_true(fabs(vout[k] - e * V0 * n[k]) < TOL * e * V0);
}

static void test_plane_tilted(void **st)
{
    (void)st;
    const double s3 = 1.0 / sqrt(3.0), n[3] = {s3, s3, s3}, p0[3] = {0.1, 0.2, 0.3};
    const double gap = 0.5 * D + 0.2 * D;
    const double x[3] = {p0[0] + gap * n[0], p0[1] + gap * n[1], p0[2] + gap * n[2]};
    const double v[3] = {-V0 * n[0], -V0 * n[1], -V0 * n[2]};
    double vo[3];
    long rim;
    impact(hf_wall_plane("tilted", p0, n), 0.5, 0.3, x, v, vo, &rim);
    printf("plane: v_out.n = %.6f (e V0 = %.6f)\n", hf_contact_dot3(vo, n), 0.5 * V0);
    expect_rebound(n, vo, 0.5);
}

static void test_cylinder(void **st)
{
    (void)st;
    /* radially outwards at 30 degrees around the axis through (1, 2) */
    const double R = 0.05, c = cos(M_PI / 6), s = sin(M_PI / 6);
    const double rho = R - 0.5 * D - 0.2 * D;
    const double x[3] = {1.0 + rho * c, 2.0 + rho * s, 0.3}, v[3] = {V0 * c, V0 * s, 0.0};
    double vo[3];
    long rim;
    impact(hf_wall_cylinder(1.0, 2.0, R, 0.0, 1.0), 0.5, 0.3, x, v, vo, &rim);
    const double n_in[3] = {-c, -s, 0.0};
    printf("cylinder: v_out = (%.6f %.6f %.6f)\n", vo[0], vo[1], vo[2]);
    expect_rebound(n_in, vo, 0.5);
}

static void test_base_plate(void **st)
{
    (void)st;
    const double R0 = 0.02;
    const double x[3] = {R0 + 0.6 * D, 0.0, 0.7 * D}, v[3] = {0, 0, -V0};
    double vo[3];
    long rim;
    impact(hf_wall_base(0.0, 0.0, 0.0, R0, 0), 0.5, 0.3, x, v, vo, &rim);
    const double up[3] = {0, 0, 1};
    printf("base plate: v_out = (%.6f %.6f %.6f), rim steps %ld\n", vo[0], vo[1], vo[2], rim);
    expect_rebound(up, vo, 0.5);
    assert_int_equal(rim, 0);
}

static void test_orifice_rim(void **st)
{
    (void)st;
    /* centre over the hole, 0.3 r inside the edge: the sphere meets the edge, not the plane */
    const double R0 = 0.02, r = 0.5 * D, a = 0.3 * r, b = sqrt(r * r - a * a);
    const double x[3] = {R0 - a, 0.0, b + 0.2 * D}, v[3] = {0, 0, -V0};
    double vo[3];
    long rim;
    /* k_n = 1e9 N/m: delta_max = V0 sqrt(m/k_n) = 5.7e-7 m = 1.1e-4 r */
    impact_k(hf_wall_base(0.0, 0.0, 0.0, R0, 0), 1e9, 1.0, 0.0, x, v, vo, &rim);
    /* normal from the centre to the rim point at first touch */
    const double n[3] = {a / r, 0.0, -b / r};
    const double vn = hf_contact_dot3(v, n);
    const double want[3] = {v[0] - 2 * vn * n[0], v[1] - 2 * vn * n[1], v[2] - 2 * vn * n[2]};
    printf("orifice rim: v_out = (%.6f %.6f %.6f), rigid reflection (%.6f %.6f %.6f), rim steps "
           "%ld\n",
           vo[0], vo[1], vo[2], want[0], want[1], want[2], rim);
    assert_true(rim > 0);
    const double sp = sqrt(hf_contact_dot3(vo, vo));
    assert_true(fabs(sp / V0 - 1.0) < 2e-4);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(vo[k] - want[k]) < 2e-3 * V0);
}

static void test_orifice_open_and_plug(void **st)
{
    (void)st;
    const double R0 = 0.02;
    const double x[3] = {0.2 * D, 0.1 * D, 0.7 * D}, v[3] = {0, 0, -V0};
    double vo[3];
    long rim;
    /* open: falls through untouched */
    impact(hf_wall_base(0.0, 0.0, 0.0, R0, 0), 0.5, 0.3, x, v, vo, &rim);
    assert_true(vo[0] == 0.0 && vo[1] == 0.0 && vo[2] == -V0);
    assert_int_equal(rim, 0);
    /* plugged: bounces like the plate */
    impact(hf_wall_base(0.0, 0.0, 0.0, R0, 1), 0.5, 0.3, x, v, vo, &rim);
    const double up[3] = {0, 0, 1};
    printf("plug: v_out = (%.6f %.6f %.6f)\n", vo[0], vo[1], vo[2]);
    expect_rebound(up, vo, 0.5);
}

static void test_lid(void **st)
{
    (void)st;
    const double H = 0.4;
    const double x[3] = {0.01, 0.02, H - 0.7 * D}, v[3] = {0, 0, V0};
    double vo[3];
    long rim;
    impact(hf_wall_lid(H), 0.5, 0.3, x, v, vo, &rim);
    const double down[3] = {0, 0, -1};
    printf("lid: v_out = (%.6f %.6f %.6f)\n", vo[0], vo[1], vo[2]);
    expect_rebound(down, vo, 0.5);
}

/* The same contact seen through the stateless wall function. */
static void test_wall_geometry(void **st)
{
    (void)st;
    double n[3], delta;
    int edge;
    hf_wall b = hf_wall_base(0.0, 0.0, 0.0, 0.02, 0);
    /* over the plate, 1 mm deep */
    const double x1[3] = {0.03, 0.0, 0.004};
    assert_int_equal(hf_wall_contact(&b, x1, 0.005, 0.0, n, &delta, &edge), 1);
    assert_true(fabs(delta - 0.001) < 1e-15 && n[2] == -1.0 && edge == 0);
    /* over the hole, 3 mm from the edge horizontally and 3 mm above: distance 4.243 mm */
    const double x2[3] = {0.017, 0.0, 0.003};
    assert_int_equal(hf_wall_contact(&b, x2, 0.005, 0.0, n, &delta, &edge), 1);
    assert_true(fabs(delta - (0.005 - sqrt(18e-6))) < 1e-15 && edge == 1);
    assert_true(fabs(n[0] - 1.0 / sqrt(2.0)) < 1e-12 && fabs(n[2] + 1.0 / sqrt(2.0)) < 1e-12);
    /* cylinder: 1 mm beyond */
    hf_wall c = hf_wall_cylinder(0.0, 0.0, 0.05, -1.0, 1.0);
    const double x3[3] = {0.0, 0.046, 0.0};
    assert_int_equal(hf_wall_contact(&c, x3, 0.005, 0.0, n, &delta, &edge), 1);
    assert_true(fabs(delta - 0.001) < 1e-15 && n[1] == 1.0);
}

/* The conical frustum (a conical hopper's bottom): half-angle 30 degrees from the vertical,
 * rim radius 0.02 m at z = 0, radius 0.08 m at the top. An impact along the surface's inward
 * normal, at 60 degrees around the axis, rebounds with e along it. */
static const double CT = M_PI / 6.0, CR0 = 0.02;
static hf_wall cone(void) { return hf_wall_cone(0.5, -0.2, CR0, 0.0, CR0 + 0.1 * tan(CT), 0.1); }

static void test_cone(void **st)
{
    (void)st;
    const double phi = M_PI / 3.0, c = cos(phi), sn = sin(phi), a = 0.05, gap = 0.5 * D + 0.2 * D;
    /* the surface point a along the slant from the rim, and the inward normal m there */
    const double rho_s = CR0 + a * sin(CT), z_s = a * cos(CT);
    const double m[3] = {-cos(CT) * c, -cos(CT) * sn, sin(CT)};
    const double x[3] = {0.5 + rho_s * c + gap * m[0], -0.2 + rho_s * sn + gap * m[1], z_s + gap * m[2]};
    const double v[3] = {-V0 * m[0], -V0 * m[1], -V0 * m[2]};
    double vo[3];
    long rim;
    impact(cone(), 0.5, 0.3, x, v, vo, &rim);
    printf("cone: v_out = (%.6f %.6f %.6f), rim steps %ld\n", vo[0], vo[1], vo[2], rim);
    expect_rebound(m, vo, 0.5);
    assert_int_equal(rim, 0);
}

/* Rising from under the rim, 0.3 r outside it (a sphere inside the cone meets its surface
 * before the rim): the rim reflects it about the normal to the rim point, as the base's rim
 * does (rigid, frictionless, elastic). */
static void test_cone_rim(void **st)
{
    (void)st;
    const double r = 0.5 * D, a = 0.3 * r, b = sqrt(r * r - a * a);
    const double x[3] = {0.5 + CR0 + a, -0.2, -(b + 0.2 * D)}, v[3] = {0, 0, V0};
    double vo[3];
    long rim;
    impact_k(cone(), 1e9, 1.0, 0.0, x, v, vo, &rim);
    const double n[3] = {-a / r, 0.0, b / r};
    const double vn = hf_contact_dot3(v, n);
    const double want[3] = {v[0] - 2 * vn * n[0], v[1] - 2 * vn * n[1], v[2] - 2 * vn * n[2]};
    printf("cone rim: v_out = (%.6f %.6f %.6f), rigid reflection (%.6f %.6f %.6f), rim steps %ld\n",
           vo[0], vo[1], vo[2], want[0], want[1], want[2], rim);
    assert_true(rim > 0);
    assert_true(fabs(sqrt(hf_contact_dot3(vo, vo)) / V0 - 1.0) < 2e-4);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(vo[k] - want[k]) < 2e-3 * V0);
}

/* The base without its plate (a conical hopper's plug): over the orifice while closed it
 * bounces the sphere, open it is not there, and beside the orifice never. */
static void test_plug_only(void **st)
{
    (void)st;
    hf_wall b = hf_wall_base(0.0, 0.0, 0.0, 0.02, 1);
    b.plate = 0;
    const double x[3] = {0.2 * D, 0.1 * D, 0.7 * D}, v[3] = {0, 0, -V0};
    double vo[3];
    long rim;
    impact(b, 0.5, 0.3, x, v, vo, &rim);
    const double up[3] = {0, 0, 1};
    expect_rebound(up, vo, 0.5);
    double n[3], delta;
    int edge;
    const double beside[3] = {0.03, 0.0, 0.004};
    assert_int_equal(hf_wall_contact(&b, beside, 0.005, 0.0, n, &delta, &edge), 0);
    b.plug = 0;
    assert_int_equal(hf_wall_contact(&b, x, 0.7 * D + 1e-3, 0.0, n, &delta, &edge), 0);
}

/* The cone through the stateless function: exact overlaps on the surface and at the rim, none
 * beyond the upper circle or far outside. */
static void test_cone_geometry(void **st)
{
    (void)st;
    hf_wall w = hf_wall_cone(0.0, 0.0, CR0, 0.0, CR0 + 0.1 * tan(CT), 0.1);
    double n[3], delta;
    int edge;
    /* 1 mm deep into the surface at a = 0.04 m, along +x */
    const double a = 0.04, r = 0.005, sd = r - 0.001;
    const double x1[3] = {CR0 + a * sin(CT) - sd * cos(CT), 0.0, a * cos(CT) + sd * sin(CT)};
    assert_int_equal(hf_wall_contact(&w, x1, r, 0.0, n, &delta, &edge), 1);
    assert_true(fabs(delta - 0.001) < 1e-15 && edge == 0);
    assert_true(fabs(n[0] - cos(CT)) < 1e-15 && fabs(n[1]) < 1e-15 && fabs(n[2] + sin(CT)) < 1e-15);
    /* below the rim, 3 mm in and 3 mm under: the rim at 4.243 mm */
    const double x2[3] = {0.0, CR0 - 0.003, -0.003};
    assert_int_equal(hf_wall_contact(&w, x2, r, 0.0, n, &delta, &edge), 1);
    assert_true(fabs(delta - (r - sqrt(18e-6))) < 1e-15 && edge == 1);
    assert_true(fabs(n[1] - 1.0 / sqrt(2.0)) < 1e-12 && fabs(n[2] - 1.0 / sqrt(2.0)) < 1e-12);
    /* beside the upper circle (the junction with a cylinder): not the cone's */
    const double x3[3] = {CR0 + 0.1 * tan(CT) - 0.003, 0.0, 0.1 + 0.002};
    assert_int_equal(hf_wall_contact(&w, x3, r, 0.0, n, &delta, &edge), 0);
    /* on the axis, well inside */
    const double x4[3] = {0.0, 0.0, 0.05};
    assert_int_equal(hf_wall_contact(&w, x4, r, 0.0, n, &delta, &edge), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_tilted),  cmocka_unit_test(test_cylinder),
        cmocka_unit_test(test_base_plate),    cmocka_unit_test(test_orifice_rim),
        cmocka_unit_test(test_orifice_open_and_plug), cmocka_unit_test(test_lid),
        cmocka_unit_test(test_wall_geometry),
        cmocka_unit_test(test_cone),          cmocka_unit_test(test_cone_rim),
        cmocka_unit_test(test_plug_only),     cmocka_unit_test(test_cone_geometry),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
