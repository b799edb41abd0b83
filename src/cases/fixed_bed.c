/*
 * The fixed-bed case ([case] type = fixed_bed): gas driven up through a random packed bed of
 * fixed spheres, through the coupled code (voidage and drag of src/coupling, the gas of
 * src/cfd); the packing is made with the DEM (src/dem).
 *
 * Equations (paper Eqs. 35-37, 39-42, NOTES items 5-7). With the spheres at rest the gas
 * obeys Eqs. (39)-(41) with the drag force density of Eq. (42); each sphere feels
 *     F = (1/2) C_d(Re) rho (pi d^2/4) eps^(2-chi) |u| u,  Re = rho d eps |u| / eta,
 * u the interstitial gas velocity. In a uniform bed the steady gas then has (pressure-gradient
 * form) the model's gradient
 *     -dp/dz = n F / eps,  n = 6 (1 - eps) / (pi d^3),  u = U / eps   (hf_drag_fixed_bed_dpdz)
 * and Ergun's correlation for comparison
 *     -dp/dz = 150 eta (1-eps)^2 U / (eps^3 d^2) + 1.75 rho (1-eps) U^2 / (eps^3 d).
 * The model lies 10-35 % below Ergun (NOTES item 6); that difference is reported, not tuned.
 *
 * Choices and departures:
 *  - Container: a square column of n_x x n_y gas cells ([box] lo, hi in x and y rounded to
 *    whole cells; auto 3 x 3 cells of [gas] cell_size), solid DEM planes on its sides and floor
 *    z = 0. The number of spheres is fill.solid_fraction times the volume of the target bed
 *    height ([box] hi_z - lo_z, auto 5 cells) over the sphere volume.
 *  - Packing: random sequential addition at solid fraction 0.3 in a column above the floor
 *    (fill.seed), then a DEM settle under gravity with the particle law (particles.friction,
 *    restitution, stiffness or auto from particles.max_overlap and the drop height; dt
 *    fill.dt_fraction of the contact time) until the translational kinetic energy per sphere
 *    is below fill.settle_energy m g d (at most fill.max_time, auto 30 sqrt(H/g)). Then the
 *    spheres are held fixed (zero velocity; the DEM does not move them again); with a size
 *    distribution (particles.size_distribution) the pour draws the sizes, the stiffness is the
 *    largest sphere's and the step the smallest's. The bed is written to
 *    DIR/bed.csv; with [particles] file set the case reads that bed instead of packing (the
 *    same column: [box] and [gas] cell_size as when it was made).
 *  - Gas boundaries: the side faces are slip planes (no wall friction, so the column behaves
 *    as a slice of a wide bed), the bottom 3 cells below the floor and the top 3 cells above
 *    the bed are open faces: the floor is a porous distributor the gas passes freely. The gas
 *    solver has no inflow face type, so the inflow at the bottom is an open face whose
 *    pressure is found by a secant iteration until the measured superficial velocity (the
 *    outflow through the top over the cross-section) equals [gas] superficial_velocity to
 *    1e-5; the top face is at [gas] pressure. Each iteration runs the gas to its steady state
 *    (U changing by less than 1e-9 relative per step).
 *  - Measured: pressure_drop = p - rho_g g.x (the dynamic pressure), averaged over the cell
 *    layer 2 cells below the floor minus that 2 cells above the bed top; bed_height from the
 *    floor to the highest sphere top; bed_voidage = 1 - N V_p / (A bed_height). The model's
 *    own prediction integrates its dp/dz over the same layers with each layer's mean voidage
 *    (the voidage the gas sees); Ergun uses bed_voidage and bed_height, and the bed's Sauter
 *    mean diameter sum d^3 / sum d^2 (d for equal spheres; the model's own prediction takes each
 *    sphere's diameter).
 */
#include "cases/gas_cases.h"
#include "cases/packing.h"

