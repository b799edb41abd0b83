/* Internal: the box case (src/cases/box.c): particles from a CSV in an axis-aligned box whose
 * faces are solid planes or open. */
#ifndef HF_CASES_BOX_H
#define HF_CASES_BOX_H

#include "dem/dem.h"
#include "hopperflow.h"

typedef struct hf_box_info {
    long n_in;          /* particles read */
    long steps;         /* steps to run: ceil(duration / dt) */
    double kn, kt;      /* stiffnesses used, N/m */
    int kn_auto;        /* k_n came from max_overlap */
    double v_scale;     /* velocity scale of the auto stiffness, m/s */
    double load_scale;  /* load scale of the auto stiffness, N */
    double dt;          /* time step, s */
    int dt_auto;        /* dt came from dt_fraction */
    double tc;          /* shortest contact time, s */
    double skin;        /* Verlet skin, m */
} hf_box_info;

/* Build the box case of a validated configuration into s (initialised here; free it with
 * hf_dem_free even on failure). */
hf_status hf_box_setup(const hf_config *cfg, hf_dem *s, hf_box_info *info, hf_diag *diag);

#endif
