/* hypre (gas.pressure_solver = hypre, src/cfd/poisson_hypre.c) against our multigrid PCG
 * (src/cfd/poisson.c) on the same operator:
 *   - a 12 x 10 x 14 grid with an open top (Dirichlet face), walls elsewhere, a solid block
 *     (inactive cells) and a pocket sealed off by solid cells (a closed component: singular,
 *     zero mean): both solvers reach the tolerance, report the TRUE residual (checked here
 *     against |b - A x| computed independently), give x = 0 in solid cells and zero mean in
 *     the pocket, and the same solution within the tolerance;
 *   - a closed box (the settling case's operator, singular everywhere): the same;
 *   - the gas solver with each: a few steps of a box with an open top, a solid block and a
 *     changing voidage give the same pressure within the tolerance.
 * Tolerances are derived above each assertion. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "cfd/cfd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned lcg(unsigned *s) { return *s = *s * 1664525u + 1013904223u; }
static double urand(unsigned *s) { return (lcg(s) >> 8) / 16777216.0; }

enum { NX = 12, NY = 10, NZ = 14 };
#define NC ((size_t)NX * NY * NZ)
#define CI(i, j, k) ((size_t)(i) + (size_t)NX * ((size_t)(j) + (size_t)NY * (size_t)(k)))
#define FX(i, j, k) ((size_t)(i) + (size_t)(NX + 1) * ((size_t)(j) + (size_t)NY * (size_t)(k)))
#define FY(i, j, k) ((size_t)(i) + (size_t)NX * ((size_t)(j) + (size_t)(NY + 1) * (size_t)(k)))
#define FZ(i, j, k) ((size_t)(i) + (size_t)NX * ((size_t)(j) + (size_t)NY * (size_t)(k)))

typedef struct sys {
    double kx[(NX + 1) * NY * NZ], ky[NX * (NY + 1) * NZ], kz[NX * NY * (NZ + 1)];
    double b[NC];
    unsigned char solid[NC];
} sys;

/* Cell classes: 1 solid: a block in the middle and a shell (i = 1 or 8, j = 1 or 7, k = 1
 * or 5 bounding 2..7 x 2..6 x 2..4) around a pocket (cells 2..7 x 2..6 x 2..4) that the shell
 * seals off. Face coefficient h * (mean of two voidages in [0.3, 1]) / (1 + random drag
 * factor up to 20), as gas.c's c_f = eps / (1 + dt beta / rho_g); the open top 2 h c. */
static int cell_solid(int i, int j, int k, int closed)
{
    if (closed) return 0;
    int shell = i >= 1 && i <= 8 && j >= 1 && j <= 7 && k >= 1 && k <= 5 &&
                (i == 1 || i == 8 || j == 1 || j == 7 || k == 1 || k == 5);
    int block = i >= 9 && i <= 10 && j >= 3 && j <= 6 && k >= 7 && k <= 10;
    return shell || block;
}

static void make_sys(sys *s, int closed, unsigned seed)
{
    const double h = 1e-3;
    double e[NC];
    memset(s, 0, sizeof *s);
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++) {
                size_t c = CI(i, j, k);
                s->solid[c] = (unsigned char)cell_solid(i, j, k, closed);
                e[c] = (0.3 + 0.7 * urand(&seed)) / (1.0 + 20.0 * urand(&seed));
                s->b[c] = s->solid[c] ? 0.0 : urand(&seed) - 0.5 + (closed ? 0.0 : 0.3);
            }
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 1; i < NX; i++)
                if (!s->solid[CI(i - 1, j, k)] && !s->solid[CI(i, j, k)])
                    s->kx[FX(i, j, k)] = h * 0.5 * (e[CI(i - 1, j, k)] + e[CI(i, j, k)]);
    for (int k = 0; k < NZ; k++)
        for (int j = 1; j < NY; j++)
            for (int i = 0; i < NX; i++)
                if (!s->solid[CI(i, j - 1, k)] && !s->solid[CI(i, j, k)])
                    s->ky[FY(i, j, k)] = h * 0.5 * (e[CI(i, j - 1, k)] + e[CI(i, j, k)]);
    for (int k = 1; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++)
                if (!s->solid[CI(i, j, k - 1)] && !s->solid[CI(i, j, k)])
                    s->kz[FZ(i, j, k)] = h * 0.5 * (e[CI(i, j, k - 1)] + e[CI(i, j, k)]);
    if (!closed)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++)
                if (!s->solid[CI(i, j, NZ - 1)]) s->kz[FZ(i, j, NZ)] = 2.0 * h * e[CI(i, j, NZ - 1)];
}

typedef struct result {
    double x[NC];
    int iters;
    double rel, absr; /* as the solver reports them */
    double rel_check; /* |b~ - A x| / |b~| computed here (b~: b projected as the solver does) */
} result;

