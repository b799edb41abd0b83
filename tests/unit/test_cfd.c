/* The gas solver (src/cfd) on its own grid, against analysis:
 *   - square-duct Poiseuille flow (body-force driven, eps = 1): the steady profile against the
 *     series solution, the error falling at second order under refinement;
 *   - Darcy flow through a porous region with a linear drag coefficient: the pressure drop
 *     against beta L u'/eps;
 *   - gas-volume balance with a voidage that changes in time: change of sum(eps V) plus the
 *     time integral of the net boundary flux vanishes to the bound the solver residual gives;
 *   - the pressure solver: residual reached, multigrid iteration count against grid size
 *     (and Jacobi-PCG for comparison);
 *   - a closed box with a solid block: no velocity at solid vertices, no flux into solid cells,
 *     every fluid cell divergence-free to the solver bound;
 *   - point probes: exact for fields the trilinear interpolant represents exactly;
 *   - checkpoint: N + M steps equal N steps, save, load into a fresh gas, M steps, bit for
 *     bit; another grid is refused.
 * Each tolerance is derived in the comment above its assertion. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "cfd/cfd.h"
#include "io/checkpoint.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static hf_gas *make_gas(hf_cfd_grid *grid, const int n[3], const double lo[3], double h,
                        const hf_cfd_bc bc[6], hf_cfd_solid_fn solid, void *ctx,
                        const hf_gas_params *par)
{
    assert_int_equal(hf_cfd_grid_init(grid, n, lo, h, bc, solid, ctx), HF_OK);
    hf_gas *g = NULL;
    assert_int_equal(hf_gas_init(&g, grid, par), HF_OK);
    return g;
}

/* ---------------------------------------------------------------------------------------- */
/* (1) Square duct -a < x, y < a, flow along z driven by rho g_z, eps = 1. Series solution
 * (White, Viscous Fluid Flow, Eq. 3-48):
 *   u(x,y) = 16 a^2 G / (eta pi^3) sum_{n odd} (-1)^((n-1)/2) n^-3
 *            [1 - cosh(n pi y / 2a) / cosh(n pi / 2)] cos(n pi x / 2a),   G = rho g_z.
 * We solve the quarter 0 < x, y < a with slip (symmetry) faces at x = 0 and y = 0, walls at
 * x = a and y = a, and open faces at both z ends (equal pressure: fully developed flow). */
static double duct_exact(double x, double y, double a, double G, double eta)
{
    double s = 0.0;
    for (int n = 1; n < 200; n += 2) {
        double c = n * M_PI / (2 * a);
        double term = (((n - 1) / 2) % 2 ? -1.0 : 1.0) / ((double)n * n * n) *
                      (1.0 - cosh(c * y) / cosh(n * M_PI / 2)) * cos(c * x);
        s += term;
        if (n > 9 && fabs(term) < 1e-18) break;
    }
    return 16.0 * a * a * G / (eta * M_PI * M_PI * M_PI) * s;
}

typedef struct duct_result {
    double err_l2, err_max, umax, steady; /* relative errors, peak speed, |du/dt|/lambda1/umax */
} duct_result;

static duct_result run_duct(int N)
{
    const double a = 1.0, rho = 1.0, eta = 1.0, gz = 1.0, h = a / N;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.rho = rho;
    par.eta = eta;
    par.gravity[0] = par.gravity[1] = 0.0;
    par.gravity[2] = gz;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}};
    int n[3] = {N, N, 1};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    /* Start from the series solution sampled at the vertices: the run then only relaxes the
     * O(h^2) difference to the discrete steady state; that the remainder is negligible is
     * checked below from |du/dt|, not assumed. */
    size_t nv = grid.n_vertices;
    double *u = calloc(3 * nv, sizeof *u);
    for (int k = 0; k <= 1; k++)
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++)
                u[3 * hf_cfd_vertex_index(&grid, i, j, k) + 2] = duct_exact(i * h, j * h, a, rho * gz, eta);
    assert_int_equal(hf_gas_set_velocity(g, u), HF_OK);
    /* Slowest decay rate of the duct, lambda1 = nu (pi/2a)^2 * 2. Heun is stable for
     * dt lambda <= 2; the viscous operator on this grid (one cell in z between open faces,
     * the grad-div part doubling the z-z term) has lambda <= (8 + 2*4) nu / h^2, so
     * dt = 0.1 h^2 / nu (dt lambda <= 1.6). */
    const double nu = eta / rho, lambda1 = 2 * nu * pow(M_PI / (2 * a), 2);
    const double dt = 0.1 * h * h / nu;
    const int steps = (int)ceil(6.0 / lambda1 / dt);
    for (int s = 0; s < steps; s++) assert_int_equal(hf_gas_step(g, dt), HF_OK);
    double *u2 = calloc(3 * nv, sizeof *u2);
    hf_gas_copy_velocity(g, u);
    assert_int_equal(hf_gas_step(g, dt), HF_OK);
    hf_gas_copy_velocity(g, u2);
    duct_result r = {0, 0, 0, 0};
    double umax = duct_exact(0, 0, a, rho * gz, eta), s2 = 0.0, dmax = 0.0;
    int cnt = 0;
    for (int j = 0; j <= N; j++)
        for (int i = 0; i <= N; i++) {
            size_t v = hf_cfd_vertex_index(&grid, i, j, 0);
            double e = u2[3 * v + 2] - duct_exact(i * h, j * h, a, rho * gz, eta);
            s2 += e * e;
            cnt++;
            if (fabs(e) > r.err_max) r.err_max = fabs(e);
            double du = fabs(u2[3 * v + 2] - u[3 * v + 2]) / dt;
            if (du > dmax) dmax = du;
            /* the cross-flow components stay zero */
            assert_true(fabs(u2[3 * v + 0]) < 1e-12 * umax && fabs(u2[3 * v + 1]) < 1e-12 * umax);
        }
    r.err_l2 = sqrt(s2 / cnt) / umax;
    r.err_max /= umax;
    r.umax = umax;
    r.steady = dmax / lambda1 / umax;
    free(u);
    free(u2);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
    return r;
}

static void test_duct_poiseuille(void **state)
{
    (void)state;
    int Ns[3] = {4, 8, 16};
    duct_result r[3];
    for (int q = 0; q < 3; q++) {
        r[q] = run_duct(Ns[q]);
        printf("duct N=%2d (quarter cells per half-width): rel L2 err %.3e  max err %.3e  "
               "remaining transient %.1e\n", Ns[q], r[q].err_l2, r[q].err_max, r[q].steady);
        /* The remaining transient (|du/dt| / lambda1, an upper bound on the distance to the
         * discrete steady state for a decaying linear system) must be below 1 % of the error,
         * so that the error measured is the steady one. */
        assert_true(r[q].steady < 0.01 * r[q].err_max);
    }
    for (int q = 0; q < 2; q++) {
        double o2 = log(r[q].err_l2 / r[q + 1].err_l2) / log(2.0);
        double om = log(r[q].err_max / r[q + 1].err_max) / log(2.0);
        printf("duct observed order %d->%d: L2 %.3f  max %.3f\n", Ns[q], Ns[q + 1], o2, om);
        /* second-order scheme (3-point second differences, walls on vertices): the observed
         * order between successive grids lies within 0.15 of 2 once asymptotic. */
        assert_true(fabs(o2 - 2.0) < 0.15);
        assert_true(fabs(om - 2.0) < 0.15);
    }
}

/* ---------------------------------------------------------------------------------------- */
/* (2) Darcy flow along z through a porous region with linear drag f_g = beta u' in a channel
 * with slip side faces, pressure p_in at z = 0 and 0 at z = 1. Steady, uniform u': every
 * inertial and viscous term vanishes and eps dp/dz = -beta u', so the pressure drop across
 * the region of length L is Delta p = beta L u'/eps and u' = eps p_in / (beta L). Discretely
 * the drag acts on the vertices of the region; with its ends half-way between vertices the
 * discrete length is L exactly, so the analytic value holds to the solver tolerance. */