#include "core/psd.h"
#include "dem/dem.h"
#include "par/par.h"
#include "io/csv.h"
#include "io/json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The packing: place and settle; fills r's bed fields. */
static hf_status make_bed(const hf_config *cfg, const hf_psd *psd, hf_dem *s,
                          hf_fixed_bed_result *r, double H_target, hf_diag *diag)
{
    const double vp = hf_psd_mean_volume(psd);
    const double W[2] = {r->n[0] * r->h, r->n[1] * r->h};
    const long n = (long)floor(cfg->fill.solid_fraction * W[0] * W[1] * H_target / vp + 0.5);
    if (n < 1) {
        hf_diag_error(diag, "fixed_bed: the bed would hold no sphere");
        return HF_EINVAL;
    }
    const double ztop = n * vp / (0.3 * W[0] * W[1]) + psd->hi;
    /* walls: the four sides, the floor, a lid above the placement */
    hf_status st =
        hf_column_setup(cfg, s, psd, r->rho_p, W, 0.0, ztop, ztop + psd->hi, NULL, diag);
    if (st != HF_OK)
        return st;
    if (cfg->particles.file[0]) {
        /* a bed made before (DIR/bed.csv of an earlier run): held fixed as read */
        st = hf_csv_read_particles(cfg->particles.file, s, diag);
        if (st != HF_OK)
            return st;
        r->bed_from_file = 1;
        goto fixed;
    }
    st = hf_column_pour(cfg, s, n, psd, r->rho_p, W, 0.0, ztop, "fixed_bed", &r->settle_time,
                        diag);
    if (st != HF_OK)
        return st;
fixed:
    if (s->p.n == 0) {
        hf_diag_error(diag, "%s: the bed holds no sphere", cfg->particles.file);
        return HF_EINVAL;
    }
    r->particles = (long)s->p.n;
    double top = 0.0, bottom = INFINITY;
    for (size_t i = 0; i < s->p.n; i++) {
        top = fmax(top, s->p.x[3 * i + 2] + s->p.radius[i]);
        bottom = fmin(bottom, s->p.x[3 * i + 2] - s->p.radius[i]);
        memset(s->p.v + 3 * i, 0, 3 * sizeof(double)); /* held fixed from here on */
        memset(s->p.omega + 3 * i, 0, 3 * sizeof(double));
        memset(s->p.vp + 3 * i, 0, 3 * sizeof(double));
        memset(s->p.wp + 3 * i, 0, 3 * sizeof(double));
    }
    r->bed_bottom = 0.0;
    r->bed_top = top;
    r->bed_height = top;
    double vs = 0.0;
    for (size_t i = 0; i < s->p.n; i++) {
        const double di = 2.0 * s->p.radius[i];
        vs += M_PI / 6.0 * di * di * di;
        if (s->p.x[3 * i] < 0.0 || s->p.x[3 * i] > W[0] || s->p.x[3 * i + 1] < 0.0 ||
            s->p.x[3 * i + 1] > W[1] || s->p.x[3 * i + 2] < 0.0) {
            hf_diag_error(diag, "fixed_bed: sphere %ld at %g %g %g lies outside the column "
                                "[0, %g] x [0, %g] x [0, inf) m",
                          (long)s->p.id[i], s->p.x[3 * i], s->p.x[3 * i + 1], s->p.x[3 * i + 2],
                          W[0], W[1]);
            return HF_EINVAL;
        }
    }
    r->bed_voidage = 1.0 - vs / (W[0] * W[1] * top);
    (void)bottom;
    double v_mean;
    hf_bed_diameters(&s->p, &r->d, &r->d_sauter, &v_mean, &r->d_min, &r->d_max);
    return HF_OK;
}

/* Layer mean of the dynamic pressure p - rho g.x over the cells of layer k. */
static double layer_pressure(const hf_gas *gas, const hf_cfd_grid *g, int k, double rho,
                             const double grav[3])
{
    double sum = 0.0;
    for (int j = 0; j < g->n[1]; j++)
        for (int i = 0; i < g->n[0]; i++) {
            const double x[3] = {g->lo[0] + (i + 0.5) * g->h, g->lo[1] + (j + 0.5) * g->h,
                                 g->lo[2] + (k + 0.5) * g->h};
            sum += hf_gas_cell_pressure(gas, i, j, k) -
                   rho * (grav[0] * x[0] + grav[1] * x[1] + grav[2] * x[2]);
        }
    return sum / (double)(g->n[0] * g->n[1]);
}

