/* Internal: the gas of the hopper case (src/cases/hopper_gas.c), used by src/cases/hopper.c. */
#ifndef HF_CASES_HOPPER_GAS_H
#define HF_CASES_HOPPER_GAS_H

#include "cfd/cfd.h"
#include "coupling/coupling.h"
#include "dem/dem.h"
#include "hopperflow.h"

struct hf_ckpt;
struct hf_hopper_geom;

typedef struct hf_hopper_gas {
    hf_cfd_grid grid;       /* the gas grid (solid mask: fluid fraction below 1/2) */
    hf_gas *gas;
    hf_coupling *cpl;
    double *phi;            /* fluid fraction per cell (0 in solid cells) */
    int k_base;             /* first cell layer above the base: z = 0 is its lower face */
    int k_top;              /* highest layer with a fluid cell (under the lid) */
    int axis_on_vertex;     /* 1: the hopper axis is a vertex line; 0: through cell centres */
    long orifice_cells;     /* open cells of the base layer (centre inside the orifice) */
    double orifice_area;    /* their area, m^2 */
    double depth_below;     /* gas domain under the base plate, m */
    double v_bound;         /* particle speed bound of the auto gas step, m/s */
    double rho_g;           /* gas density, kg/m^3 (for the dynamic pressure) */
    double gvec[3];         /* gravity, m/s^2 */

    /* stepping and totals: checkpointed as one record */
    struct hf_hopper_gas_run {
        long left;              /* DEM steps left in the current gas interval */
        long interval;          /* DEM steps of the current gas interval */
        long gas_steps;         /* gas intervals started */
        long substeps;          /* gas solver steps taken */
        int pcg_max;            /* most PCG iterations in one step */
        double volume0;         /* gas volume sum(eps h^3) over the fluid cells at the start, m^3 */
        double outflow;         /* time integral of the net outward boundary volume flux, m^3 */
        double up_outlet;       /* time integral of the gas volume flux up through z = 0, m^3 */
        double balance_max;     /* largest |V - V0 + outflow| seen after a gas step, m^3 */
        double flux_abs;        /* time integral of |net boundary flux|, m^3 (scale of the balance) */
        double time_gas;        /* wall time in gas steps (voidage, forces, solver), s */
        double time_coupling;   /* wall time in the coupling's DEM hooks, s */
        double time_stepping;   /* wall time in the DEM steps (the hooks included), s */
    } run;

    /* per sample (grown with the case's samples, checkpointed) */
    size_t cap;
    double *s_up;           /* up_outlet at the sample, m^3 */
    double *s_head;         /* dynamic pressure p - rho_g g.x under the lid, Pa (mean) */
    double *s_outlet;       /* dynamic pressure in the orifice cells, Pa (mean) */
    int slice_n[2];         /* central-plane points: x vertices, z vertices */
    double *s_slice;        /* per sample 2 slice_n[0] slice_n[1] values: u_x, u_z (interstitial) */
} hf_hopper_gas;

/* Build the grid, gas and coupling for the hopper geometry g (lengths in m) from cfg ([gas]
 * keys), with the DEM step dt and the particle speed bound v_bound. */
hf_status hf_hopper_gas_init(hf_hopper_gas **out, const hf_config *cfg,
                             const struct hf_hopper_geom *g, double dt, double v_bound,
                             int threads, hf_diag *diag);
void hf_hopper_gas_free(hf_hopper_gas *hg);
/* At the opening: the bed's voidage as the gas's initial state, the hooks on the DEM. */
hf_status hf_hopper_gas_start(hf_hopper_gas *hg, hf_dem *dem);
/* After a restart: the hooks on the DEM (state from hf_hopper_gas_load). */
void hf_hopper_gas_attach(hf_hopper_gas *hg, hf_dem *dem);
/* Advance the coupled system by n DEM steps: a gas step whenever the interval is used up. */
hf_status hf_hopper_gas_advance(hf_hopper_gas *hg, hf_dem *dem, const hf_config *cfg, long n,
                                hf_diag *diag);
/* Record sample k (k = the case's sample index; arrays grown as needed). */
hf_status hf_hopper_gas_sample(hf_hopper_gas *hg, size_t k);
/* Means over samples [k0, k1) (the steady window) and the flux over times t0..t1. */
typedef struct hf_hopper_gas_means {
    double volume_flux_outlet;  /* gas volume flux up through the outlet, m^3/s */
    double p_head, p_outlet;    /* dynamic pressures under the lid and in the orifice, Pa */
    double bed_pressure_drop;   /* p_outlet - p_head, Pa */
} hf_hopper_gas_window;
void hf_hopper_gas_means(const hf_hopper_gas *hg, size_t k0, size_t k1, double t0, double t1,
                         hf_hopper_gas_window *m);
/* VTK frame of the gas (.vti: voidage, pressure, fluid fraction on cells; superficial and
 * interstitial velocity on vertices). */
hf_status hf_hopper_gas_write_vtk(const hf_hopper_gas *hg, const char *path, hf_diag *diag);
/* gas_slice.csv: x, z, u_x, u_z, speed on the central plane, means over samples [k0, k1), and
 * the share of solid cells around each point. */
hf_status hf_hopper_gas_write_slice(const hf_hopper_gas *hg, size_t k0, size_t k1,
                                    const char *path, hf_diag *diag);
/* summary.json members (after the case's own). */
struct hf_json;
void hf_hopper_gas_summary(const hf_hopper_gas *hg, struct hf_json *j);
/* Checkpoint records "hgas.*", "gas.*", "cpl.*" (ns samples). */
hf_status hf_hopper_gas_save(const hf_hopper_gas *hg, size_t ns, struct hf_ckpt *ck);
hf_status hf_hopper_gas_load(hf_hopper_gas *hg, size_t ns, const struct hf_ckpt *ck,
                             hf_diag *diag);

#endif
