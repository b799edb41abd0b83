/*
 * The interstitial gas of the hopper case (issue 5): the gas grid over the hopper and the
 * region under it, the coupled stepping, and what the case measures of the gas.
 *
 * Grid. Cubic cells of side h = gas.cell_size (auto 3.2 d, the paper's ratio). Across: the
 * smallest square of cells that holds the cylinder, with the axis on a vertex line or through
 * cell centres, whichever makes the open area of the orifice closest to pi D0^2/4. Up: below
 * the base, gas.depth_below (auto 6 D0: the paper's 16 x 62 x 16 grid reaches about 6 m under
 * its D0 = 1 m outlet) of open domain, then one cell layer for the base plate (z in [-h, 0]),
 * then the hopper up to the lid, rounded up to whole cells. The top of the hopper interior is
 * therefore exact (z = 0 is a grid plane and the plate hangs under it); the plate is one cell
 * thick.
 *   Solid cells (no-slip: their vertices hold u' = 0, the paper's "cells intersecting solid
 * boundaries"): a cell is solid when less than half of it is fluid (sub-cell sampling), fluid
 * meaning inside the cylinder and under the lid for z > 0, anywhere in the box under the
 * plate, and, in the plate layer, the cells whose centre lies inside the orifice. The other
 * cells are whole fluid cells: the voidage is eps = 1 - V_s / h^3, and particle volume over
 * solid cells is moved to the fluid cells of its kernel (hf_voidage_solid_volume), so none is
 * lost. Departure considered and rejected: the voidage of the fluid part of a cut cell,
 * 1 - V_s / (phi h^3), is closer at the wall, but the gas solver's continuity counts a cell as
 * h^3 of volume, so the gas would then replace a particle leaving a cut cell by 1/phi of its
 * volume: on the test hopper the gas inflow came out 11 % above the solid outflow. With whole
 * cells the two balance exactly, as in a sealed hopper they must (alpha = -1); the wall cells
 * lie in the stagnant zone, where the drag does not set the flow rate.
 *   Boundaries: the four sides and the top are walls; the bottom face is open at the fixed
 * pressure gas.pressure (hydrostatic along it), so gas enters and leaves the region under the
 * hopper there, and enters the closed hopper only through the orifice, as the paper requires.
 *
 * Stepping. As in the verification cases (src/cases/gas_common.c): map the voidage, hand the
 * gas the mean drag since the last gas step, advance the gas by N DEM steps (sub-stepped to its
 * stable dt), then run N DEM steps against it, the particles feeling the drag (Di Felice,
 * exponential update over each DEM step), -V grad p and the rotational drag through the DEM
 * hooks. N = gas.steps_per_gas_step, or auto: the gas's stable dt and half a cell of travel
 * at the particle speed bound (the free-fall speed at the removal plane), over the DEM dt.
 * The fill runs without the gas (the bed it makes is at rest, where the gas exerts only
 * buoyancy); the gas starts at rest with the bed's voidage when the orifice opens.
 *
 * Measurements, every sample: the time integral of the gas volume flux up through the plane
 * z = 0 (the orifice faces of the first fluid layer), the dynamic pressure p - rho_g g.x under
 * the lid and in the orifice, and the interstitial gas velocity on the central plane y = 0
 * (for the streamline picture). After every gas step the gas volume sum(eps h^3) is compared
 * with its start minus the time integral of the net boundary outflow (Eq. 39 summed over the
 * domain): the largest difference is reported.
 *
 * On several MPI ranks (issue 17): the particles are split over the ranks by the DEM's
 * decomposition and the gas grid by planes (each rank steps its own, the fields read here
 * gathered on every rank: hf_gas_params.distributed, src/cfd/gas_split.c, docs/gas.md).
 * The coupling sums the solid volumes and the drag on the vertices over the ranks
 * (hf_coupling_params.distributed: hf_par_sum, the same bits on every rank), so every rank
 * hands its gas the same voidage and forces and the gases stay bitwise equal; rank 0 decides
 * the gas step interval for all. The hemisphere's particle sums and the coupling's counters
 * are summed over the ranks; the coupling's per-particle state (held records, the impulses
 * not yet handed to the gas) lives with each rank's particles and is checkpointed in each
 * rank's image with the rank's engine, the gas once (merged when a run resumes on another
 * rank count: hf_coupling_load_merged).
 */
#include "cases/hopper_gas.h"
#include "core/sysmem.h"
#include "core/clock.h"

#include "cases/gas_cases.h"
#include "cases/hopper.h"
#include "io/checkpoint.h"
#include "io/json.h"
#include "io/vtk.h"
#include "par/par.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct fluid_ctx {
    double lo[3], h, R, R0, lid;
    double zc, tan_cone; /* a conical bottom: its top (0: flat) and tan of its half-angle */
} fluid_ctx;