/* One steady gas solution with bottom pressure pb; returns U (m/s) through *U. */
static hf_status steady_gas(const hf_config *cfg, const hf_particles *p, double pb, int n[3],
                            double lo[3], double h, hf_fixed_bed_result *r, double *U,
                            hf_gas **gas_out, hf_coupling **cpl_out, hf_cfd_grid *grid,
                            hf_diag *diag)
{
    const hf_drag_law law = (hf_drag_law)cfg->gas.drag;
    hf_cfd_bc bc[6];
    memset(bc, 0, sizeof bc);
    for (int f = 0; f < 4; f++)
        bc[f].type = HF_CFD_BC_SLIP;
    bc[4].type = bc[5].type = HF_CFD_BC_OPEN;
    bc[4].p = pb;
    bc[5].p = cfg->gas.pressure;
    hf_status st = hf_cfd_grid_init(grid, n, lo, h, bc, NULL, NULL);
    hf_gas_params gp;
    hf_gascase_gas_params(cfg, &gp);
    hf_gas *gas = NULL;
    hf_coupling *c = NULL;
    if (st == HF_OK)
        st = hf_gas_init(&gas, grid, &gp);
    hf_coupling_params cp;
    hf_gascase_coupling_params(cfg, 0.0, &cp);
    cp.exponential = 0; /* the spheres do not move: the plain drag at v = 0 */
    cp.distributed = hf_par_size() > 1; /* p: this rank's share of the spheres */
    if (st == HF_OK)
        st = hf_coupling_init(&c, grid, &cp, NULL);
    *gas_out = gas;
    *cpl_out = c;
    if (st != HF_OK)
        return st;
    hf_coupling_attach_gas(c, gas);
    st = hf_coupling_update_gas_voidage(c, gas, p);
    const double area = grid->n[0] * grid->n[1] * h * h;
    double prev = NAN, dt = 1e-3 * hf_gas_stable_dt(gas);
    /* the drag the gas feels is linearised (beta, implicit) about the last state and the rest
     * lagged; with dt beta / rho_g >> 1 that lag makes a step-to-step instability in beds that
     * are more than one cell across (found at Re >= 10, growing with the lagged part of the
     * quadratic drag, q c'/c = (1.5 sqrt(Re) + 0.42 Re) / (24 + 3 sqrt(Re) + 0.42 Re)), so the
     * step keeps dt beta / rho_g below 0.25 / (q c'/c), beta estimated from the model at
     * voidage 0.38 */
    const double Uc = fmax(cfg->gas.superficial_velocity, 1e-300);
    const double beta_est = hf_drag_fixed_bed_dpdz(cfg->gas.density, cfg->gas.viscosity,
                                                   r->d_sauter, 0.38, Uc, law) / Uc;
    const double re = cfg->gas.density * r->d_sauter * Uc / cfg->gas.viscosity;
    /* (difelice_paper: its Re is on the interstitial slip, U / 0.38) */
    const double re_i = re / 0.38, P = hf_drag_re_cd(law == HF_DRAG_DIFELICE_PAPER ? re_i : re, law);
    const double lag = law == HF_DRAG_STOKES         ? 0.0
                       : law == HF_DRAG_DIFELICE_PAPER ? 0.42 * re_i / P
                                                       : (1.5 * sqrt(re) + 0.42 * re) / P;
    const double dt_cap = fmin(0.05 * h / Uc, 0.25 / lag * cfg->gas.density / beta_est);
    for (long it = 0; it < 20000 && st == HF_OK; it++) {
        st = hf_coupling_particle_forces(c, p, NULL, NULL, 0, NULL, NULL, NULL);
        if (st == HF_OK)
            st = hf_coupling_update_gas_forces(c, gas);
        if (st == HF_OK)
            st = hf_gas_step(gas, dt = fmin(fmin(hf_gas_stable_dt(gas), dt_cap), 1.2 * dt));
        if (st != HF_OK)
            break;
        r->gas_steps++;
        double fl[6];
        hf_gas_boundary_flux(gas, fl);
        *U = fl[5] / area;
        r->steady_change = fabs(*U - prev) / fabs(*U);
        if (it > 20 && r->steady_change < 1e-9)
            return HF_OK;
        prev = *U;
    }
    if (st == HF_OK) {
        hf_diag_error(diag, "fixed_bed: the gas did not reach a steady state in 20000 steps "
                            "(U changes by %g relative per step)",
                      r->steady_change);
        st = HF_ECONVERGE;
    } else {
        hf_diag_error(diag, "fixed_bed: gas step failed (%s)", hf_status_message(st));
    }
    return st;
}

