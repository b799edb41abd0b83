/* Shared set-up of the DEM validation tests: small systems built directly on hf_dem. */
#ifndef HF_TEST_DEM_FIXTURE_H
#define HF_TEST_DEM_FIXTURE_H

#include "dem/dem.h"

#include <math.h>
#include <string.h>

/* A simulation with no gravity, the given law, dt = fraction of the shortest contact time of
 * a particle of diameter d and density rho (pair contact, m* = m/2, or wall contact m* = m). */
static inline void fixture_init(hf_dem *s, int walls, hf_contact_law law, double dt)
{
    hf_dem_init(s, walls);
    s->law = law;
    s->g[0] = s->g[1] = s->g[2] = 0.0;
    s->dt = dt;
    s->skin = 1e-3;
    s->threads = 1;
}

static inline double sphere_mass(double d, double rho) { return rho * M_PI * d * d * d / 6.0; }

#endif