/* Is x fluid (inside the hopper (its cone below zc), under the plate, or in an orifice cell of
 * the plate)? */
static int fluid_at(const double x[3], void *ctx)
{
    const fluid_ctx *f = ctx;
    const double z = x[2];
    if (z < -f->h)
        return 1;
    if (z < 0.0) {
        /* the plate layer: fluid in the cells whose centre is inside the orifice */
        const double cx = f->lo[0] + (floor((x[0] - f->lo[0]) / f->h) + 0.5) * f->h;
        const double cy = f->lo[1] + (floor((x[1] - f->lo[1]) / f->h) + 0.5) * f->h;
        return cx * cx + cy * cy < f->R0 * f->R0;
    }
    const double r = z < f->zc ? f->R0 + z * f->tan_cone : f->R;
    return z < f->lid && x[0] * x[0] + x[1] * x[1] < r * r;
}

/* Cells of a square of nx cells (centred on the axis) whose centre lies within R0. */
static long orifice_count(int nx, double h, double R0)
{
    long c = 0;
    for (int j = 0; j < nx; j++)
        for (int i = 0; i < nx; i++) {
            const double x = (i + 0.5 - 0.5 * nx) * h, y = (j + 0.5 - 0.5 * nx) * h;
            c += x * x + y * y < R0 * R0;
        }
    return c;
}

hf_status hf_hopper_gas_init(hf_hopper_gas **out, const hf_config *cfg,
                             const struct hf_hopper_geom *g, double dt, double v_bound,
                             int threads, hf_diag *diag)
{
    *out = NULL;
    const double h = hf_gascase_cell_size(cfg);
    const double R = 0.5 * g->D, R0 = 0.5 * g->D0;
    const double below =
        cfg->gas.depth_below > 0.0 ? hf_config_length(cfg, cfg->gas.depth_below) : 6.0 * g->D0;
    if (below < -g->kill_z) {
        hf_diag_error(diag, "gas.depth_below = %g m: the gas domain must reach below the "
                            "particles' removal plane, %g m under the base (allowed: >= %g m "
                            "or auto)",
                      below, -g->kill_z, -g->kill_z);
        return HF_EINVAL;
    }
    /* the grid's size first (in doubles: a tiny gas.cell_size must be refused before
     * anything loops over its cells), with the larger of the two parities across */
    {
        const double nxd = ceil(g->D / h - 1e-9) + 1.0;
        const double nzd = ceil(below / h - 1e-9) + 1.0 + ceil(g->lid / h - 1e-9);
        const double cells_all = nxd * nxd * nzd;
        const double need = HF_MEM_PER_GAS_CELL * cells_all + g->fill_bytes + HF_MEM_PROGRAM;
        double have;
        if (hf_memory_exceeds(need, &have) || cells_all > 2e9) {
            hf_diag_error(diag, "gas: %.0f x %.0f x %.0f cells of gas.cell_size = %g m with "
                                "the particles need about %.3g GB; this machine has %.3g GB: "
                                "raise gas.cell_size",
                          nxd, nxd, nzd, h, need / 1e9, have / 1e9);
            return HF_EINVAL;
        }
    }
    /* across: both parities, the one whose orifice area is closer to pi R0^2 */
    int nx = (int)ceil(g->D / h - 1e-9);
    const int nx_other = nx + 1;
    const double a_disc = M_PI * R0 * R0;
    const long c0 = orifice_count(nx, h, R0), c1 = orifice_count(nx_other, h, R0);
    long cells = c0;
    if (fabs(c1 * h * h - a_disc) < fabs(c0 * h * h - a_disc)) {
        nx = nx_other;
        cells = c1;
    }
    if (cells == 0) {
        hf_diag_error(diag, "gas.cell_size = %g m: no gas cell fits in the orifice "
                            "(D0 = %g m); use cells smaller than about D0 / 1.5",
                      h, g->D0);
        return HF_EINVAL;
    }
    const int n_below = (int)ceil(below / h - 1e-9);
    const int n_in = (int)ceil(g->lid / h - 1e-9);
    const int n[3] = {nx, nx, n_below + 1 + n_in};
    hf_hopper_gas *hg = calloc(1, sizeof *hg);
    if (!hg)
        return HF_ENOMEM;
    hg->k_base = n_below + 1;
    hg->axis_on_vertex = nx % 2 == 0;
    hg->orifice_cells = cells;
    hg->orifice_area = (double)cells * h * h;
    hg->depth_below = n_below * h;
    hg->v_bound = v_bound;
    hg->rho_g = cfg->gas.density;
    hg->solve = cfg->gas.solve;
    hg->RB = g->RB;
    hg->eta = cfg->gas.viscosity;
    hg->law = cfg->gas.drag;
    memcpy(hg->gvec, cfg->run.gravity, sizeof hg->gvec);

    const double lo[3] = {-0.5 * nx * h, -0.5 * nx * h, -(double)hg->k_base * h};
    hf_cfd_bc bc[6];
    memset(bc, 0, sizeof bc);
    bc[HF_CFD_FACE_ZLO].type = HF_CFD_BC_OPEN;
    bc[HF_CFD_FACE_ZLO].p = cfg->gas.pressure;
    hf_status st = hf_cfd_grid_init(&hg->grid, n, lo, h, bc, NULL, NULL);
    if (st == HF_OK)
        st = (hg->phi = malloc(hg->grid.n_cells * sizeof(double))) ? HF_OK : HF_ENOMEM;
    fluid_ctx fc = {{lo[0], lo[1], lo[2]}, h, R, R0, g->lid, g->zc,
                    g->zc > 0.0 ? tan(g->cone) : 0.0};
    if (st == HF_OK)
        st = hf_voidage_fluid_fraction(&hg->grid, fluid_at, &fc, 8, hg->phi);
    if (st == HF_OK)
        for (size_t c = 0; c < hg->grid.n_cells; c++) {
            hg->grid.solid[c] = hg->phi[c] < 0.5;
            if (hg->grid.solid[c])
                hg->phi[c] = 0.0;
        }
    hf_gas_params gp;
    hf_gascase_gas_params(cfg, &gp);
    /* at small scales the explicit viscous limit (~ s^2) falls far below the DEM's step
     * (~ s^(1/2)); the gas there is quasi-steady on the particles' time scale */
    gp.implicit_viscous = 1;
    if (st == HF_OK)
        st = hf_gas_init(&hg->gas, &hg->grid, &gp);
    hf_coupling_params cp;
    hf_gascase_coupling_params(cfg, dt, &cp);
    cp.threads = threads;
    cp.distributed = hf_par_size() > 1; /* the hopper's DEM is decomposed on several ranks */
    if (st == HF_OK)
        st = hf_coupling_init(&hg->cpl, &hg->grid, &cp, NULL);
    if (st != HF_OK) {
        hf_diag_error(diag, "gas: cannot set up %d x %d x %d cells (%s)", n[0], n[1], n[2],
                      hf_status_message(st));
        hf_hopper_gas_free(hg);
        return st;
    }
    hf_coupling_attach_gas(hg->cpl, hg->gas);
    /* under the lid: the highest layer with a fluid cell */
    for (hg->k_top = n[2] - 1; hg->k_top > hg->k_base; hg->k_top--) {
        long f = 0;
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++)
                f += !hg->grid.solid[hf_cfd_cell_index(&hg->grid, i, j, hg->k_top)];
        if (f)
            break;
    }
    /* the central plane: vertex columns i = 0..nx, rows k = 0..nz */
    hg->slice_n[0] = n[0] + 1;
    hg->slice_n[1] = n[2] + 1;
    *out = hg;
    return HF_OK;
}