static void darcy_case(double eps_out, double beta0, double *rel_err_u, double *rel_err_dp)
{
    const int nz = 16;
    const double h = 1.0 / nz, pin = 100.0, eps_bed = 0.4;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.gravity[2] = 0.0;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_OPEN, pin}, {HF_CFD_BC_OPEN, 0}};
    int n[3] = {2, 2, nz};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    const int k1 = 4, k2 = 12; /* vertices k1..k2 carry the drag: region [3.5h, 12.5h] */
    const double L = (k2 - k1 + 1) * h;
    double *beta = calloc(grid.n_vertices, sizeof *beta);
    double *eps = calloc(grid.n_cells, sizeof *eps);
    for (int k = 0; k <= nz; k++)
        for (int j = 0; j <= 2; j++)
            for (int i = 0; i <= 2; i++)
                beta[hf_cfd_vertex_index(&grid, i, j, k)] = (k >= k1 && k <= k2) ? beta0 : 0.0;
    /* the bed's cells: those whose 8 vertices all lie in the region (cells k1..k2-1) */
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i < 2; i++)
                eps[hf_cfd_cell_index(&grid, i, j, k)] = (k >= k1 - 1 && k <= k2) ? eps_bed : eps_out;
    assert_int_equal(hf_gas_set_forces(g, NULL, beta), HF_OK);
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    /* dt beta/rho = 83 (beta = 1e5) or 8e4 (1e8): the drag is stiff, integrated implicitly */
    for (int s = 0; s < 400; s++) assert_int_equal(hf_gas_step(g, 1e-3), HF_OK);
    double u[3];
    hf_gas_vertex_velocity(g, 1, 1, nz / 2, u);
    /* with eps_out = eps_bed the drag vertices all see eps_bed; otherwise the vertices at the
     * region's ends see a mean of the two voidages: eps_v per vertex enters as beta_k/eps_k */
    double sum = 0.0;
    for (int k = k1; k <= k2; k++) {
        double e = 0.0;
        for (int c = 0; c < 2; c++) e += 0.5 * eps[hf_cfd_cell_index(&grid, 0, 0, k - 1 + c)];
        sum += beta0 * h / e;
    }
    double u_exact = pin / sum;
    *rel_err_u = fabs(u[2] - u_exact) / u_exact;
    /* pressure drop across the bed: cells k1-1 (first bed cell) to k2 (last); the drag on
     * vertices k1+... between them. Compare with the whole drop, which is exact. */
    double p_first = hf_gas_cell_pressure(g, 0, 0, 0), p_last = hf_gas_cell_pressure(g, 0, 0, nz - 1);
    double dp = p_first - p_last;
    double dp_exact = sum * u[2];
    *rel_err_dp = fabs(dp - dp_exact) / dp_exact;
    printf("darcy beta=%.0e eps_out=%.2f: u' = %.9e (exact %.9e, L = %.4f, beta L u'/eps = %.6f Pa), "
           "rel err u' %.2e, rel err dp %.2e\n",
           beta0, eps_out, u[2], u_exact, L, beta0 * L * u[2] / eps_bed, *rel_err_u, *rel_err_dp);
    double fl[6];
    hf_gas_boundary_flux(g, fl);
    /* inflow through z- equals outflow through z+ and u' A */
    assert_true(fabs(fl[4] + fl[5]) < 1e-12 * fabs(fl[5]));
    assert_true(fabs(fl[5] - u[2] * 4 * h * h) < 1e-6 * fabs(fl[5]));
    free(beta);
    free(eps);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

static void test_darcy(void **state)
{
    (void)state;
    double eu, ep;
    /* uniform voidage: exact to the solver tolerance (1e-8) amplified by the conditioning of
     * the incremental iteration; we ask 1e-6. */
    darcy_case(0.4, 1e5, &eu, &ep);
    assert_true(eu < 1e-6);
    assert_true(ep < 1e-6);
    darcy_case(0.4, 1e8, &eu, &ep);
    assert_true(eu < 1e-6);
    assert_true(ep < 1e-6);
    /* voidage 1 outside the bed: the inertial term adds rho u'^2 (1/eps_bed - 1) ~ 2e-6 Pa and
     * the viscous normal stress 4 eta u'/(eps h) ~ 2e-6 Pa at the bed ends, both below 1e-7 of
     * the 100 Pa drop. */
    darcy_case(1.0, 1e5, &eu, &ep);
    assert_true(eu < 1e-6);
    assert_true(ep < 1e-6);
}

/* ---------------------------------------------------------------------------------------- */
/* (2c) Inflow faces: (a) the Darcy column driven by a fixed superficial velocity U through the
 * bottom (slip sides, open top): u' = U at every vertex and the pressure drop is the sum of
 * beta h U / eps_v over the drag vertices, with no iteration on a pressure; (b) a column with
 * no-slip side walls and a voidage blob that breathes: the flux through the inflow face is
 * U A in every step to round-off (the pressure correction does not touch it), and the outflow
 * through the open top is U A minus the change of the gas volume, to the solver bound;
 * (c) an inflow with no open face is refused (the pressure equation would have no solution). */
static void test_inflow(void **state)
{
    (void)state;
    const int nz = 16;
    const double h = 1.0 / nz, U = 0.01, eps_bed = 0.4, beta0 = 1e5;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.gravity[2] = 0.0;
    hf_cfd_bc bc[6];
    memset(bc, 0, sizeof bc);
    for (int f = 0; f < 4; f++) bc[f].type = HF_CFD_BC_SLIP;
    bc[4].type = HF_CFD_BC_INFLOW;
    bc[4].p = U;
    bc[5].type = HF_CFD_BC_OPEN;
    int n[3] = {2, 2, nz};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    const int k1 = 4, k2 = 12;
    double *beta = calloc(grid.n_vertices, sizeof *beta);
    double *eps = calloc(grid.n_cells, sizeof *eps);
    for (int k = 0; k <= nz; k++)
        for (int j = 0; j <= 2; j++)
            for (int i = 0; i <= 2; i++)
                beta[hf_cfd_vertex_index(&grid, i, j, k)] = (k >= k1 && k <= k2) ? beta0 : 0.0;
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i < 2; i++)
                eps[hf_cfd_cell_index(&grid, i, j, k)] = (k >= k1 - 1 && k <= k2) ? eps_bed : 1.0;
    assert_int_equal(hf_gas_set_forces(g, NULL, beta), HF_OK);
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    for (int s = 0; s < 400; s++) assert_int_equal(hf_gas_step(g, 1e-3), HF_OK);
    double umax = 0.0;
    for (int k = 0; k <= nz; k++) {
        double u[3];
        hf_gas_vertex_velocity(g, 1, 1, k, u);
        umax = fmax(umax, fabs(u[2] / U - 1.0));
    }
    double sum = 0.0;
    for (int k = k1; k <= k2; k++) {
        double e = 0.0;
        for (int c = 0; c < 2; c++) e += 0.5 * eps[hf_cfd_cell_index(&grid, 0, 0, k - 1 + c)];
        sum += beta0 * h / e;
    }
    const double dp = hf_gas_cell_pressure(g, 0, 0, 0) - hf_gas_cell_pressure(g, 0, 0, nz - 1);
    double fl[6];
    hf_gas_boundary_flux(g, fl);
    const double A = 4 * h * h;
    printf("inflow darcy: max |u'/U - 1| = %.2e, dp = %.9g Pa (exact %.9g, rel %.2e), "
           "flux in %.3e out %.3e (U A = %.3e)\n",
           umax, dp, sum * U, fabs(dp / (sum * U) - 1.0), -fl[4], fl[5], U * A);
    /* the inertial and viscous terms at the bed ends are below 1e-7 of the drop (test_darcy) */
    assert_true(umax < 1e-9);
    assert_true(fabs(dp / (sum * U) - 1.0) < 1e-6);
    assert_true(fabs(-fl[4] / (U * A) - 1.0) < 1e-14);
    assert_true(fabs(fl[5] / (U * A) - 1.0) < 1e-9);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
    free(beta);
    free(eps);

    /* (b) no-slip sides, breathing blob */
    const int m = 6;
    int n2[3] = {m, m, 12};
    for (int f = 0; f < 4; f++) bc[f].type = HF_CFD_BC_WALL;
    par.gravity[2] = -9.81;
    g = make_gas(&grid, n2, lo, h, bc, NULL, NULL, &par);
    eps = malloc(grid.n_cells * sizeof *eps);
    const double A2 = m * m * h * h, V = h * h * h, dt = 2e-3;
    double vol0 = 0.0, flux_int = 0.0, worst_in = 0.0, flux_scale = 0.0, worst_bal = 0.0;
    for (int s = 0; s <= 60; s++) {
        double vol = 0.0;
        for (int k = 0; k < n2[2]; k++)
            for (int j = 0; j < m; j++)
                for (int i = 0; i < m; i++) {
                    const double x = (i + 0.5) * h - 0.5 * m * h, y = (j + 0.5) * h - 0.5 * m * h;
                    const double z = (k + 0.5) * h - 6 * h;
                    const double r2 = (x * x + y * y + z * z) / (4 * h * h);
                    const double e = 1.0 - 0.4 * exp(-r2) * (1.0 + 0.5 * sin(0.3 * s)) / 1.5;
                    eps[hf_cfd_cell_index(&grid, i, j, k)] = e;
                    vol += e * V;
                }
        /* the voidage set before the first step is the initial one */
        if (s <= 1) vol0 = vol;
        assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
        if (s == 0) continue;
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
        hf_gas_boundary_flux(g, fl);
        worst_in = fmax(worst_in, fabs(-fl[4] / (U * A2) - 1.0));
        flux_int += dt * (fl[4] + fl[5] + fl[0] + fl[1] + fl[2] + fl[3]);
        flux_scale += dt * fabs(fl[5]);
        /* gas volume now (the voidage of this step) plus what left equals the start */
        const double imbalance = vol - vol0 + flux_int;
        worst_bal = fmax(worst_bal, fabs(imbalance) / flux_scale);
        assert_true(fabs(imbalance) < 1e-8 * flux_scale);
        assert_true(fl[0] == 0.0 && fl[1] == 0.0 && fl[2] == 0.0 && fl[3] == 0.0);
    }
    printf("inflow with walls: flux in / (U A) - 1 worst %.2e over 60 steps; gas volume "
           "imbalance worst %.2e of the outflow integral\n", worst_in, worst_bal);
    assert_true(worst_in < 1e-13);
    /* a new inflow velocity acts from the next step */
    assert_int_equal(hf_gas_set_inflow(g, HF_CFD_FACE_ZLO, 2.0 * U), HF_OK);
    assert_int_equal(hf_gas_step(g, dt), HF_OK);
    hf_gas_boundary_flux(g, fl);
    assert_true(fabs(-fl[4] / (2.0 * U * A2) - 1.0) < 1e-13);
    assert_int_equal(hf_gas_set_inflow(g, HF_CFD_FACE_ZHI, U), HF_EINVAL);
    free(eps);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);

    /* (b2) no-slip sides and a stiff porous region (dt beta/rho = 5): a steady state, whose
     * pressure drop does not move (with the inflow's value on the vertices it shares with the
     * walls it drifted by the same amount every step, 2 % in 1000 steps; now it settles, by
     * 6e-5 from step 2000 to 3000 and less after, a slow viscous mode) */
    {
        const int nz3 = 20;
        const double h3 = 1.6e-3, U3 = 0.8, b3 = 2e4;
        hf_gas_params p3;
        hf_gas_params_default(&p3);
        bc[5].type = HF_CFD_BC_OPEN;
        bc[5].p = 0.0;
        bc[4].p = U3;
        int n3[3] = {3, 3, nz3};
        g = make_gas(&grid, n3, lo, h3, bc, NULL, NULL, &p3);
        double *be = calloc(grid.n_vertices, sizeof *be), *ep = calloc(grid.n_cells, sizeof *ep);
        for (int k = 0; k <= nz3; k++)
            for (int j = 0; j <= 3; j++)
                for (int i = 0; i <= 3; i++)
                    be[hf_cfd_vertex_index(&grid, i, j, k)] = (k >= 5 && k <= 10) ? b3 : 0.0;
        for (int k = 0; k < nz3; k++)
            for (int j = 0; j < 3; j++)
                for (int i = 0; i < 3; i++)
                    ep[hf_cfd_cell_index(&grid, i, j, k)] = (k >= 4 && k <= 10) ? 0.45 : 1.0;
        assert_int_equal(hf_gas_set_forces(g, NULL, be), HF_OK);
        assert_int_equal(hf_gas_set_voidage(g, ep, NULL), HF_OK);
        double dp3[2] = {0.0, 0.0};
        for (int st = 1; st <= 3000; st++) {
            assert_int_equal(hf_gas_step(g, 5.0 * p3.rho / b3), HF_OK);
            if (st == 2000 || st == 3000)
                dp3[st / 1000 - 2] = hf_gas_cell_pressure(g, 1, 1, 1) -
                                     hf_gas_cell_pressure(g, 1, 1, nz3 - 1);
        }
        hf_gas_boundary_flux(g, fl);
        printf("inflow, no-slip walls, stiff bed: dp %.9g -> %.9g Pa over 1000 steps, flux in / "
               "(U A) - 1 = %.1e\n", dp3[0], dp3[1], -fl[4] / (U3 * 9 * h3 * h3) - 1.0);
        assert_true(fabs(dp3[1] / dp3[0] - 1.0) < 2e-4);
        assert_true(fabs(-fl[4] / (U3 * 9 * h3 * h3) - 1.0) < 1e-13);
        free(be);
        free(ep);
        hf_gas_free(g);
        hf_cfd_grid_free(&grid);
    }

    /* (c) no open face */
    bc[5].type = HF_CFD_BC_WALL;
    assert_int_equal(hf_cfd_grid_init(&grid, n, lo, h, bc, NULL, NULL), HF_EINVAL);
}

