/*
 * The [gas] settings shared by the cases that run the gas (settling, fixed_bed): cell size,
 * solver and coupling parameters, the number of DEM steps per gas step.
 *
 * Gas step interval: the DEM and the gas alternate as in docs/coupling.md ("Using it"): map
 * the voidage, hand the gas the mean drag since the last gas step, advance the gas by N DEM
 * steps, then run the DEM N steps against the new gas. N = [gas] steps_per_gas_step, or auto:
 * floor(min(hf_gas_stable_dt, h / (2 v_max)) / dt_DEM), v_max the caller's bound on the particle
 * speed (a particle crosses at most half a cell per gas step), re-evaluated before every gas
 * step (the advective CFL limit tightens as the gas speeds up), at least 1.
 */
#include "cases/gas_cases.h"
#include "cases/packing.h"

#include "core/psd.h"
#include "core/sysmem.h"
#include "par/par.h"
#include "io/json.h"

#include <math.h>
#include <string.h>

double hf_gascase_cell_size(const hf_config *cfg)
{
    const double d = hf_config_length(cfg, cfg->particles.diameter);
    return cfg->gas.cell_size > 0.0 ? hf_config_length(cfg, cfg->gas.cell_size) : 3.2 * d;
}

void hf_gascase_gas_params(const hf_config *cfg, hf_gas_params *gp)
{
    hf_gas_params_default(gp);
    gp->rho = cfg->gas.density;
    gp->eta = cfg->gas.viscosity;
    memcpy(gp->gravity, cfg->run.gravity, sizeof gp->gravity);
    gp->rtol = cfg->gas.solver_tolerance;
    /* every gas case steps its gas on all of the run's ranks with the same inputs (the
     * particles' sums are the coupling's, hf_coupling_params.distributed), the grid split
     * over them (src/cfd/gas_split.c). gas.pressure_solver = auto: our multigrid, which
     * solves the whole system on every rank, on one or two ranks; hypre's distributed solve
     * from three
     * (measured on 2 ranks: the multigrid as fast or faster up to 64 x 64 x 128 cells;
     * hypre's solve costs about twice ours on one rank, so it wins once the ranks divide
     * it by more than 2: docs/gas.md, "On several ranks") */
    const int ranks = hf_par_size();
    gp->distributed = ranks > 1;
    gp->pressure_solver = cfg->gas.pressure_solver == 2
                              ? (ranks > 2 ? HF_POISSON_HYPRE : HF_POISSON_MULTIGRID)
                              : cfg->gas.pressure_solver;
}

void hf_gascase_coupling_params(const hf_config *cfg, double dt, hf_coupling_params *cp)
{
    hf_coupling_params_default(cp);
    cp->rho = cfg->gas.density;
    cp->eta = cfg->gas.viscosity;
    memcpy(cp->gravity, cfg->run.gravity, sizeof cp->gravity);
    cp->dt = dt;
    cp->pressure_gradient = cfg->gas.pressure_gradient_force;
    cp->rotational = cfg->gas.rotational_drag;
    cp->drag = (hf_drag_law)cfg->gas.drag;
    cp->hold = cfg->gas.force_interval > 0.0 ? (int)cfg->gas.force_interval : 0;
}

long hf_gascase_steps_per_gas_step(const hf_config *cfg, const hf_gas *gas, double dem_dt,
                                   double vmax, long left)
{
    double n = cfg->gas.steps_per_gas_step;
    if (!(n > 0.0)) {
        double sdt = hf_gas_stable_dt(gas);
        const double h = hf_gas_grid(gas)->h;
        if (vmax > 0.0 && 0.5 * h / vmax < sdt)
            sdt = 0.5 * h / vmax;
        n = isfinite(sdt) ? floor(sdt / dem_dt) : 1e9;
    }
    if (n < 1.0)
        n = 1.0;
    if (n > (double)left)
        n = (double)left;
    return (long)n;
}

hf_status hf_gascase_gas_advance(hf_gas *gas, double T, long *substeps,
                                 void (*after)(void *ctx, const hf_gas *gas, double dt),
                                 void *ctx)
{
    const double sdt = hf_gas_stable_dt(gas);
    long m = 1;
    if (isfinite(sdt) && sdt > 0.0 && T > sdt)
        m = (long)ceil(T / sdt);
    for (long k = 0; k < m; k++) {
        hf_status st = hf_gas_step(gas, T / (double)m);
        if (st != HF_OK)
            return st;
        if (substeps)
            (*substeps)++;
        if (after)
            after(ctx, gas, T / (double)m);
    }
    return HF_OK;
}

void hf_gascase_json_drag(const hf_config *cfg, hf_json *j)
{
    hf_json_string(j, "gas_drag", hf_drag_law_name((hf_drag_law)cfg->gas.drag));
    hf_json_bool(j, "gas_solve", cfg->gas.solve);
    hf_json_bool(j, "pressure_gradient_force", cfg->gas.pressure_gradient_force);
}

void hf_gascase_json_sizes(const hf_config *cfg, hf_json *j, double d_sauter, double d_min,
                           double d_max)
{
    const int kind = cfg->particles.size_distribution;
    hf_case_json_sizes(j, cfg->particles.file[0] && kind == HF_SIZE_MONO ? "file"
                                                                         : hf_psd_kind_name(kind),
                       kind, hf_config_length(cfg, cfg->particles.diameter),
                       cfg->particles.size_spread, d_sauter, d_min, d_max);
}

double hf_gascase_column(const hf_config *cfg, double auto_cells_high, int n[2], double *h)
{
    *h = hf_gascase_cell_size(cfg);
    if (hf_config_is_set(cfg, "box", "lo") || hf_config_is_set(cfg, "box", "hi")) {
        const double wx = cfg->box.hi[0] - cfg->box.lo[0], wy = cfg->box.hi[1] - cfg->box.lo[1];
        /* (at most 1e7 across: hf_gascase_check_memory refuses what is beyond any machine) */
        n[0] = (int)fmin(1e7, fmax(1.0, floor(wx / *h + 0.5)));
        *h = wx / n[0];
        n[1] = (int)fmin(1e7, fmax(1.0, floor(wy / *h + 0.5)));
        return cfg->box.hi[2] - cfg->box.lo[2];
    }
    n[0] = n[1] = 3;
    return auto_cells_high * *h;
}

hf_status hf_gascase_check_memory(const char *who, double cells, double particles, double h,
                                  hf_diag *diag)
{
    const double need =
        HF_MEM_PER_GAS_CELL * cells + HF_MEM_PER_PARTICLE * particles + HF_MEM_PROGRAM;
    double have;
    if (hf_memory_exceeds(need, &have) || cells > 2e9) {
        hf_diag_error(diag, "%s: %.3g gas cells of gas.cell_size = %g m and %.3g particles "
                            "need about %.3g GB; this machine has %.3g GB: raise gas.cell_size "
                            "or shrink box.lo/box.hi",
                      who, cells, h, particles, need / 1e9, have / 1e9);
        return HF_EINVAL;
    }
    return HF_OK;
}