void hf_hopper_gas_free(hf_hopper_gas *hg)
{
    if (!hg)
        return;
    hf_coupling_free(hg->cpl);
    hf_gas_free(hg->gas);
    hf_cfd_grid_free(&hg->grid);
    free(hg->phi);
    free(hg->s_up);
    free(hg->s_head);
    free(hg->s_outlet);
    free(hg->s_slice);
    free(hg->s_hemi);
    free(hg);
}

/* Gas volume sum(eps h^3) over the fluid cells, m^3. */
static double gas_volume(const hf_hopper_gas *hg)
{
    const hf_cfd_grid *g = &hg->grid;
    double v = 0.0;
    for (int k = 0; k < g->n[2]; k++)
        for (int j = 0; j < g->n[1]; j++)
            for (int i = 0; i < g->n[0]; i++)
                if (!g->solid[hf_cfd_cell_index(g, i, j, k)])
                    v += hf_gas_cell_voidage(hg->gas, i, j, k);
    return v * g->h * g->h * g->h;
}

/* The coupling's hook (forces and torques), timed. */
static void coupling_hook(void *user, const hf_particles *p, double *f, double *torque)
{
    hf_hopper_gas *hg = user;
    const double t0 = hf_clock_seconds();
    hf_coupling_hook(hg->cpl, p, f, torque);
    hg->run.time_coupling += hf_clock_seconds() - t0;
}

void hf_hopper_gas_attach(hf_hopper_gas *hg, hf_dem *dem)
{
    dem->hooks = (hf_dem_hooks){coupling_hook, NULL, hg};
}

hf_status hf_hopper_gas_start(hf_hopper_gas *hg, hf_dem *dem)
{
    hf_status st = hf_coupling_update_gas_voidage(hg->cpl, hg->gas, &dem->p);
    if (st != HF_OK)
        return st;
    hg->run.volume0 = gas_volume(hg);
    hg->run.left = 0;
    hf_hopper_gas_attach(hg, dem);
    hf_coupling_restart(hg->cpl);
    dem->ready = 0; /* the first forces again, with the gas */
    return HF_OK;
}