hf_status hf_fixed_bed_run(const hf_config *cfg, hf_fixed_bed_result *r, hf_diag *diag)
{
    const hf_drag_law law = (hf_drag_law)cfg->gas.drag;
    memset(r, 0, sizeof *r);
    hf_particles_init(&r->bed, 0);
    hf_psd psd;
    hf_psd_from_config(cfg, &psd);
    r->rho_p = cfg->particles.density;
    const double rho = cfg->gas.density, eta = cfg->gas.viscosity;
    const double g = hf_config_gravity_magnitude(cfg);
    if (!(g > 0.0) || cfg->run.gravity[0] != 0.0 || cfg->run.gravity[1] != 0.0) {
        hf_diag_error(diag, "run.gravity = %g %g %g: the fixed_bed case packs its bed under "
                            "gravity along -z (give one magnitude > 0)",
                      cfg->run.gravity[0], cfg->run.gravity[1], cfg->run.gravity[2]);
        return HF_EINVAL;
    }
    double h;
    const double H_target = hf_gascase_column(cfg, 5.0, r->n, &h);
    r->h = h;
    if (h < psd.hi) {
        hf_diag_error(diag, "fixed_bed: gas cells of %g m are smaller than the spheres (%g m)", h,
                      psd.hi);
        return HF_EINVAL;
    }
    r->U_target = cfg->gas.superficial_velocity;
    {
        const double vp = hf_psd_mean_volume(&psd);
        const double A = (double)r->n[0] * r->n[1] * h * h;
        if (hf_gascase_check_memory("fixed_bed",
                                    (double)r->n[0] * r->n[1] * (ceil(H_target / h) + 7.0),
                                    cfg->fill.solid_fraction * A * H_target / vp, h,
                                    diag) != HF_OK)
            return HF_EINVAL;
    }

    hf_dem s;
    hf_dem_init(&s, 6);
    hf_status st = make_bed(cfg, &psd, &s, r, H_target, diag);
    hf_gas *gas = NULL;
    hf_coupling *cpl = NULL;
    hf_cfd_grid grid;
    memset(&grid, 0, sizeof grid);
    hf_particles mine;
    hf_particles_init(&mine, 0);
    if (st != HF_OK)
        goto done;
    /* on several MPI ranks every rank packed the same bed (the same seed, the same DEM) and
     * keeps every R-th sphere: the coupling sums the ranks' volumes and drag, and every rank
     * holds and solves the same gas */
    if (hf_par_size() > 1) {
        double *rec = malloc(hf_particles_record_len(&s.p) * sizeof *rec);
        if (!rec)
            st = HF_ENOMEM;
        for (size_t i = 0; rec && st == HF_OK && i < s.p.n; i++)
            if ((int)(i % (size_t)hf_par_size()) == hf_par_rank()) {
                hf_particles_pack(&s.p, i, rec);
                st = hf_particles_unpack(&mine, rec);
            }
        free(rec);
        if (st != HF_OK)
            goto done;
    }
    const hf_particles *own = hf_par_size() > 1 ? &mine : &s.p;

    /* gas grid: 3 cells below the floor, 3 above the bed top */
    const int below = 3, above = 3;
    const int nbed = (int)ceil(r->bed_top / h);
    r->n[2] = below + nbed + above;
    double lo[3] = {0.0, 0.0, -below * h};
    const double Lz = r->n[2] * h;
    /* layers where the pressure is read: 2 cells below the floor, 2 above the bed top */
    r->k0 = below - 2;
    r->k1 = below + nbed + 2;
    r->z0 = lo[2] + (r->k0 + 0.5) * h;
    r->z1 = lo[2] + (r->k1 + 0.5) * h;

    /* secant on the bottom pressure: first guess from the model at fill.solid_fraction */
    const double U_t = r->U_target;
    const double eps_guess = r->bed_voidage;
    double p_hyd = cfg->gas.pressure + rho * g * Lz;
    double pa = p_hyd + hf_drag_fixed_bed_dpdz(rho, eta, r->d_sauter, eps_guess, U_t, law) *
                            r->bed_height;
    double Ua = NAN, pb_prev = NAN, Ub_prev = NAN;
    for (r->iterations = 1; r->iterations <= 30; r->iterations++) {
        hf_gas_free(gas);
        hf_coupling_free(cpl);
        hf_cfd_grid_free(&grid);
        gas = NULL;
        cpl = NULL;
        st = steady_gas(cfg, own, pa, r->n, lo, h, r, &Ua, &gas, &cpl, &grid, diag);
        if (st != HF_OK)
            goto done;
        if (fabs(Ua / U_t - 1.0) < 1e-5)
            break;
        double pn;
        if (isnan(pb_prev) || Ua == Ub_prev)
            pn = p_hyd + (pa - p_hyd) * U_t / Ua; /* first: scale the dynamic part */
        else
            pn = pa + (U_t - Ua) * (pa - pb_prev) / (Ua - Ub_prev);
        pb_prev = pa;
        Ub_prev = Ua;
        pa = pn;
    }
    if (r->iterations > 30) {
        hf_diag_error(diag, "fixed_bed: the bottom pressure for U = %g m/s was not found (U = %g "
                            "m/s after 30 iterations)",
                      U_t, Ua);
        st = HF_ECONVERGE;
        goto done;
    }
    r->U = Ua;
    r->p_bottom = pa;
    r->reynolds = rho * r->d_sauter * Ua / eta;
    r->pressure_drop = layer_pressure(gas, &grid, r->k0, rho, cfg->run.gravity) -
                       layer_pressure(gas, &grid, r->k1, rho, cfg->run.gravity);
    /* the model over the same layers, each with its mean voidage; Ergun with the bulk values */
    const double *eps = hf_coupling_eps(cpl);
    double dp_model = 0.0, core_sum = 0.0, core_dp = 0.0;
    int core_n = 0;
    for (int k = r->k0; k <= r->k1; k++) {
        double e = 0.0;
        for (int j = 0; j < grid.n[1]; j++)
            for (int i = 0; i < grid.n[0]; i++)
                e += eps[hf_cfd_cell_index(&grid, i, j, k)];
        e /= (double)(grid.n[0] * grid.n[1]);
        const double w = (k == r->k0 || k == r->k1) ? 0.5 : 1.0;
        const double dpdz = e < 1.0 ? hf_drag_fixed_bed_dpdz(rho, eta, r->d_sauter, e, Ua, law)
                                    : 0.0;
        dp_model += w * h * dpdz;
        /* interior: layers fully inside the bed, one cell in from floor and top */
        if (k >= below + 1 && k < below + nbed - 1) {
            core_sum += e;
            core_dp += dpdz;
            core_n++;
        }
    }
    r->dp_model_layers = dp_model;
    /* the model at each sphere's own voidage (the CIC voidage interpolated to its centre,
     * which is what its drag sees), with the 1-D interstitial velocity U / eps_i */
    double dp_sph = 0.0;
    for (size_t i = 0; i < own->n; i++) {
        const double e = hf_coupling_eps_at(cpl, own->x + 3 * i);
        const double slip[3] = {0.0, 0.0, Ua / e};
        double F[3];
        hf_drag_force(rho, eta, 2.0 * own->radius[i], e, slip, law, F);
        dp_sph += F[2] / e;
    }
    hf_par_sum(&dp_sph, 1); /* over the ranks' shares */
    r->dp_model = dp_sph / (grid.n[0] * grid.n[1] * h * h);
    r->core_voidage = core_n ? core_sum / core_n : NAN;
    r->dpdz_core_model = core_n ? core_dp / core_n : NAN;
    if (core_n >= 2) {
        const int ka = below + 1, kz = below + nbed - 2;
        r->dpdz_core = (layer_pressure(gas, &grid, ka, rho, cfg->run.gravity) -
                        layer_pressure(gas, &grid, kz, rho, cfg->run.gravity)) /
                       ((kz - ka) * h);
    } else {
        r->dpdz_core = NAN;
    }
    r->dpdz_core_ergun = hf_drag_ergun_dpdz(rho, eta, r->d_sauter, r->core_voidage, Ua);
    r->dp_model_bulk =
        hf_drag_fixed_bed_dpdz(rho, eta, r->d_sauter, r->bed_voidage, Ua, law) * r->bed_height;
    r->dp_ergun = hf_drag_ergun_dpdz(rho, eta, r->d_sauter, r->bed_voidage, Ua) * r->bed_height;
    r->width = grid.n[0] * h;
done:
    hf_particles_free(&mine);
    hf_gas_free(gas);
    hf_coupling_free(cpl);
    hf_cfd_grid_free(&grid);
    r->bed = s.p; /* keep the bed for DIR/bed.csv */
    hf_particles_init(&s.p, 0);
    hf_dem_free(&s);
    return st;
}