static void solve_with(const sys *s, hf_poisson_solver solver, double rtol, result *out)
{
    const int n[3] = {NX, NY, NZ};
    hf_poisson *ps = NULL;
    assert_int_equal(hf_poisson_init(&ps, n), HF_OK);
    assert_int_equal(hf_poisson_set_solver(ps, solver, NULL), HF_OK);
    assert_int_equal(hf_poisson_get_solver(ps), solver);
    assert_int_equal(hf_poisson_set_coeffs(ps, s->kx, s->ky, s->kz), HF_OK);
    assert_int_equal(hf_poisson_solve(ps, s->b, out->x, rtol, 0.0, 500, 0, &out->iters, &out->rel,
                                      &out->absr),
                     HF_OK);
    /* b~: b with the mean over each closed component removed */
    double bt[NC], y[NC], sum[NC], cnt[NC];
    for (size_t c = 0; c < NC; c++) sum[c] = cnt[c] = 0.0;
    for (size_t c = 0; c < NC; c++) {
        int id = hf_poisson_component(ps, c);
        if (id >= 0 && hf_poisson_component_closed(ps, id)) sum[id] += s->b[c], cnt[id] += 1.0;
    }
    for (size_t c = 0; c < NC; c++) {
        int id = hf_poisson_component(ps, c);
        bt[c] = id < 0 ? 0.0 : hf_poisson_component_closed(ps, id) ? s->b[c] - sum[id] / cnt[id] : s->b[c];
    }
    hf_poisson_apply(ps, out->x, y);
    double rr = 0.0, bb = 0.0;
    for (size_t c = 0; c < NC; c++) {
        if (s->solid[c]) { assert_true(out->x[c] == 0.0); continue; }
        rr += (bt[c] - y[c]) * (bt[c] - y[c]);
        bb += bt[c] * bt[c];
    }
    out->rel_check = sqrt(rr / bb);
    /* zero mean on each closed component */
    for (size_t c = 0; c < NC; c++) sum[c] = 0.0;
    for (size_t c = 0; c < NC; c++) {
        int id = hf_poisson_component(ps, c);
        if (id >= 0 && hf_poisson_component_closed(ps, id)) sum[id] += out->x[c];
    }
    double xmax = 0.0;
    for (size_t c = 0; c < NC; c++) xmax = fmax(xmax, fabs(out->x[c]));
    for (size_t c = 0; c < NC; c++) assert_true(fabs(sum[c]) <= 1e-12 * xmax * (double)NC);
    hf_poisson_free(ps);
}

static void compare(int closed)
{
    static sys s;
    static result mg, hy;
    const double rtol = 1e-8;
    make_sys(&s, closed, closed ? 7u : 3u);
    solve_with(&s, HF_POISSON_MULTIGRID, rtol, &mg);
    solve_with(&s, HF_POISSON_HYPRE, rtol, &hy);
    double d2 = 0.0, x2 = 0.0;
    for (size_t c = 0; c < NC; c++) {
        d2 += (hy.x[c] - mg.x[c]) * (hy.x[c] - mg.x[c]);
        x2 += mg.x[c] * mg.x[c];
    }
    const double dx = sqrt(d2 / x2);
    printf("%s: multigrid %d iterations, true relres %.3g (check %.3g); hypre PFMG %d, %.3g "
           "(check %.3g); |x_hypre - x_mg| / |x_mg| = %.3g\n",
           closed ? "closed box" : "open top, solid block, sealed pocket", mg.iters, mg.rel,
           mg.rel_check, hy.iters, hy.rel, hy.rel_check, dx);
    /* The reported residual is the true one: it equals the one computed here to round-off
     * (|b| ~ 20, the sums of 1700 terms: relative 1e-6 of a residual 1e-8 |b|). */
    assert_true(fabs(mg.rel - mg.rel_check) <= 1e-6 * mg.rel_check + 1e-15);
    assert_true(fabs(hy.rel - hy.rel_check) <= 1e-6 * hy.rel_check + 1e-15);
    /* Both stop on the recursive residual at rtol; the true one differs from it by round-off
     * growth over the iterations, far below 1e-3 rtol for 10-30 iterations. */
    assert_true(mg.rel <= rtol * (1 + 1e-3));
    assert_true(hy.rel <= rtol * (1 + 1e-3));
    assert_true(mg.absr > 0.0 && hy.absr > 0.0);
    /* The same solution within the tolerance: A (x_h - x_m) = r_m - r_h, so |x_h - x_m| <=
     * |A^-1| 2 rtol |b| = 2 rtol cond(A) |x| at worst. cond(A) of this operator is at most
     * about (drag factor 21) x (voidage 3.3) x (grid 4 (NZ/pi)^2 ~ 80) ~ 6e3: the assertion
     * allows 2e4 rtol; the solvers reach far less (printed above: below rtol). */
    assert_true(dx <= 2e4 * rtol);
}

static void test_open_solid_pocket(void **state)
{
    (void)state;
    compare(0);
}

static void test_closed_box(void **state)
{
    (void)state;
    compare(1);
}