/* After each gas solver step: the flux integrals. */
static void after_step(void *ctx, const hf_gas *gas, double dt)
{
    hf_hopper_gas *hg = ctx;
    const hf_cfd_grid *g = &hg->grid;
    double fl[6];
    const double out = hf_gas_boundary_flux(gas, fl);
    hg->run.outflow += out * dt;
    hg->run.flux_abs += fabs(out) * dt;
    double up = 0.0;
    for (int j = 0; j < g->n[1]; j++)
        for (int i = 0; i < g->n[0]; i++)
            up += hf_gas_face_flux(gas, 2, i, j, hg->k_base);
    hg->run.up_outlet += up * dt;
}

static hf_status gas_step(hf_hopper_gas *hg, const hf_dem *dem, const hf_config *cfg,
                          hf_diag *diag)
{
    const double t0 = hf_clock_seconds();
    long nst = hf_gascase_steps_per_gas_step(cfg, hg->gas, dem->dt,
                                             fmax(hg->v_bound, dem->vmax), 1L << 40);
    hf_par_bcast(&nst, sizeof nst, 0); /* (the same on every rank: rank 0's decides) */
    hf_status st = hf_coupling_update_gas_voidage(hg->cpl, hg->gas, &dem->p);
    /* gas.solve = no: the voidage only (the drag law's eps); the gas stays at rest */
    if (st == HF_OK && hg->solve)
        st = hf_coupling_update_gas_forces(hg->cpl, hg->gas);
    if (st == HF_OK && hg->solve)
        st = hf_gascase_gas_advance(hg->gas, (double)nst * dem->dt, &hg->run.substeps, after_step,
                                    hg);
    if (st != HF_OK) {
        const hf_gas_stats *gs = hf_gas_get_stats(hg->gas);
        hf_diag_error(diag,
                      "gas step %ld failed at t = %g s (%s; last pressure solve: %d iterations, "
                      "relative residual %g); hint: a smaller gas.steps_per_gas_step or "
                      "run.dt",
                      hg->run.gas_steps, dem->time, hf_status_message(st), gs->iterations,
                      gs->residual);
        return st;
    }
    if (st == HF_OK && hg->solve && hf_par_size() > 1) {
        /* the gas's gathered fields must stay the same on every rank (same voidage, same
         * forces, same solver): a cheap check of that, once a gas step */
        double sum[2] = {0.0, 0.0};
        const hf_cfd_grid *g = &hg->grid;
        for (int k = 0; k < g->n[2]; k++)
            for (int j = 0; j < g->n[1]; j++)
                for (int i = 0; i < g->n[0]; i++)
                    sum[0] += hf_gas_cell_pressure(hg->gas, i, j, k);
        sum[1] = -sum[0];
        hf_par_max(sum, 2);
        if (sum[0] != -sum[1]) {
            hf_diag_error(diag, "gas step %ld: the gas differs between the MPI ranks (pressure "
                                "sums %.17g and %.17g); an internal error",
                          hg->run.gas_steps, sum[0], -sum[1]);
            return HF_ECORRUPT;
        }
    }
    const int it = hf_gas_get_stats(hg->gas)->iterations_max;
    hg->run.pcg_max = it > hg->run.pcg_max ? it : hg->run.pcg_max;
    if (hg->solve) {
        const double bal = fabs(gas_volume(hg) - hg->run.volume0 + hg->run.outflow);
        hg->run.balance_max = fmax(hg->run.balance_max, bal);
    }
    hg->run.gas_steps++;
    hg->run.left = hg->run.interval = nst;
    hg->run.time_gas += hf_clock_seconds() - t0;
    return HF_OK;
}

hf_status hf_hopper_gas_advance(hf_hopper_gas *hg, hf_dem *dem, const hf_config *cfg, long n,
                                hf_diag *diag)
{
    while (n > 0) {
        if (hg->run.left <= 0) {
            hf_status st = gas_step(hg, dem, cfg, diag);
            if (st != HF_OK)
                return st;
        }
        const long m = hg->run.left < n ? hg->run.left : n;
        const double t0 = hf_clock_seconds();
        hf_status st = hf_dem_run(dem, m, diag);
        hg->run.time_stepping += hf_clock_seconds() - t0;
        if (st != HF_OK)
            return st;
        hg->run.left -= m;
        n -= m;
    }
    return HF_OK;
}