void hf_fixed_bed_free(hf_fixed_bed_result *r)
{
    hf_particles_free(&r->bed);
    memset(&r->bed, 0, sizeof r->bed);
}

hf_status hf_fixed_bed_write(const hf_config *cfg, const hf_fixed_bed_result *r,
                             const char *dir, double wall_seconds, hf_diag *diag)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *f = fopen(path, "w");
    if (!f) {
        hf_diag_error(diag, "%s: cannot write", path);
        return HF_EIO;
    }
    hf_json j;
    hf_json_init(&j, f);
    hf_json_begin_object(&j, NULL);
    hf_json_string(&j, "case", "fixed_bed");
    hf_gascase_json_drag(cfg, &j);
    hf_json_number(&j, "pressure_drop", r->pressure_drop);
    hf_json_number(&j, "bed_height", r->bed_height);
    hf_json_number(&j, "bed_voidage", r->bed_voidage);
    hf_json_number(&j, "superficial_velocity", r->U);
    hf_json_number(&j, "superficial_velocity_target", r->U_target);
    hf_json_number(&j, "reynolds", r->reynolds);
    hf_json_number(&j, "pressure_drop_model", r->dp_model);
    hf_json_number(&j, "pressure_drop_model_layers", r->dp_model_layers);
    hf_json_number(&j, "pressure_drop_model_bulk_voidage", r->dp_model_bulk);
    hf_json_number(&j, "pressure_drop_ergun", r->dp_ergun);
    hf_json_number(&j, "ratio_model", r->pressure_drop / r->dp_model);
    hf_json_number(&j, "ratio_ergun", r->pressure_drop / r->dp_ergun);
    hf_json_number(&j, "interior_voidage", r->core_voidage);
    hf_json_number(&j, "interior_dpdz", r->dpdz_core);
    hf_json_number(&j, "interior_dpdz_model", r->dpdz_core_model);
    hf_json_number(&j, "interior_dpdz_ergun", r->dpdz_core_ergun);
    hf_json_number(&j, "pressure_read_below", r->z0);
    hf_json_number(&j, "pressure_read_above", r->z1);
    hf_json_number(&j, "bottom_pressure", r->p_bottom);
    hf_json_number(&j, "top_pressure", cfg->gas.pressure);
    hf_json_int(&j, "particles", r->particles);
    hf_json_number(&j, "particle_diameter", r->d);
    hf_gascase_json_sizes(cfg, &j, r->d_sauter, r->d_min, r->d_max);
    hf_json_number(&j, "column_width", r->width);
    hf_json_number(&j, "cell_size", r->h);
    hf_json_begin_array(&j, "cells");
    for (int k = 0; k < 3; k++)
        hf_json_int(&j, NULL, r->n[k]);
    hf_json_end_array(&j);
    hf_json_number(&j, "packing_time", r->settle_time);
    hf_json_int(&j, "gas_steps", r->gas_steps);
    hf_json_int(&j, "pressure_iterations", r->iterations);
    hf_json_number(&j, "wall_seconds", wall_seconds);
    hf_json_int(&j, "ranks", hf_par_size());
    if (hf_json_finish(&j)) {
        hf_diag_error(diag, "%s: cannot write", path);
        return HF_EIO;
    }
    if (!r->bed_from_file) {
        snprintf(path, sizeof path, "%s/bed.csv", dir);
        return hf_csv_write_particles(path, &r->bed, diag);
    }
    return HF_OK;
}