/* ---------------------------------------------------------------------------------------- */
/* (2b) The inertial terms of Eq. (40): steady inviscid flow of superficial velocity U along a
 * channel whose voidage varies, eps(z) = 1 - 0.5 sin^2(pi z), open ends at p = 0. Continuity
 * keeps u' = U; Eq. (40) reduces to U d/dz(U/eps) = -(eps/rho) dp/dz, i.e. Bernoulli for the
 * interstitial velocity, p = (rho U^2 / 2)(1 - 1/eps^2). The discrete integral of the momentum
 * balance over the channel vanishes only to O(h^2), so U drifts at O(h^2) as well; both errors
 * are second order, and the observed order of the pressure error is asserted. */
static double bernoulli_case(int nz)
{
    const double h = 1.0 / nz, U = 1.0;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.rho = 1.0;
    par.eta = 0.0;
    par.gravity[2] = 0.0;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}};
    int n[3] = {2, 2, nz};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps), *u = calloc(3 * grid.n_vertices, sizeof *u);
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i < 2; i++) {
                double z = (k + 0.5) * h;
                eps[hf_cfd_cell_index(&grid, i, j, k)] = 1.0 - 0.5 * pow(sin(M_PI * z), 2);
            }
    for (size_t v = 0; v < grid.n_vertices; v++) u[3 * v + 2] = U;
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    assert_int_equal(hf_gas_set_velocity(g, u), HF_OK);
    /* interstitial speed up to 2 U: dt = 0.1 h / U is CFL 0.2 */
    const double dt = 0.1 * h / U;
    const int steps = (int)lround(0.5 / dt);
    for (int s = 0; s < steps; s++) assert_int_equal(hf_gas_step(g, dt), HF_OK);
    double uc[3];
    hf_gas_vertex_velocity(g, 1, 1, nz / 2, uc);
    double err = 0.0;
    for (int k = 0; k < nz; k++) {
        double z = (k + 0.5) * h, e = 1.0 - 0.5 * pow(sin(M_PI * z), 2);
        double pe = 0.5 * par.rho * uc[2] * uc[2] * (1.0 - 1.0 / (e * e));
        double d = fabs(hf_gas_cell_pressure(g, 0, 0, k) - pe);
        if (d > err) err = d;
    }
    err /= 0.5 * par.rho * U * U * 3.0; /* relative to the largest Bernoulli drop */
    printf("bernoulli nz=%d: U(t=0.5) = %.6f, max rel pressure error %.3e\n", nz, uc[2], err);
    assert_true(fabs(uc[2] - U) < 0.05);
    free(eps);
    free(u);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
    return err;
}

static void test_bernoulli(void **state)
{
    (void)state;
    double e[3] = {bernoulli_case(16), bernoulli_case(32), bernoulli_case(64)};
    for (int q = 0; q < 2; q++) {
        double o = log(e[q] / e[q + 1]) / log(2.0);
        printf("bernoulli observed order %d->%d: %.3f\n", 16 << q, 32 << q, o);
        assert_true(fabs(o - 2.0) < 0.2);
    }
}

/* ---------------------------------------------------------------------------------------- */
/* (3) Gas-volume balance. A box with walls and an open top; the voidage oscillates in a
 * Gaussian blob with a cell-scale checkerboard modulation (the high-wavenumber content a
 * particle voidage has). Per step the solver satisfies A p' = b - r, so the continuity error
 * of cell c is (dt/rho) r_c / V (in 1/s) and the error of the gas volume over the step is
 * dt (dt/rho) sum_c r_c, bounded by dt (dt/rho) sqrt(N) |r|_2 (Cauchy-Schwarz). */
static double blob_eps(double x, double y, double z, int i, int j, int k, double t)
{
    double r2 = (x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5) + (z - 0.4) * (z - 0.4);
    double chk = ((i + j + k) & 1) ? 1.3 : 0.7;
    return 0.7 + 0.2 * sin(2 * M_PI * t / 0.05) * exp(-r2 / 0.04) * chk;
}