static int grow(hf_hopper_gas *hg, size_t need)
{
    if (need <= hg->cap)
        return 1;
    size_t cap = hg->cap ? hg->cap : 1024;
    while (cap < need)
        cap *= 2;
    double **a[] = {&hg->s_up, &hg->s_head, &hg->s_outlet};
    for (int i = 0; i < 3; i++) {
        double *p = realloc(*a[i], cap * sizeof(double));
        if (!p)
            return 0;
        *a[i] = p;
    }
    double *ph = realloc(hg->s_hemi, cap * HF_HEMI_N * sizeof(double));
    if (!ph)
        return 0;
    hg->s_hemi = ph;
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    double *p = realloc(hg->s_slice, cap * per * sizeof(double));
    if (!p)
        return 0;
    hg->s_slice = p;
    hg->cap = cap;
    return 1;
}

/* Mean dynamic pressure p - rho_g g.x over the fluid cells of layer k. */
static double layer_pressure(const hf_hopper_gas *hg, int k)
{
    const hf_cfd_grid *g = &hg->grid;
    double s = 0.0;
    long n = 0;
    for (int j = 0; j < g->n[1]; j++)
        for (int i = 0; i < g->n[0]; i++) {
            if (g->solid[hf_cfd_cell_index(g, i, j, k)])
                continue;
            const double x[3] = {g->lo[0] + (i + 0.5) * g->h, g->lo[1] + (j + 0.5) * g->h,
                                 g->lo[2] + (k + 0.5) * g->h};
            s += hf_gas_cell_pressure(hg->gas, i, j, k) -
                 hg->rho_g * (hg->gvec[0] * x[0] + hg->gvec[1] * x[1] + hg->gvec[2] * x[2]);
            n++;
        }
    return n ? s / (double)n : NAN;
}

/* The superficial u'_z at x (trilinear in the vertex values; x inside the box). */
static double superficial_z(const hf_hopper_gas *hg, const double x[3])
{
    const hf_cfd_grid *g = &hg->grid;
    int i0[3];
    double f[3];
    for (int d = 0; d < 3; d++) {
        const double s = (x[d] - g->lo[d]) / g->h;
        int i = (int)floor(s);
        i = i < 0 ? 0 : (i >= g->n[d] ? g->n[d] - 1 : i);
        i0[d] = i;
        f[d] = fmin(fmax(s - i, 0.0), 1.0);
    }
    double u = 0.0;
    for (int c = 0; c < 8; c++) {
        const int a = c & 1, b = (c >> 1) & 1, e = (c >> 2) & 1;
        double uv[3];
        hf_gas_vertex_velocity(hg->gas, i0[0] + a, i0[1] + b, i0[2] + e, uv);
        u += (a ? f[0] : 1.0 - f[0]) * (b ? f[1] : 1.0 - f[1]) * (e ? f[2] : 1.0 - f[2]) * uv[2];
    }
    return u;
}

/* The hemisphere's sample (enum hf_hemi_value): the gas flux as the mean of u'_z over the
 * points of a lattice of spacing R_B/12 inside the hemisphere (midpoint rule), the solid flux,
 * mean velocity and slip over the particles whose centre is inside. */
static void sample_hemisphere(const hf_hopper_gas *hg, const hf_particles *p, double out[HF_HEMI_N])
{
    const double R = hg->RB, vol = 2.0 / 3.0 * M_PI * R * R * R;
    const int nq = 12;
    double jg = 0.0;
    long nin = 0;
    for (int c = 0; c < nq; c++)
        for (int b = -nq; b < nq; b++)
            for (int a = -nq; a < nq; a++) {
                const double x[3] = {(a + 0.5) * R / nq, (b + 0.5) * R / nq, (c + 0.5) * R / nq};
                if (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] >= R * R)
                    continue;
                jg += superficial_z(hg, x);
                nin++;
            }
    double js = 0.0, vz = 0.0, slip = 0.0, drag = 0.0, pgf = 0.0;
    long n = 0;
    for (size_t i = 0; i < p->n; i++) {
        const double *x = p->x + 3 * i;
        if (!(x[2] > 0.0) || x[0] * x[0] + x[1] * x[1] + x[2] * x[2] >= R * R)
            continue;
        const double a = p->radius[i], v = p->v[3 * i + 2];
        double u[3] = {0.0, 0.0, 0.0};
        hf_gas_interp_velocity(hg->gas, x, u);
        const double V = 4.0 / 3.0 * M_PI * a * a * a;
        const double sl[3] = {u[0] - p->v[3 * i], u[1] - p->v[3 * i + 1], u[2] - v};
        double F[3], gp[3] = {0.0, 0.0, 0.0};
        hf_drag_force(hg->rho_g, hg->eta, 2.0 * a, hf_coupling_eps_at(hg->cpl, x), sl,
                      (hf_drag_law)hg->law, F);
        hf_gas_interp_grad_p(hg->gas, x, gp);
        js += V * v;
        vz += v;
        slip += sl[2];
        drag += F[2];
        pgf += -V * (gp[2] - hg->rho_g * hg->gvec[2]);
        n++;
    }
    double sums[6] = {js, vz, slip, drag, pgf, (double)n}; /* over the ranks */
    hf_par_sum(sums, 6);
    js = sums[0], vz = sums[1], slip = sums[2], drag = sums[3], pgf = sums[4];
    n = (long)sums[5];
    out[HF_HEMI_GAS_FLUX] = nin ? jg / (double)nin : NAN;
    out[HF_HEMI_SOLID_FLUX] = js / vol;
    out[HF_HEMI_VZ] = n ? vz / (double)n : NAN;
    out[HF_HEMI_SLIP] = n ? slip / (double)n : NAN;
    out[HF_HEMI_DRAG] = n ? drag / (double)n : NAN;
    out[HF_HEMI_PGF] = n ? pgf / (double)n : NAN;
}