/* Bad settings are refused. */
static void test_bad_settings(void **state)
{
    (void)state;
    const int n[3] = {4, 4, 4};
    hf_poisson *ps = NULL;
    assert_int_equal(hf_poisson_init(&ps, n), HF_OK);
    assert_int_equal(hf_poisson_set_solver(ps, (hf_poisson_solver)7, NULL), HF_EINVAL);
    hf_poisson_hypre_opts o;
    hf_poisson_hypre_default(&o);
    o.relax_type = 9;
    assert_int_equal(hf_poisson_set_solver(ps, HF_POISSON_HYPRE, &o), HF_EINVAL);
    assert_int_equal(hf_poisson_get_solver(ps), HF_POISSON_MULTIGRID);
    hf_poisson_hypre_default(&o);
    o.precond = 1; /* SMG */
    assert_int_equal(hf_poisson_set_solver(ps, HF_POISSON_HYPRE, &o), HF_OK);
    hf_poisson_free(ps);
    hf_gas_params p;
    hf_gas_params_default(&p);
    p.pressure_solver = 5;
    hf_cfd_grid g;
    assert_int_equal(hf_cfd_grid_init(&g, n, (double[3]){0, 0, 0}, 1.0, NULL, NULL, NULL), HF_OK);
    hf_gas *gas = NULL;
    assert_int_equal(hf_gas_init(&gas, &g, &p), HF_EINVAL);
    hf_cfd_grid_free(&g);
}

/* The gas with each solver: a 10 x 8 x 12 box, open top, a solid block, a voidage that
 * changes every step. After 4 steps the pressures differ by the solves' errors: each p'
 * carries a relative error up to about cond * rtol (above), so |dp| / |p'| stays below
 * 2e4 rtol summed over 4 steps; the hydrostatic part of p is common and excluded by comparing
 * p - p_0. */
static int block(const double a[3], const double b[3], void *ctx)
{
    (void)ctx;
    double c[3] = {0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
    return c[0] > 0.3 && c[0] < 0.6 && c[1] > 0.2 && c[1] < 0.5 && c[2] > 0.3 && c[2] < 0.6;
}

static void run_gas(int solver, double *p_out)
{
    const int n[3] = {10, 8, 12};
    const double h = 0.1, lo[3] = {0, 0, 0};
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 0}};
    hf_cfd_grid g;
    assert_int_equal(hf_cfd_grid_init(&g, n, lo, h, bc, block, NULL), HF_OK);
    hf_gas_params p;
    hf_gas_params_default(&p);
    p.pressure_solver = solver;
    p.rtol = 1e-10;
    hf_gas *gas = NULL;
    assert_int_equal(hf_gas_init(&gas, &g, &p), HF_OK);
    double *p0 = malloc(g.n_cells * sizeof *p0), *eps = malloc(g.n_cells * sizeof *eps);
    hf_gas_copy_pressure(gas, p0);
    const double dt = 1e-3;
    for (int s = 1; s <= 4; s++) {
        for (int k = 0; k < n[2]; k++)
            for (int j = 0; j < n[1]; j++)
                for (int i = 0; i < n[0]; i++)
                    eps[hf_cfd_cell_index(&g, i, j, k)] =
                        0.7 + 0.2 * sin(0.7 * i + 0.3 * s) * cos(0.5 * j - 0.2 * k + 0.1 * s);
        assert_int_equal(hf_gas_set_voidage(gas, eps, NULL), HF_OK);
        assert_int_equal(hf_gas_step(gas, dt), HF_OK);
        assert_true(hf_gas_get_stats(gas)->residual <= 1e-10 * (1 + 1e-3));
    }
    hf_gas_copy_pressure(gas, p_out);
    for (size_t c = 0; c < g.n_cells; c++) p_out[c] -= p0[c];
    free(p0);
    free(eps);
    hf_gas_free(gas);
    hf_cfd_grid_free(&g);
}

static void test_gas_same_pressure(void **state)
{
    (void)state;
    const size_t N = 10 * 8 * 12;
    double *pm = malloc(N * sizeof *pm), *ph = malloc(N * sizeof *ph);
    run_gas(HF_POISSON_MULTIGRID, pm);
    run_gas(HF_POISSON_HYPRE, ph);
    double d2 = 0.0, p2 = 0.0;
    for (size_t c = 0; c < N; c++) d2 += (ph[c] - pm[c]) * (ph[c] - pm[c]), p2 += pm[c] * pm[c];
    printf("gas, 4 steps at rtol 1e-10: |p_hypre - p_mg| / |p - p_0| = %.3g\n", sqrt(d2 / p2));
    assert_true(p2 > 0.0);
    assert_true(sqrt(d2 / p2) <= 4 * 2e4 * 1e-10);
    free(pm);
    free(ph);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_open_solid_pocket),
        cmocka_unit_test(test_closed_box),
        cmocka_unit_test(test_bad_settings),
        cmocka_unit_test(test_gas_same_pressure),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