static void test_mass_conservation(void **state)
{
    (void)state;
    const int N = 12;
    const double h = 1.0 / N, V = h * h * h, dt = 1e-3;
    hf_gas_params par;
    hf_gas_params_default(&par);
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 1e5}};
    int n[3] = {N, N, N};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps);
    double vol0 = 0.0, flux_int = 0.0, bound = 0.0, vol = 0.0, worst_div = 0.0, amp = 0.0;
    for (int s = 0; s <= 140; s++) {
        double t = s * dt;
        vol = 0.0;
        for (int k = 0; k < N; k++)
            for (int j = 0; j < N; j++)
                for (int i = 0; i < N; i++) {
                    double e = blob_eps((i + .5) * h, (j + .5) * h, (k + .5) * h, i, j, k, t);
                    eps[hf_cfd_cell_index(&grid, i, j, k)] = e;
                    vol += e * V;
                }
        if (s == 0) {
            vol0 = vol;
            /* initial voidage: set it and take no step */
            assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
            assert_int_equal(hf_gas_step(g, dt), HF_OK); /* eps unchanged: s = 0 */
            flux_int += dt * hf_gas_boundary_flux(g, NULL);
            const hf_gas_stats *st = hf_gas_get_stats(g);
            bound += dt * (dt / par.rho) * sqrt((double)grid.n_cells) * st->residual_abs;
            continue;
        }
        assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
        double f6[6];
        double net = hf_gas_boundary_flux(g, f6);
        flux_int += dt * net;
        if (fabs(net) > amp) amp = fabs(net);
        const hf_gas_stats *st = hf_gas_get_stats(g);
        bound += dt * (dt / par.rho) * sqrt((double)grid.n_cells) * st->residual_abs;
        /* cellwise: |div F / V + deps/dt| <= (dt/rho) |r|_inf / V <= (dt/rho) |r|_2 / V */
        double cell_bound = (dt / par.rho) * st->residual_abs / V;
        if (st->div_max / (cell_bound + 1e-300) > worst_div) worst_div = st->div_max / (cell_bound + 1e-300);
        assert_true(st->div_max <= cell_bound * (1 + 1e-6) + 1e-12);
        assert_true(st->residual <= par.rtol * (1 + 1e-6));
        /* only the open face carries flux */
        for (int f = 0; f < 5; f++) assert_true(f6[f] == 0.0);
    }
    double err = fabs((vol - vol0) + flux_int);
    /* round-off: about 1e-16 of the volume per cell and step */
    double roundoff = 140.0 * grid.n_cells * 1e-16 * (vol0 / grid.n_cells);
    printf("mass: gas volume change %.6e m^3, boundary outflow integral %.6e m^3, peak |flux| %.3e "
           "m^3/s, imbalance %.3e (residual bound %.3e, round-off %.1e); worst cell div/bound %.3f\n",
           vol - vol0, flux_int, amp, err, bound, roundoff, worst_div);
    assert_true(amp > 1.0); /* the test is not vacuous: the blob breathes through the top */
    assert_true(err <= bound + roundoff);
    free(eps);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* ---------------------------------------------------------------------------------------- */
/* (3b) Time convergence of a constraint-driven transient: the blob of (3) without the
 * checkerboard, breathing for T = 0.02 s (0.4 of its period), at 20, 40, 80 steps against
 * 640 steps. The scheme is Heun for the explicit terms but backward Euler for the pressure
 * (incremental projection: the pressure of a step is the one the end-of-step constraint
 * demands) and for the drag, so it is at least first order; we assert that (observed order
 * >= 0.9 between successive step counts: the reference's own error can only raise the
 * estimate) and print the rest. Variants: the caller's deps/dt at the end of the step, with
 * and without projecting the first Runge-Kutta stage, and the default volume-exact source
 * (eps^{n+1} - eps^n)/dt, which makes u' the mean over the step. */
static void smooth_blob(hf_cfd_grid *grid, double t, double *eps, double *deps)
{
    const int N = grid->n[0];
    const double h = grid->h, w = 2 * M_PI / 0.05;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                double x = (i + .5) * h - .5, y = (j + .5) * h - .5, z = (k + .5) * h - .4;
                double b = exp(-(x * x + y * y + z * z) / 0.04);
                eps[hf_cfd_cell_index(grid, i, j, k)] = 0.7 + 0.2 * sin(w * t) * b;
                deps[hf_cfd_cell_index(grid, i, j, k)] = 0.2 * w * cos(w * t) * b;
            }
}

static void run_blob(int steps, int project_stages, int exact_source, double *u)
{
    const int N = 8;
    const double T = 0.02, dt = T / steps;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.eta = 1e-2;
    par.project_stages = project_stages;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 1e5}};
    int n[3] = {N, N, N};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, 1.0 / N, bc, NULL, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps), *de = malloc(grid.n_cells * sizeof *de);
    smooth_blob(&grid, 0.0, eps, de);
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    for (int s = 1; s <= steps; s++) {
        smooth_blob(&grid, s * dt, eps, de);
        assert_int_equal(hf_gas_set_voidage(g, eps, exact_source ? de : NULL), HF_OK);
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
    }
    hf_gas_copy_velocity(g, u);
    free(eps);
    free(de);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* implicit_viscous: the duct from rest with steps 10 times the explicit viscous limit (what
 * hf_gas_stable_dt then allows) stays stable and reaches the same discrete steady state as the
 * explicit scheme (the implicit diagonal is added to both sides, so the fixed point is
 * unchanged; the slowest mode relaxes 1 + dt/dt_v = 11 times slower per unit time): within
 * 1e-6 of the explicit run's steady profile after 40 of its e-folding times, far below the
 * O(h^2) discretisation error (1e-2 here). (Measured 1.3e-7, halving when the run is twice
 * as long: a slow remainder we have not traced, not the e^-40 of the slowest mode.) */
static void test_implicit_viscous(void **state)
{
    (void)state;
    const int N = 8;
    const double a = 1.0, h = a / N;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.rho = 1.0;
    par.eta = 1.0;
    par.gravity[0] = par.gravity[1] = 0.0;
    par.gravity[2] = 1.0;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}};
    int n[3] = {N, N, 1};
    double lo[3] = {0, 0, 0};
    double *res[2];
    for (int mode = 0; mode < 2; mode++) {
        par.implicit_viscous = mode;
        hf_cfd_grid grid;
        hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
        const double dv = h * h / 12.0; /* the explicit limit at eps = 1 */
        const double dt = mode ? 10.0 * dv : 0.5 * dv;
        assert_true(fabs(hf_gas_stable_dt(g) / ((mode ? 10.0 : 1.0) * dv) - 1.0) < 1e-12);
        const double lambda1 = 2.0 * pow(M_PI / (2 * a), 2);
        const int steps = (int)ceil(40.0 * (mode ? 11.0 : 1.0) / lambda1 / dt);
        for (int s = 0; s < steps; s++) assert_int_equal(hf_gas_step(g, dt), HF_OK);
        res[mode] = malloc(3 * grid.n_vertices * sizeof(double));
        hf_gas_copy_velocity(g, res[mode]);
        hf_gas_free(g);
        hf_cfd_grid_free(&grid);
    }
    double dmax = 0.0, umax = 0.0;
    for (size_t q = 0; q < 3 * (size_t)(N + 1) * (N + 1) * 2; q++) {
        assert_true(isfinite(res[1][q]));
        dmax = fmax(dmax, fabs(res[1][q] - res[0][q]));
        umax = fmax(umax, fabs(res[0][q]));
    }
    printf("implicit viscous, dt = 10 dt_v: steady state differs from the explicit one by %.2e "
           "of its peak\n", dmax / umax);
    assert_true(umax > 0.0 && dmax < 1e-6 * umax);
    free(res[0]);
    free(res[1]);
}

/* Checkpoint: a gas driven by a changing voidage and a force, saved after N steps and loaded
 * into a fresh gas, continues bit for bit; a gas on another grid refuses the records. */
static void blob_run(hf_gas *g, hf_cfd_grid *grid, int s0, int s1, double dt, double *eps,
                     double *de, double *f)
{
    for (int s = s0; s < s1; s++) {
        smooth_blob(grid, (s + 1) * dt, eps, de);
        assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
        assert_int_equal(hf_gas_set_forces(g, f, NULL), HF_OK);
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
    }
}

static void test_checkpoint(void **state)
{
    (void)state;
    const int N = 8, n[3] = {N, N, N}, n2[3] = {N, N, N + 1};
    const double lo[3] = {0, 0, 0}, dt = 1e-3;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 0}};
    hf_cfd_grid grid, grid2, grid3;
    hf_gas *a = make_gas(&grid, n, lo, 1.0 / N, bc, NULL, NULL, NULL);
    hf_gas *b = make_gas(&grid2, n, lo, 1.0 / N, bc, NULL, NULL, NULL);
    hf_gas *c = make_gas(&grid3, n2, lo, 1.0 / N, bc, NULL, NULL, NULL);
    double *eps = malloc(grid.n_cells * sizeof *eps), *de = malloc(grid.n_cells * sizeof *de);
    double *f = malloc(3 * grid.n_vertices * sizeof *f);
    for (size_t v = 0; v < 3 * grid.n_vertices; v++)
        f[v] = 0.5 * sin(0.37 * (double)v);
    smooth_blob(&grid, 0.0, eps, de);
    assert_int_equal(hf_gas_set_voidage(a, eps, NULL), HF_OK);
    blob_run(a, &grid, 0, 7, dt, eps, de, f);
    hf_ckpt *ck = hf_ckpt_create();
    assert_int_equal(hf_gas_save(a, ck), HF_OK);
    hf_diag diag;
    hf_diag_init(&diag);
    assert_int_equal(hf_gas_load(b, ck, &diag), HF_OK);
    assert_int_equal(hf_gas_load(c, ck, &diag), HF_ECORRUPT);
    blob_run(a, &grid, 7, 12, dt, eps, de, f);
    blob_run(b, &grid2, 7, 12, dt, eps, de, f);
    double *ua = malloc(3 * grid.n_vertices * sizeof *ua), *ub = malloc(3 * grid.n_vertices * sizeof *ub);
    double *pa = malloc(grid.n_cells * sizeof *pa), *pb = malloc(grid.n_cells * sizeof *pb);
    hf_gas_copy_velocity(a, ua);
    hf_gas_copy_velocity(b, ub);
    hf_gas_copy_pressure(a, pa);
    hf_gas_copy_pressure(b, pb);
    assert_memory_equal(ua, ub, 3 * grid.n_vertices * sizeof *ua);
    assert_memory_equal(pa, pb, grid.n_cells * sizeof *pa);
    assert_true(hf_gas_time(a) == hf_gas_time(b));
    assert_int_equal(hf_gas_get_stats(a)->steps, hf_gas_get_stats(b)->steps);
    hf_diag_free(&diag);
    hf_ckpt_free(ck);
    free(ua); free(ub); free(pa); free(pb); free(eps); free(de); free(f);
    hf_gas_free(a); hf_gas_free(b); hf_gas_free(c);
    hf_cfd_grid_free(&grid); hf_cfd_grid_free(&grid2); hf_cfd_grid_free(&grid3);
}