hf_status hf_hopper_gas_sample(hf_hopper_gas *hg, size_t k, const hf_particles *p)
{
    if (!grow(hg, k + 1))
        return HF_ENOMEM;
    sample_hemisphere(hg, p, hg->s_hemi + k * HF_HEMI_N);
    const hf_cfd_grid *g = &hg->grid;
    hg->s_up[k] = hg->run.up_outlet;
    hg->s_head[k] = layer_pressure(hg, hg->k_top);
    hg->s_outlet[k] = layer_pressure(hg, hg->k_base - 1);
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    double *s = hg->s_slice + k * per;
    for (int kz = 0; kz < hg->slice_n[1]; kz++)
        for (int i = 0; i < hg->slice_n[0]; i++) {
            const double x[3] = {g->lo[0] + i * g->h, 0.0, g->lo[2] + kz * g->h};
            double u[3] = {0.0, 0.0, 0.0};
            hf_gas_interp_velocity(hg->gas, x, u);
            const size_t q = 2 * ((size_t)kz * (size_t)hg->slice_n[0] + (size_t)i);
            s[q] = u[0];
            s[q + 1] = u[2];
        }
    return HF_OK;
}

/* the mean of two samples, or the one that is finite */
static double mean2(double a, double b)
{
    return isfinite(a) && isfinite(b) ? 0.5 * (a + b) : (isfinite(a) ? a : b);
}

void hf_hopper_gas_coarsen(hf_hopper_gas *hg, size_t ns)
{
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    for (size_t j = 1; 2 * j < ns; j++) {
        const size_t a = 2 * j - 1, b = 2 * j;
        hg->s_up[j] = hg->s_up[b];
        hg->s_head[j] = mean2(hg->s_head[a], hg->s_head[b]);
        hg->s_outlet[j] = mean2(hg->s_outlet[a], hg->s_outlet[b]);
        for (size_t q = 0; q < per; q++)
            hg->s_slice[j * per + q] = mean2(hg->s_slice[a * per + q], hg->s_slice[b * per + q]);
        for (int q = 0; q < HF_HEMI_N; q++)
            hg->s_hemi[j * HF_HEMI_N + q] =
                mean2(hg->s_hemi[a * HF_HEMI_N + q], hg->s_hemi[b * HF_HEMI_N + q]);
    }
}

static double mean_of(const double *a, size_t k0, size_t k1)
{
    double s = 0.0;
    for (size_t k = k0; k < k1; k++)
        s += a[k];
    return k1 > k0 ? s / (double)(k1 - k0) : NAN;
}

void hf_hopper_gas_means(const hf_hopper_gas *hg, size_t k0, size_t k1, double t0, double t1,
                         hf_hopper_gas_window *m)
{
    m->volume_flux_outlet =
        (k1 > k0 && t1 > t0) ? (hg->s_up[k1 - 1] - hg->s_up[k0]) / (t1 - t0) : NAN;
    m->p_head = mean_of(hg->s_head, k0, k1);
    m->p_outlet = mean_of(hg->s_outlet, k0, k1);
    m->bed_pressure_drop = m->p_outlet - m->p_head;
    for (int q = 0; q < HF_HEMI_N; q++) {
        double sum = 0.0;
        size_t n = 0;
        for (size_t k = k0; k < k1; k++) {
            const double v = hg->s_hemi[k * HF_HEMI_N + q];
            if (isfinite(v)) {
                sum += v;
                n++;
            }
        }
        m->hemi[q] = n ? sum / (double)n : NAN;
    }
}

