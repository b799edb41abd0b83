/* Internal: the gas of the hopper case (src/cases/hopper_gas.c), used by src/cases/hopper.c. */
#ifndef HF_CASES_HOPPER_GAS_H
#define HF_CASES_HOPPER_GAS_H

#include "cfd/cfd.h"
#include "coupling/coupling.h"
#include "dem/dem.h"
#include "hopperflow.h"

struct hf_ckpt;
struct hf_hopper_geom;

/* What is sampled inside the free-fall hemisphere (radius R_B on the outlet), for the theory's
 * assumptions (Eqs. 16-17): vertical components, up positive. */
enum hf_hemi_value {
    HF_HEMI_GAS_FLUX = 0,  /* gas volume flux density: the mean of the superficial u'_z over
                              the hemisphere's volume, m/s */
    HF_HEMI_SOLID_FLUX,    /* solid volume flux density: sum of V_p v_z over the particles whose
                              centre is inside, over the hemisphere's volume, m/s */
    HF_HEMI_VZ,            /* mean v_z of those particles, m/s */
    HF_HEMI_SLIP,          /* their mean slip u_z - v_z (u interstitial at the particle), m/s */
    HF_HEMI_DRAG,          /* their mean drag F_d,z by the run's law at the particle's voidage
                              and slip, N */
    HF_HEMI_PGF,           /* their mean dynamic pressure-gradient force -V (dp/dz - rho_g g_z),
                              N (what the gas exerts, applied to the particles or not) */
    HF_HEMI_N
};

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
    int solve;              /* gas.solve: 1 the gas is solved; 0 held at rest (only the
                               voidage is mapped, for the drag law) */
    double RB;              /* radius of the free-fall hemisphere on the outlet, m */
    double eta;             /* gas viscosity, Pa s */
    int law;                /* gas.drag (hf_drag_law) */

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
    double *s_hemi;         /* per sample HF_HEMI_N values inside the free-fall hemisphere
                               (enum hf_hemi_value) */
    hf_coupling_stats cstats; /* the coupling's counters over all ranks, for the summary */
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
/* Record sample k (k = the case's sample index; arrays grown as needed) of the gas and of the
 * particles p inside the free-fall hemisphere. */
hf_status hf_hopper_gas_sample(hf_hopper_gas *hg, size_t k, const hf_particles *p);
/* Merge the ns samples taken so far in pairs (ns odd: sample 0, then (1, 2), (3, 4), ...), as
 * the case does when it doubles its sample interval: cumulative values keep the later one,
 * the others the mean. */
void hf_hopper_gas_coarsen(hf_hopper_gas *hg, size_t ns);
/* Means over samples [k0, k1) (the steady window) and the flux over times t0..t1. */
typedef struct hf_hopper_gas_means {
    double volume_flux_outlet;  /* gas volume flux up through the outlet, m^3/s */
    double p_head, p_outlet;    /* dynamic pressures under the lid and in the orifice, Pa */
    double bed_pressure_drop;   /* p_outlet - p_head, Pa */
    double hemi[HF_HEMI_N];     /* means of the hemisphere's samples (enum hf_hemi_value) */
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
/* The coupling's counters summed over the ranks (tau_min, tau_max: over all); collective. */
hf_coupling_stats hf_hopper_gas_coupling_stats(const hf_hopper_gas *hg);
/* summary.json members (after the case's own; the coupling's counters from hg->cstats, set
 * by the caller with hf_hopper_gas_coupling_stats). */
struct hf_json;
void hf_hopper_gas_summary(const hf_hopper_gas *hg, struct hf_json *j);
/* Checkpoint records "hgas.*", "gas.*" (ns samples). The coupling's "cpl.*" go with the
 * engine (the DEM and its decomposition: src/cases/hopper.c), as they hold the state of the
 * particles of one rank. */
hf_status hf_hopper_gas_save(const hf_hopper_gas *hg, size_t ns, struct hf_ckpt *ck);
hf_status hf_hopper_gas_load(hf_hopper_gas *hg, size_t ns, const struct hf_ckpt *ck,
                             hf_diag *diag);

#endif