static void test_time_convergence(void **state)
{
    (void)state;
    const size_t nv = 9 * 9 * 9;
    double *ref = malloc(3 * nv * sizeof *ref), *u = malloc(3 * nv * sizeof *u);
    run_blob(640, 1, 1, ref);
    double umax = 0.0;
    for (size_t v = 0; v < 3 * nv; v++) umax = fmax(umax, fabs(ref[v]));
    const char *name[3] = {"deps/dt at t^{n+1}, stages projected", "deps/dt at t^{n+1}, end only",
                           "volume-exact (default), end only"};
    const int ps[3] = {1, 0, 0}, ex[3] = {1, 1, 0};
    double err[3][3];
    for (int v = 0; v < 3; v++) {
        for (int q = 0; q < 3; q++) {
            run_blob(20 << q, ps[v], ex[v], u);
            double e = 0.0;
            for (size_t c = 0; c < 3 * nv; c++) e = fmax(e, fabs(u[c] - ref[c]));
            err[v][q] = e / umax;
        }
        printf("time convergence, %s: max error / max|u'| %.2e %.2e %.2e at 20, 40, 80 steps, "
               "orders %.2f %.2f\n", name[v], err[v][0], err[v][1], err[v][2],
               log2(err[v][0] / err[v][1]), log2(err[v][1] / err[v][2]));
        if (v < 2)
            for (int q = 0; q < 2; q++) assert_true(log2(err[v][q] / err[v][q + 1]) >= 0.9);
    }
    free(ref);
    free(u);
}

/* ---------------------------------------------------------------------------------------- */
/* (4) The pressure solver: n^3 cells, face coefficient h * mean of two random voidages in
 * [0.3, 1], a solid block (k = 0 on its faces), open top (Dirichlet); random right-hand side.
 * Multigrid theory gives a convergence rate independent of h, hence an iteration count that
 * stays bounded; Jacobi-PCG needs O(sqrt(cond)) = O(n) iterations. We assert the relative
 * residual and that multigrid's count grows by less than a factor 2 from n = 16 to 64 (linear
 * growth would be 4), and print both scalings. */
static unsigned lcg(unsigned *s) { return *s = *s * 1664525u + 1013904223u; }
static double urand(unsigned *s) { return (lcg(s) >> 8) / 16777216.0; }

static int solver_case(int n1, int precond, int open_top, double *relres)
{
    int n[3] = {n1, n1, n1};
    size_t N = (size_t)n1 * n1 * n1;
    size_t nfx = (size_t)(n1 + 1) * n1 * n1;
    double *e = malloc(N * sizeof *e), *kx = calloc(nfx, sizeof *kx), *ky = calloc(nfx, sizeof *ky),
           *kz = calloc(nfx, sizeof *kz), *b = malloc(N * sizeof *b), *x = malloc(N * sizeof *x);
    unsigned char *sol = calloc(N, 1);
    unsigned seed = 42u;
    const double h = 1.0 / n1;
#define C3(i, j, k) ((size_t)(i) + (size_t)n1 * ((size_t)(j) + (size_t)n1 * (size_t)(k)))
    for (int k = 0; k < n1; k++)
        for (int j = 0; j < n1; j++)
            for (int i = 0; i < n1; i++) {
                e[C3(i, j, k)] = 0.3 + 0.7 * urand(&seed);
                double xc = (i + .5) * h, yc = (j + .5) * h, zc = (k + .5) * h;
                sol[C3(i, j, k)] = xc > 0.3 && xc < 0.7 && yc > 0.3 && yc < 0.7 && zc > 0.2 && zc < 0.5;
                b[C3(i, j, k)] = sol[C3(i, j, k)] ? 0.0 : urand(&seed) - 0.5;
            }
    for (int k = 0; k < n1; k++)
        for (int j = 0; j < n1; j++)
            for (int i = 0; i <= n1; i++) {
                /* x faces */
                if (i > 0 && i < n1 && !sol[C3(i - 1, j, k)] && !sol[C3(i, j, k)])
                    kx[(size_t)i + (size_t)(n1 + 1) * (j + (size_t)n1 * k)] = h * 0.5 * (e[C3(i - 1, j, k)] + e[C3(i, j, k)]);
                if (i > 0 && i < n1 && !sol[C3(j, i - 1, k)] && !sol[C3(j, i, k)])
                    ky[(size_t)j + (size_t)n1 * (i + (size_t)(n1 + 1) * k)] = h * 0.5 * (e[C3(j, i - 1, k)] + e[C3(j, i, k)]);
                if (i > 0 && i < n1 && !sol[C3(j, k, i - 1)] && !sol[C3(j, k, i)])
                    kz[(size_t)j + (size_t)n1 * (k + (size_t)n1 * i)] = h * 0.5 * (e[C3(j, k, i - 1)] + e[C3(j, k, i)]);
                if (i == n1 && open_top) kz[(size_t)j + (size_t)n1 * (k + (size_t)n1 * n1)] = 2 * h * e[C3(j, k, n1 - 1)];
            }
#undef C3
    hf_poisson *ps = NULL;
    assert_int_equal(hf_poisson_init(&ps, n), HF_OK);
    assert_int_equal(hf_poisson_set_coeffs(ps, kx, ky, kz), HF_OK);
    int it = -1;
    double abs_r;
    assert_int_equal(hf_poisson_solve(ps, b, x, 1e-8, 0.0, 2000, precond, &it, relres, &abs_r), HF_OK);
    /* independent check of the residual */
    double *y = malloc(N * sizeof *y), rr = 0, bb = 0, mb = 0;
    size_t na = 0;
    for (size_t c = 0; c < N; c++) if (!sol[c]) { mb += b[c]; na++; }
    mb = open_top ? 0.0 : mb / na;
    hf_poisson_apply(ps, x, y);
    for (size_t c = 0; c < N; c++) {
        if (sol[c]) continue;
        double r = (b[c] - mb) - y[c];
        rr += r * r;
        bb += (b[c] - mb) * (b[c] - mb);
    }
    assert_true(sqrt(rr / bb) <= 1e-8 * (1 + 1e-3));
    hf_poisson_free(ps);
    free(e); free(kx); free(ky); free(kz); free(b); free(x); free(y); free(sol);
    return it;
}

static void test_pressure_solver(void **state)
{
    (void)state;
    int ns[3] = {16, 32, 64}, mg[3], mgc[3], jac[2];
    double rel;
    for (int q = 0; q < 3; q++) {
        mg[q] = solver_case(ns[q], 0, 1, &rel);
        assert_true(rel <= 1e-8);
        mgc[q] = solver_case(ns[q], 0, 0, &rel);
        assert_true(rel <= 1e-8);
    }
    for (int q = 0; q < 2; q++) jac[q] = solver_case(ns[q], 1, 1, &rel);
    printf("pressure solve to 1e-8: MG-PCG iterations n=16,32,64: open %d %d %d, closed %d %d %d; "
           "Jacobi-PCG n=16,32: %d %d\n", mg[0], mg[1], mg[2], mgc[0], mgc[1], mgc[2], jac[0], jac[1]);
    assert_true(mg[2] < 2 * mg[0]);
    assert_true(mgc[2] < 2 * mgc[0]);
}

/* ---------------------------------------------------------------------------------------- */
/* (5) Closed box with a solid block, steady nonuniform voidage, gravity and a swirling
 * explicit force: no velocity on the vertices of solid cells, no flux through any face of a
 * solid cell or of the box, every fluid cell divergence-free to (dt/rho)|r|/V. */