hf_status hf_hopper_gas_write_vtk(const hf_hopper_gas *hg, const char *path, hf_diag *diag)
{
    const hf_cfd_grid *g = &hg->grid;
    const size_t nv = g->n_vertices, nc = g->n_cells;
    double *us = malloc(3 * nv * sizeof(double)), *ui = malloc(3 * nv * sizeof(double));
    double *p = malloc(nc * sizeof(double)), *eps = malloc(nc * sizeof(double));
    double *sol = malloc(nc * sizeof(double));
    hf_status st = (us && ui && p && eps && sol) ? HF_OK : HF_ENOMEM;
    if (st == HF_OK) {
        hf_gas_copy_velocity(hg->gas, us);
        hf_gas_copy_pressure(hg->gas, p);
        for (int k = 0; k <= g->n[2]; k++)
            for (int j = 0; j <= g->n[1]; j++)
                for (int i = 0; i <= g->n[0]; i++) {
                    const double x[3] = {g->lo[0] + i * g->h, g->lo[1] + j * g->h,
                                         g->lo[2] + k * g->h};
                    double *u = ui + 3 * hf_cfd_vertex_index(g, i, j, k);
                    u[0] = u[1] = u[2] = 0.0;
                    hf_gas_interp_velocity(hg->gas, x, u);
                }
        for (int k = 0; k < g->n[2]; k++)
            for (int j = 0; j < g->n[1]; j++)
                for (int i = 0; i < g->n[0]; i++) {
                    const size_t c = hf_cfd_cell_index(g, i, j, k);
                    eps[c] = hf_gas_cell_voidage(hg->gas, i, j, k);
                    sol[c] = g->solid[c];
                }
        const hf_vtk_array pa[] = {{"superficial_velocity", 3, us, NULL},
                                   {"velocity", 3, ui, NULL}};
        const hf_vtk_array ca[] = {{"voidage", 1, eps, NULL},
                                   {"pressure", 1, p, NULL},
                                   {"fluid_fraction", 1, hg->phi, NULL},
                                   {"solid", 1, sol, NULL}};
        st = hf_vtk_write_image(path, g->n, g->lo, g->h, pa, 2, ca, 4, diag);
    }
    free(us);
    free(ui);
    free(p);
    free(eps);
    free(sol);
    return st;
}

hf_status hf_hopper_gas_write_slice(const hf_hopper_gas *hg, size_t k0, size_t k1,
                                    const char *path, hf_diag *diag)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        hf_diag_error(diag, "%s: cannot write: %s", path, strerror(errno));
        return HF_EIO;
    }
    const hf_cfd_grid *g = &hg->grid;
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    fprintf(f, "x,z,ux,uz,speed,solid_fraction\n");
    for (int kz = 0; kz < hg->slice_n[1]; kz++)
        for (int i = 0; i < hg->slice_n[0]; i++) {
            const size_t q = 2 * ((size_t)kz * (size_t)hg->slice_n[0] + (size_t)i);
            double ux = 0.0, uz = 0.0;
            for (size_t k = k0; k < k1; k++) {
                ux += hg->s_slice[k * per + q];
                uz += hg->s_slice[k * per + q + 1];
            }
            const double n = k1 > k0 ? (double)(k1 - k0) : 1.0;
            ux /= n;
            uz /= n;
            /* the share of solid cells among the cells around the point (in the box) */
            int solid = 0, cells = 0;
            const int jc = g->n[1] / 2, j0 = hg->axis_on_vertex ? jc - 1 : jc;
            for (int dk = -1; dk <= 0; dk++)
                for (int di = -1; di <= 0; di++)
                    for (int j = j0; j <= jc; j++) {
                        const int ci = i + di, ck = kz + dk;
                        if (ci >= 0 && ci < g->n[0] && ck >= 0 && ck < g->n[2]) {
                            solid += g->solid[hf_cfd_cell_index(g, ci, j, ck)];
                            cells++;
                        }
                    }
            fprintf(f, "%.7g,%.7g,%.7g,%.7g,%.7g,%.4g\n", g->lo[0] + i * g->h,
                    g->lo[2] + kz * g->h, ux, uz, sqrt(ux * ux + uz * uz),
                    cells ? (double)solid / cells : 0.0);
        }
    const int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        hf_diag_error(diag, "%s: cannot write", path);
        return HF_EIO;
    }
    return HF_OK;
}

hf_coupling_stats hf_hopper_gas_coupling_stats(const hf_hopper_gas *hg)
{
    hf_coupling_stats s = *hf_coupling_get_stats(hg->cpl);
    /* (calls: the evaluations of one rank, as every rank makes the same) */
    long n[6] = {s.particles, s.outside, s.resolved, s.equilibrium, s.neither, s.rot_neither};
    hf_par_sum_long(n, 6);
    s.particles = n[0], s.outside = n[1], s.resolved = n[2], s.equilibrium = n[3];
    s.neither = n[4], s.rot_neither = n[5];
    hf_par_min(&s.tau_min, 1);
    hf_par_max(&s.tau_max, 1);
    return s;
}