static int block_solid(const double a[3], const double b[3], void *ctx)
{
    (void)ctx;
    double c[3] = {0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
    return c[0] > 0.3 && c[0] < 0.6 && c[1] > 0.35 && c[1] < 0.65 && c[2] > 0.2 && c[2] < 0.55;
}

static void test_closed_box_solid(void **state)
{
    (void)state;
    const int N = 12;
    const double h = 1.0 / N, V = h * h * h, dt = 2e-3;
    hf_gas_params par;
    hf_gas_params_default(&par);
    int n[3] = {N, N, N};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, NULL, block_solid, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps), *f = calloc(3 * grid.n_vertices, sizeof *f);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                eps[hf_cfd_cell_index(&grid, i, j, k)] = 0.5 + 0.4 * ((i * 7 + j * 3 + k * 5) % 11) / 10.0;
    for (int k = 0; k <= N; k++)
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++) {
                size_t v = hf_cfd_vertex_index(&grid, i, j, k);
                double x = i * h - 0.5, y = j * h - 0.5, z = k * h;
                f[3 * v + 0] = -5.0 * y;
                f[3 * v + 1] = 5.0 * x;
                f[3 * v + 2] = 3.0 * sin(M_PI * z) * x; /* a vertical force varying across x */
            }
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    assert_int_equal(hf_gas_set_forces(g, f, NULL), HF_OK);
    double umax = 0.0;
    for (int s = 0; s < 60; s++) {
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
        const hf_gas_stats *st = hf_gas_get_stats(g);
        assert_true(st->div_max <= (dt / par.rho) * st->residual_abs / V * (1 + 1e-6) + 1e-12);
        double fl[6];
        hf_gas_boundary_flux(g, fl);
        for (int q = 0; q < 6; q++) assert_true(fl[q] == 0.0);
    }
    int nsol = 0;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                if (!grid.solid[hf_cfd_cell_index(&grid, i, j, k)]) continue;
                nsol++;
                for (int c = 0; c < 8; c++) {
                    double u[3];
                    hf_gas_vertex_velocity(g, i + (c & 1), j + (c >> 1 & 1), k + (c >> 2), u);
                    assert_true(u[0] == 0.0 && u[1] == 0.0 && u[2] == 0.0);
                }
                assert_true(hf_gas_face_flux(g, 0, i, j, k) == 0.0 && hf_gas_face_flux(g, 0, i + 1, j, k) == 0.0);
                assert_true(hf_gas_face_flux(g, 1, i, j, k) == 0.0 && hf_gas_face_flux(g, 1, i, j + 1, k) == 0.0);
                assert_true(hf_gas_face_flux(g, 2, i, j, k) == 0.0 && hf_gas_face_flux(g, 2, i, j, k + 1) == 0.0);
            }
    double divmax = 0.0;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                double u[3];
                hf_gas_vertex_velocity(g, i, j, k, u);
                double s = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
                if (s > umax) umax = s;
                if (!grid.solid[hf_cfd_cell_index(&grid, i, j, k)]) {
                    double d = fabs(hf_gas_cell_divergence(g, i, j, k));
                    if (d > divmax) divmax = d;
                }
            }
    /* For information: the 8-point divergence of the vertex field itself (the approximate
     * projection makes it small, not zero, during transients), relative to max|u'|/h. */
    double d8max = 0.0;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                if (grid.solid[hf_cfd_cell_index(&grid, i, j, k)]) continue;
                double d8 = 0.0;
                for (int c = 0; c < 8; c++) {
                    int a = c & 1, b = c >> 1 & 1, e = c >> 2;
                    double u[3];
                    hf_gas_vertex_velocity(g, i + a, j + b, k + e, u);
                    d8 += ((a ? 1 : -1) * u[0] + (b ? 1 : -1) * u[1] + (e ? 1 : -1) * u[2]) / (4 * h);
                }
                if (fabs(d8) > d8max) d8max = fabs(d8);
            }
    const hf_gas_stats *st = hf_gas_get_stats(g);
    printf("closed box: %d solid cells, peak |u'| %.3e m/s, max |div F| %.2e 1/s (bound %.2e), "
           "vertex 8-point div max %.2e of |u'|max/h; iterations last %d max %d mean %.1f\n",
           nsol, umax, divmax, (dt / par.rho) * st->residual_abs / V, d8max / (umax / h), st->iterations,
           st->iterations_max, (double)st->iterations_total / st->solves);
    assert_true(nsol > 0);
    assert_true(umax > 1e-3); /* the force really drives a flow */

    /* Two blobs breathing in antiphase (same shape, so sum(deps/dt V) = 0 as a closed box
     * requires): there div F / V = -deps/dt, elsewhere div F = 0, both to (dt/rho)|r|/V. */
    double *base = malloc(grid.n_cells * sizeof *base);
    memcpy(base, eps, grid.n_cells * sizeof *base);
    double smax = 0.0;
    for (int s = 1; s <= 20; s++) {
        double amp = 0.05 * sin(2 * M_PI * s / 20.0), damp = amp - 0.05 * sin(2 * M_PI * (s - 1) / 20.0);
        for (int k = 8; k <= 10; k++)
            for (int j = 1; j <= 3; j++)
                for (int i = 1; i <= 3; i++) {
                    double b = 1.0 + 0.5 * ((i + j + k) & 1); /* cell-scale structure */
                    eps[hf_cfd_cell_index(&grid, i, j, k)] = base[hf_cfd_cell_index(&grid, i, j, k)] + amp * b;
                    eps[hf_cfd_cell_index(&grid, i + 7, j, k)] = base[hf_cfd_cell_index(&grid, i + 7, j, k)] - amp * b;
                    if (fabs(damp * b / dt) > smax) smax = fabs(damp * b / dt);
                }
        assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
        assert_int_equal(hf_gas_step(g, dt), HF_OK);
        const hf_gas_stats *st2 = hf_gas_get_stats(g);
        double bnd = (dt / par.rho) * st2->residual_abs / V * (1 + 1e-6) + 1e-12;
        for (int k = 0; k < N; k++)
            for (int j = 0; j < N; j++)
                for (int i = 0; i < N; i++) {
                    size_t c = hf_cfd_cell_index(&grid, i, j, k);
                    if (grid.solid[c]) continue;
                    double div = (hf_gas_face_flux(g, 0, i + 1, j, k) - hf_gas_face_flux(g, 0, i, j, k) +
                                  hf_gas_face_flux(g, 1, i, j + 1, k) - hf_gas_face_flux(g, 1, i, j, k) +
                                  hf_gas_face_flux(g, 2, i, j, k + 1) - hf_gas_face_flux(g, 2, i, j, k)) / V;
                    int in1 = i >= 1 && i <= 3 && j >= 1 && j <= 3 && k >= 8 && k <= 10;
                    int in2 = i >= 8 && i <= 10 && j >= 1 && j <= 3 && k >= 8 && k <= 10;
                    if (!in1 && !in2) assert_true(fabs(div) <= bnd);
                    assert_true(fabs(hf_gas_cell_divergence(g, i, j, k)) <= bnd);
                }
    }
    printf("closed box, breathing blobs: |deps/dt| up to %.1f 1/s, every fluid cell within the "
           "residual bound\n", smax);
    free(base);
    /* A voidage change that does not conserve gas volume is refused in a closed box. */
    for (size_t c = 0; c < grid.n_cells; c++) eps[c] *= 0.99;
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    assert_int_equal(hf_gas_step(g, dt), HF_EINVAL);
    free(eps);
    free(f);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* (5b) A pocket sealed by a solid shell inside a box with an open bottom (like the space
 * outside a closed hopper): the pocket's pressure equation is singular on its own. A voidage
 * change inside it that changes its gas volume is refused (HF_EINVAL, state kept); one that
 * keeps it is satisfied cell by cell, while outside the voidage may change freely. */
static int shell_solid(const double a[3], const double b[3], void *ctx)
{
    (void)ctx;
    int in6 = 1, in4 = 1;
    for (int d = 0; d < 3; d++) {
        double c = 0.5 * (a[d] + b[d]);
        in6 &= c > 0.2 && c < 0.8; /* cells 2..7 */
        in4 &= c > 0.3 && c < 0.7; /* cells 3..6 */
    }
    return in6 && !in4;
}

static void test_sealed_pocket(void **state)
{
    (void)state;
    const int N = 10;
    const double h = 1.0 / N, V = h * h * h, dt = 1e-3;
    hf_gas_params par;
    hf_gas_params_default(&par);
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 1e5}, {HF_CFD_BC_WALL, 0}};
    int n[3] = {N, N, N};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, shell_solid, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps);
    for (size_t c = 0; c < grid.n_cells; c++) eps[c] = 0.6;
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    assert_int_equal(hf_gas_step(g, dt), HF_OK);
    /* outside: a cell loses voidage (gas leaves through the bottom); inside: one cell gains
     * what another loses */
    eps[hf_cfd_cell_index(&grid, 1, 1, 8)] = 0.5;
    eps[hf_cfd_cell_index(&grid, 4, 4, 4)] = 0.65;
    eps[hf_cfd_cell_index(&grid, 5, 5, 5)] = 0.55;
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    assert_int_equal(hf_gas_step(g, dt), HF_OK);
    const hf_gas_stats *st = hf_gas_get_stats(g);
    double bnd = (dt / par.rho) * st->residual_abs / V * (1 + 1e-6) + 1e-12;
    double fl[6];
    hf_gas_boundary_flux(g, fl);
    printf("sealed pocket: outflow %.4e m^3/s (expected 0.1 V/dt = %.4e), div %.2e <= %.2e, "
           "%d iterations\n", fl[4], 0.1 * V / dt, st->div_max, bnd, st->iterations);
    assert_true(st->div_max <= bnd);
    /* the outflow through the bottom is the outside cell's loss, 0.1 V / dt */
    assert_true(fabs(fl[4] - 0.1 * V / dt) <= 1e-6 * 0.1 * V / dt);
    assert_true(fabs(hf_gas_cell_divergence(g, 4, 4, 4)) <= bnd);
    /* now the pocket's gas volume would change: refused */
    eps[hf_cfd_cell_index(&grid, 4, 5, 4)] = 0.62;
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    double t0 = hf_gas_time(g);
    assert_int_equal(hf_gas_step(g, dt), HF_EINVAL);
    assert_true(hf_gas_time(g) == t0);
    free(eps);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* ---------------------------------------------------------------------------------------- */
/* Hydrostatic balance: gas at rest under gravity with a steady, cell-by-cell random voidage
 * and a vertical open face at atmospheric pressure stays at rest. In the pressure-gradient-
 * force form eps g - eps grad p / rho_g vanishes for p = rho_g g.x whatever eps is, the
 * 8-point gradient is exact for a linear p and the open face is hydrostatic along its height,
 * so only round-off of p ~ 1e5 Pa remains: |u'| <= steps dt eps 1e5 * 1e-15 / (rho_g h). */
static void test_hydrostatic(void **state)
{
    (void)state;
    const int N = 8;
    const double h = 0.125, dt = 1e-3;
    hf_gas_params par;
    hf_gas_params_default(&par);
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0}, {HF_CFD_BC_OPEN, 1.013e5}, {HF_CFD_BC_WALL, 0},
                       {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}};
    int n[3] = {N, N, N};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, block_solid, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps);
    unsigned seed = 7u;
    for (size_t c = 0; c < grid.n_cells; c++) eps[c] = 0.35 + 0.65 * urand(&seed);
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    const int steps = 50;
    for (int s = 0; s < steps; s++) assert_int_equal(hf_gas_step(g, dt), HF_OK);
    double umax = 0.0;
    for (int k = 0; k <= N; k++)
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++) {
                double u[3];
                hf_gas_vertex_velocity(g, i, j, k, u);
                umax = fmax(umax, fmax(fabs(u[0]), fmax(fabs(u[1]), fabs(u[2]))));
            }
    double bound = steps * dt * 1.013e5 * 1e-15 / (par.rho * h);
    double fl[6];
    hf_gas_boundary_flux(g, fl);
    printf("hydrostatic: max |u'| %.2e m/s after %d steps (round-off bound %.1e), flux through "
           "the open face %.1e m^3/s\n", umax, steps, bound, fl[1]);
    assert_true(umax <= bound);
    free(eps);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* ---------------------------------------------------------------------------------------- */
/* Probes: trilinear interpolation reproduces a linear velocity field exactly (eps = 1), its
 * curl (solid-body rotation u = Omega x r: curl = 2 Omega) and the hydrostatic pressure
 * gradient rho g of the initial state; outside the box HF_EDOM. */
static void test_probes(void **state)
{
    (void)state;
    const int N = 6;
    const double h = 0.1;
    hf_gas_params par;
    hf_gas_params_default(&par);
    /* open vertical faces (their centres at one height: hydrostatic p = 0 there), walls at
     * top and bottom (probes next to them extrapolate the pressure) */
    hf_cfd_bc bc[6] = {{HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0},
                       {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_WALL, 0}, {HF_CFD_BC_WALL, 0}};
    int n[3] = {N, N, N};
    double lo[3] = {-0.3, -0.3, 1.0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    double *u = malloc(3 * grid.n_vertices * sizeof *u);
    const double Om = 2.5, U0 = 0.7;
    for (int k = 0; k <= N; k++)
        for (int j = 0; j <= N; j++)
            for (int i = 0; i <= N; i++) {
                size_t v = hf_cfd_vertex_index(&grid, i, j, k);
                double x = lo[0] + i * h, y = lo[1] + j * h;
                u[3 * v + 0] = -Om * y;
                u[3 * v + 1] = Om * x;
                u[3 * v + 2] = U0 + 0.3 * x;
            }
    assert_int_equal(hf_gas_set_velocity(g, u), HF_OK);
    /* velocity and vorticity in cells whose vertices are all free (the wall vertices at the
     * top and bottom are held at zero); the pressure gradient also next to the walls */
    double pts[3][3] = {{0.013, -0.21, 1.27}, {-0.3, 0.3, 1.35}, {0.11, 0.05, 1.43}};
    double ptp[3][3] = {{0.013, -0.21, 1.27}, {-0.3, 0.3, 1.6}, {0.11, 0.05, 1.03}};
    for (int q = 0; q < 3; q++) {
        double w[3], om[3], gp[3];
        assert_int_equal(hf_gas_interp_velocity(g, pts[q], w), HF_OK);
        assert_true(fabs(w[0] + Om * pts[q][1]) < 1e-13 && fabs(w[1] - Om * pts[q][0]) < 1e-13 &&
                    fabs(w[2] - U0 - 0.3 * pts[q][0]) < 1e-13);
        assert_int_equal(hf_gas_interp_vorticity(g, pts[q], om), HF_OK);
        assert_true(fabs(om[0]) < 1e-12 && fabs(om[1] + 0.3) < 1e-12 && fabs(om[2] - 2 * Om) < 1e-12);
        assert_int_equal(hf_gas_interp_grad_p(g, ptp[q], gp), HF_OK);
        assert_true(fabs(gp[0]) < 1e-10 && fabs(gp[1]) < 1e-10 &&
                    fabs(gp[2] - par.rho * par.gravity[2]) < 1e-10);
    }
    double out[3] = {0.0, 0.0, 0.5}, w[3];
    assert_int_equal(hf_gas_interp_velocity(g, out, w), HF_EDOM);
    free(u);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
}

/* ---------------------------------------------------------------------------------------- */
/* (14) Pressure-invisible modes. u'_x = A (-1)^j on a uniform stream U along z (open x and z
 * faces, slip y faces, no gravity, no viscosity): every face flux is unchanged by the mode (x faces
 * average it over j, j+1), so no pressure correction touches it and nothing else of Eq. (40)
 * acts on it; only the mode damping does, at the rate C |w|_1 / h with |w|_1 = U + A.
 * Then issue 21's failure: a packed bed (beta of particles at rest, voidage 0.4-0.7) with one
 * drag-free vertical line of vertices (the corner edges of the slip sides, or an interior
 * line) under U = 0.8 m/s; without the damping the line's jet ends non-finite within 1500-3200
 * steps (a grid-scale tangential mode at the open top, then the corner edges); with it the
 * gas stays bounded. */
static double invisible_mode_decay(double C, double *rate_expected)
{
    const double h = 1e-2, U = 1.0, A = 1e-3, dt = 1e-3;
    const int steps = 40;
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.eta = 0.0;
    par.gravity[2] = 0.0;
    par.mode_damping = C;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_OPEN, 0}, {HF_CFD_BC_OPEN, 0}};
    int n[3] = {4, 4, 4};
    double lo[3] = {0, 0, 0};
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    size_t nv = grid.n_vertices;
    double *u = calloc(3 * nv, sizeof *u);
    for (int k = 0; k <= n[2]; k++)
        for (int j = 0; j <= n[1]; j++)
            for (int i = 0; i <= n[0]; i++) {
                size_t v = hf_cfd_vertex_index(&grid, i, j, k);
                u[3 * v + 0] = (j % 2 ? -A : A);
                u[3 * v + 2] = U;
            }
    assert_int_equal(hf_gas_set_velocity(g, u), HF_OK);
    for (int s = 0; s < steps; s++) assert_int_equal(hf_gas_step(g, dt), HF_OK);
    hf_gas_copy_velocity(g, u);
    double amin = INFINITY, amax = 0.0;
    for (int k = 0; k <= n[2]; k++)
        for (int j = 0; j <= n[1]; j++)
            for (int i = 0; i <= n[0]; i++) {
                size_t v = hf_cfd_vertex_index(&grid, i, j, k);
                double a = u[3 * v + 0] * (j % 2 ? -1.0 : 1.0);
                amin = fmin(amin, a);
                amax = fmax(amax, a);
                /* the stream and the other component are untouched */
                assert_true(fabs(u[3 * v + 2] - U) < 1e-13 && fabs(u[3 * v + 1]) < 1e-13);
            }
    assert_true(amax - amin < 1e-12 * A); /* the mode keeps its shape */
    *rate_expected = C * (U + A) / h;
    free(u);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
    return -log(amax / A) / (steps * dt);
}