void hf_hopper_gas_summary(const hf_hopper_gas *hg, hf_json *j)
{
    const hf_cfd_grid *g = &hg->grid;
    const hf_gas_stats *gs = hf_gas_get_stats(hg->gas);
    const hf_coupling_stats *cs = &hg->cstats;
    hf_json_begin_array(j, "gas_cells");
    for (int d = 0; d < 3; d++)
        hf_json_int(j, NULL, g->n[d]);
    hf_json_end_array(j);
    hf_json_number(j, "gas_cell_size", g->h);
    hf_json_number(j, "gas_depth_below", hg->depth_below);
    hf_json_bool(j, "gas_axis_on_vertex", hg->axis_on_vertex);
    hf_json_int(j, "gas_orifice_cells", hg->orifice_cells);
    hf_json_number(j, "gas_orifice_area", hg->orifice_area);
    hf_json_int(j, "gas_steps", hg->run.gas_steps);
    hf_json_int(j, "gas_solver_steps", hg->run.substeps);
    hf_json_int(j, "gas_steps_per_gas_step_last", hg->run.interval);
    hf_json_int(j, "pcg_iterations_max", hg->run.pcg_max);
    hf_json_number(j, "pcg_iterations_mean",
                   gs->solves ? (double)gs->iterations_total / (double)gs->solves : NAN);
    hf_json_number(j, "gas_volume_balance_max", hg->solve ? hg->run.balance_max : NAN);
    hf_json_number(j, "gas_volume_balance_rel",
                   hg->run.flux_abs > 0.0 ? hg->run.balance_max / hg->run.flux_abs : NAN);
    hf_json_number(j, "gas_boundary_outflow", hg->run.outflow);
    hf_json_int(j, "gas_force_evaluations", cs->calls);
    const double total = hg->run.time_stepping + hg->run.time_gas;
    hf_json_number(j, "time_gas_solver", hg->run.time_gas);
    hf_json_number(j, "time_coupling", hg->run.time_coupling);
    hf_json_number(j, "time_dem", hg->run.time_stepping - hg->run.time_coupling);
    hf_json_number(j, "gas_time_fraction",
                   total > 0.0 ? (hg->run.time_gas + hg->run.time_coupling) / total : NAN);
    hf_json_number(j, "drag_tau_min", cs->tau_min);
    hf_json_number(j, "drag_tau_max", cs->tau_max);
    const double pe = cs->particles > 0 ? (double)cs->particles : NAN;
    hf_json_number(j, "drag_fraction_resolved", (double)cs->resolved / pe);
    hf_json_number(j, "drag_fraction_equilibrium", (double)cs->equilibrium / pe);
    hf_json_number(j, "drag_fraction_neither", (double)cs->neither / pe);
}

/* ---- checkpoint ------------------------------------------------------------------------- */

hf_status hf_hopper_gas_save(const hf_hopper_gas *hg, size_t ns, hf_ckpt *ck)
{
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    const size_t m = ns <= hg->cap ? ns : 0;
    hf_status st = hf_ckpt_put(ck, "hgas.run", &hg->run, sizeof hg->run);
    if (st == HF_OK)
        st = hf_ckpt_put(ck, "hgas.up", hg->s_up, m * sizeof(double));
    if (st == HF_OK)
        st = hf_ckpt_put(ck, "hgas.head", hg->s_head, m * sizeof(double));
    if (st == HF_OK)
        st = hf_ckpt_put(ck, "hgas.outlet", hg->s_outlet, m * sizeof(double));
    if (st == HF_OK)
        st = hf_ckpt_put(ck, "hgas.slice", hg->s_slice, m * per * sizeof(double));
    if (st == HF_OK)
        st = hf_ckpt_put(ck, "hgas.hemi", hg->s_hemi, m * HF_HEMI_N * sizeof(double));
    if (st == HF_OK)
        st = hf_gas_save(hg->gas, ck);
    return st;
}

hf_status hf_hopper_gas_load(hf_hopper_gas *hg, size_t ns, const hf_ckpt *ck, hf_diag *diag)
{
    struct hf_hopper_gas_run run;
    hf_status st = hf_ckpt_get_exact(ck, "hgas.run", &run, sizeof run, diag);
    if (st != HF_OK)
        return st;
    if (!grow(hg, ns ? ns : 1))
        return HF_ENOMEM;
    const size_t per = 2 * (size_t)hg->slice_n[0] * (size_t)hg->slice_n[1];
    st = hf_ckpt_get_exact(ck, "hgas.up", hg->s_up, ns * sizeof(double), diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(ck, "hgas.head", hg->s_head, ns * sizeof(double), diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(ck, "hgas.outlet", hg->s_outlet, ns * sizeof(double), diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(ck, "hgas.slice", hg->s_slice, ns * per * sizeof(double), diag);
    if (st == HF_OK)
        st = hf_ckpt_get_exact(ck, "hgas.hemi", hg->s_hemi, ns * HF_HEMI_N * sizeof(double), diag);
    if (st == HF_OK)
        st = hf_gas_load(hg->gas, ck, diag);
    if (st != HF_OK)
        return st;
    hg->run = run;
    return HF_OK;
}