static double drag_free_line(double C, int corner, long steps, long *failed_at)
{
    const int n[3] = {16, 4, 14};
    const double lo[3] = {0, 0, 0}, h = 1.6e-3, eta = 1.8e-5, d = 5e-4;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_SLIP, 0},
                       {HF_CFD_BC_SLIP, 0}, {HF_CFD_BC_INFLOW, 0.8}, {HF_CFD_BC_OPEN, 0}};
    hf_gas_params par;
    hf_gas_params_default(&par);
    par.mode_damping = C;
    hf_cfd_grid grid;
    hf_gas *g = make_gas(&grid, n, lo, h, bc, NULL, NULL, &par);
    double *eps = malloc(grid.n_cells * sizeof *eps), *beta = malloc(grid.n_vertices * sizeof *beta);
    unsigned long long r = 88172645463325252ull; /* xorshift: the same bed on every platform */
    for (int k = 0; k < n[2]; k++)
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++) {
                r ^= r << 13; r ^= r >> 7; r ^= r << 17;
                eps[hf_cfd_cell_index(&grid, i, j, k)] = k < 8 ? 0.4 + 0.3 * (double)(r >> 11) / 9007199254740992.0 : 1.0;
            }
    assert_int_equal(hf_gas_set_voidage(g, eps, NULL), HF_OK);
    for (int k = 0; k <= n[2]; k++)
        for (int j = 0; j <= n[1]; j++)
            for (int i = 0; i <= n[0]; i++) {
                double s = 0.0;
                for (int c = -1; c <= 0; c++)
                    for (int b = -1; b <= 0; b++)
                        for (int a = -1; a <= 0; a++) {
                            int ci = i + a < 0 ? 0 : i + a >= n[0] ? n[0] - 1 : i + a;
                            int cj = j + b < 0 ? 0 : j + b >= n[1] ? n[1] - 1 : j + b;
                            int ck = k + c < 0 ? 0 : k + c >= n[2] ? n[2] - 1 : k + c;
                            s += eps[hf_cfd_cell_index(&grid, ci, cj, ck)];
                        }
                const double e = s / 8.0;
                const int line = corner ? (i == 0 || i == n[0]) && (j == 0 || j == n[1]) : i == 5 && j == 2;
                beta[hf_cfd_vertex_index(&grid, i, j, k)] =
                    line || e >= 0.999 ? 0.0 : 150.0 * eta * (1.0 - e) / (e * e * d * d);
            }
    assert_int_equal(hf_gas_set_forces(g, NULL, beta), HF_OK);
    double umax = 0.0;
    *failed_at = -1;
    for (long s = 0; s < steps; s++) {
        double dt = fmin(hf_gas_stable_dt(g), 2e-4);
        if (hf_gas_step(g, dt) != HF_OK) { *failed_at = s; break; }
        if (s >= steps / 2) /* the largest speed over the second half */
            for (int k = 0; k <= n[2]; k++)
                for (int j = 0; j <= n[1]; j++)
                    for (int i = 0; i <= n[0]; i++) {
                        double w[3];
                        hf_gas_vertex_velocity(g, i, j, k, w);
                        umax = fmax(umax, fabs(w[0]) + fabs(w[1]) + fabs(w[2]));
                    }
    }
    free(eps);
    free(beta);
    hf_gas_free(g);
    hf_cfd_grid_free(&grid);
    return umax;
}

static void test_invisible_modes(void **state)
{
    (void)state;
    double expect, rate = invisible_mode_decay(0.25, &expect);
    double rate0 = invisible_mode_decay(0.0, &(double){0});
    printf("invisible mode: decay rate %.6g 1/s (C |w|_1 / h = %.6g), %.2e without the damping\n",
           rate, expect, rate0);
    assert_true(fabs(rate / expect - 1.0) < 2e-3); /* Heun's error at dt rate = 0.025 */
    assert_true(fabs(rate0) < 1e-12);
    hf_gas_params p;
    hf_gas_params_default(&p);
    assert_true(p.mode_damping == 0.25);
    p.mode_damping = -1.0;
    hf_cfd_grid grid;
    int n1[3] = {2, 2, 2};
    double lo[3] = {0, 0, 0};
    assert_int_equal(hf_cfd_grid_init(&grid, n1, lo, 1.0, NULL, NULL, NULL), HF_OK);
    hf_gas *g = NULL;
    assert_int_equal(hf_gas_init(&g, &grid, &p), HF_EINVAL);
    p.mode_damping = NAN;
    assert_int_equal(hf_gas_init(&g, &grid, &p), HF_EINVAL);
    hf_cfd_grid_free(&grid);
    for (int corner = 0; corner < 2; corner++) {
        long f0, f1;
        double u0 = drag_free_line(0.0, corner, 4000, &f0);
        double u1 = drag_free_line(0.25, corner, 6000, &f1);
        printf("drag-free %s line in a packed bed at 0.8 m/s: without the damping %s (step %ld, "
               "largest |u'|_1 %.3g m/s); with it %s, largest |u'|_1 over steps 3000-6000 %.3g m/s\n",
               corner ? "corner-edge" : "interior", f0 >= 0 ? "fails" : "runs", f0, u0,
               f1 >= 0 ? "fails" : "bounded", u1);
        assert_true(f1 < 0);
        assert_true(u1 < 20.0); /* 10 times the inflow's interstitial speed */
    }
}

/* The explicit terms on 2 OpenMP threads (hf_gas_params.threads): bitwise the one-thread gas
 * (the threads share the planes; 25 x 25 x 41 vertices, above the size where threads start). */
static void test_threads(void **state)
{
    (void)state;
    const int n[3] = {24, 24, 40};
    const double lo[3] = {0.0, 0.0, 0.0}, h = 2e-3;
    hf_cfd_bc bc[6] = {{HF_CFD_BC_WALL, 0.0}, {HF_CFD_BC_SLIP, 0.0}, {HF_CFD_BC_WALL, 0.0},
                       {HF_CFD_BC_SLIP, 0.0}, {HF_CFD_BC_INFLOW, 0.3}, {HF_CFD_BC_OPEN, 0.0}};
    hf_cfd_grid grid;
    assert_int_equal(hf_cfd_grid_init(&grid, n, lo, h, bc, NULL, NULL), HF_OK);
    double *eps = malloc(grid.n_cells * sizeof *eps), *beta = calloc(grid.n_vertices, sizeof *beta);
    double *u[2], *p[2];
    for (int k = 0; k < n[2]; k++)
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++)
                eps[hf_cfd_cell_index(&grid, i, j, k)] = k < n[2] / 2 ? 0.45 + 0.05 * sin(i + 2.0 * j + 3.0 * k) : 1.0;
    for (int k = 0; k <= n[2] / 2; k++)
        for (int j = 0; j <= n[1]; j++)
            for (int i = 0; i <= n[0]; i++) beta[hf_cfd_vertex_index(&grid, i, j, k)] = 2e3;
    for (int t = 0; t < 2; t++) {
        hf_gas_params gp;
        hf_gas_params_default(&gp);
        gp.threads = t + 1;
        hf_gas *gas = NULL;
        assert_int_equal(hf_gas_init(&gas, &grid, &gp), HF_OK);
        assert_int_equal(hf_gas_set_voidage(gas, eps, NULL), HF_OK);
        assert_int_equal(hf_gas_set_forces(gas, NULL, beta), HF_OK);
        for (int s = 0; s < 3; s++) assert_int_equal(hf_gas_step(gas, 2e-4), HF_OK);
        u[t] = malloc(3 * grid.n_vertices * sizeof(double));
        p[t] = malloc(grid.n_cells * sizeof(double));
        hf_gas_copy_velocity(gas, u[t]);
        hf_gas_copy_pressure(gas, p[t]);
        hf_gas_free(gas);
    }
    assert_memory_equal(u[0], u[1], 3 * grid.n_vertices * sizeof(double));
    assert_memory_equal(p[0], p[1], grid.n_cells * sizeof(double));
    double um = 0.0;
    for (size_t q = 0; q < 3 * grid.n_vertices; q++) um = fmax(um, fabs(u[0][q]));
    assert_true(um > 0.1); /* the gas moves */
    for (int t = 0; t < 2; t++) { free(u[t]); free(p[t]); }
    free(eps);
    free(beta);
    hf_cfd_grid_free(&grid);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_probes),
        cmocka_unit_test(test_hydrostatic),
        cmocka_unit_test(test_duct_poiseuille),
        cmocka_unit_test(test_darcy),
        cmocka_unit_test(test_inflow),
        cmocka_unit_test(test_bernoulli),
        cmocka_unit_test(test_mass_conservation),
        cmocka_unit_test(test_time_convergence),
        cmocka_unit_test(test_pressure_solver),
        cmocka_unit_test(test_closed_box_solid),
        cmocka_unit_test(test_sealed_pocket),
        cmocka_unit_test(test_checkpoint),
        cmocka_unit_test(test_implicit_viscous),
        cmocka_unit_test(test_invisible_modes),
        cmocka_unit_test(test_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
