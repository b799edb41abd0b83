/* Random sequential addition: each candidate centre is accepted when no sphere placed so far
 * lies within the exclusion distance. A cell grid of edge >= that distance means only the
 * 27 cells around the candidate need looking at. Which cells hold which sphere does not
 * change the outcome, only the cost. */
#include "cases/packing.h"

#include "core/psd.h"
#include "dem/contact.h"
#include "dem/dem.h"
#include "io/json.h"

#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

hf_status hf_rsa_init(hf_rsa *g, const double lo[3], const double hi[3], double cell, long cap,
                      double d2)
{
    memset(g, 0, sizeof *g);
    g->cell = cell;
    g->cap = cap;
    g->d2 = d2;
    size_t ncell = 1;
    for (int k = 0; k < 3; k++) {
        g->lo[k] = lo[k] - cell;
        g->n[k] = (int)ceil((hi[k] - g->lo[k]) / cell) + 2;
        ncell *= (size_t)g->n[k];
    }
    g->head = malloc(ncell * sizeof *g->head);
    g->next = malloc((size_t)(cap > 0 ? cap : 1) * sizeof *g->next);
    g->pos = malloc(3 * (size_t)(cap > 0 ? cap : 1) * sizeof *g->pos);
    if (!g->head || !g->next || !g->pos) {
        hf_rsa_free(g);
        return HF_ENOMEM;
    }
    for (size_t c = 0; c < ncell; c++)
        g->head[c] = -1;
    return HF_OK;
}

hf_status hf_rsa_init_sized(hf_rsa *g, const double lo[3], const double hi[3], double cell,
                            long cap)
{
    hf_status st = hf_rsa_init(g, lo, hi, cell, cap, 0.0);
    if (st == HF_OK && !(g->rad = malloc((size_t)(cap > 0 ? cap : 1) * sizeof *g->rad))) {
        hf_rsa_free(g);
        st = HF_ENOMEM;
    }
    return st;
}

int hf_rsa_try(hf_rsa *g, const double p[3]) { return hf_rsa_try_radius(g, p, 0.0); }

int hf_rsa_try_radius(hf_rsa *g, const double p[3], double r)
{
    if (g->placed >= g->cap)
        return 0;
    int c[3];
    for (int k = 0; k < 3; k++) {
        c[k] = (int)((p[k] - g->lo[k]) / g->cell);
        if (c[k] < 1 || c[k] > g->n[k] - 2)
            return 0; /* outside the region the grid was made for */
    }
    for (int a = c[0] - 1; a <= c[0] + 1; a++)
        for (int b = c[1] - 1; b <= c[1] + 1; b++)
            for (int z = c[2] - 1; z <= c[2] + 1; z++)
                for (long q = g->head[((size_t)z * g->n[1] + b) * g->n[0] + a]; q >= 0;
                     q = g->next[q]) {
                    const double dx = g->pos[3 * q] - p[0], dy = g->pos[3 * q + 1] - p[1],
                                 dz = g->pos[3 * q + 2] - p[2];
                    const double rs = g->rad ? 1.00005 * (r + g->rad[q]) : 0.0;
                    if (dx * dx + dy * dy + dz * dz < (g->rad ? rs * rs : g->d2))
                        return 0;
                }
    const size_t cell = ((size_t)c[2] * g->n[1] + c[1]) * g->n[0] + c[0];
    memcpy(g->pos + 3 * g->placed, p, 3 * sizeof *p);
    if (g->rad)
        g->rad[g->placed] = r;
    g->next[g->placed] = g->head[cell];
    g->head[cell] = g->placed;
    g->placed++;
    return 1;
}

void hf_rsa_free(hf_rsa *g)
{
    free(g->head);
    free(g->next);
    free(g->pos);
    free(g->rad);
    memset(g, 0, sizeof *g);
}

double hf_fill_dt_fraction(const hf_config *cfg, const hf_contact_law *law)
{
    return cfg->fill.dt_fraction > 0.0 ? cfg->fill.dt_fraction : hf_contact_dt_fraction_auto(law);
}

hf_status hf_case_hertz_laws(const hf_config *cfg, double d, double m, double d_small,
                             double rho, double v_scale,
                             double load_scale, double vref, double mod_scale,
                             hf_contact_law *pair, hf_contact_law *wall, double *youngs,
                             double *t_rayleigh, hf_diag *diag)
{
    const double nu = cfg->particles.poisson_ratio, nu_w = cfg->walls.poisson_ratio;
    const double e = cfg->particles.restitution;
    const double e_w = isnan(cfg->walls.restitution) ? e : cfg->walls.restitution;
    const double ct = cfg->particles.tangential_damping;
    const double mu_w = isnan(cfg->walls.friction) ? cfg->particles.friction : cfg->walls.friction;
    double E = cfg->particles.youngs_modulus * mod_scale;
    if (!(cfg->particles.youngs_modulus > 0.0)) {
        if (!(v_scale > 0.0) && !(load_scale > 0.0)) {
            hf_diag_error(diag, "particles.youngs_modulus = auto needs a velocity or load "
                                "scale, but the particles are at rest and gravity is zero: "
                                "give particles.youngs_modulus in Pa");
            return HF_EINVAL;
        }
        const double gamma = hf_contact_hertz_gamma(e);
        const double es = hf_contact_hertz_estar_auto(gamma, 0.25 * d, 0.5 * m,
                                                      cfg->particles.max_overlap * d, v_scale,
                                                      load_scale);
        E = 2.0 * (1.0 - nu * nu) * es; /* E* = E / (2 (1 - nu^2)) between equal spheres */
    }
    const double Ew = cfg->walls.youngs_modulus * mod_scale;
    *pair = hf_contact_law_hertz(hf_contact_hertz_estar(E, nu, E, nu),
                                 hf_contact_hertz_gstar(E, nu, E, nu), e, ct,
                                 cfg->particles.friction, vref);
    *wall = hf_contact_law_hertz(hf_contact_hertz_estar(E, nu, Ew, nu_w),
                                 hf_contact_hertz_gstar(E, nu, Ew, nu_w), e_w, ct, mu_w, vref);
    pair->mu_r = wall->mu_r = cfg->particles.rolling_friction;
    if (!isfinite(pair->gamma) || !isfinite(wall->gamma) || !isfinite(E)) {
        hf_diag_error(diag, "hertz_mindlin: no damping factor found for restitution %g (wall "
                            "%g) or no modulus (E = %g Pa)", e, e_w, E);
        return HF_EINVAL;
    }
    if (youngs)
        *youngs = E;
    if (t_rayleigh)
        *t_rayleigh = hf_contact_rayleigh_time(0.5 * d_small, rho, E, nu);
    return HF_OK;
}

double hf_case_hertz_dt(double dt_fraction, double t_hertz, double t_rayleigh, int *rayleigh)
{
    const double a = dt_fraction * t_hertz, b = 0.2 * t_rayleigh;
    *rayleigh = b < a;
    return b < a ? b : a;
}

double hf_case_dt(const hf_config *cfg, const hf_dem *s, double dt_fraction, double d,
                  double rho, int *rayleigh)
{
    const double tc = hf_dem_contact_time_min(s);
    int r = 0;
    double dt = dt_fraction * tc;
    if (hf_contact_is_hertz(&s->law)) { /* E from the pair's E* = E / (2 (1 - nu^2)) */
        const double nu = cfg->particles.poisson_ratio;
        const double E = 2.0 * (1.0 - nu * nu) * s->law.estar;
        dt = hf_case_hertz_dt(dt_fraction, tc, hf_contact_rayleigh_time(0.5 * d, rho, E, nu), &r);
    }
    if (rayleigh)
        *rayleigh = r;
    return dt;
}

hf_status hf_rsa_add_to_dem(const hf_rsa *g, hf_dem *s, double d, double rho)
{
    const double zero[3] = {0.0, 0.0, 0.0};
    hf_status st = HF_OK;
    for (long i = 0; i < g->placed && st == HF_OK; i++)
        st = hf_dem_add_particle(s, g->pos + 3 * i, zero, zero, g->rad ? 2.0 * g->rad[i] : d,
                                 rho, NULL);
    return st;
}

/* ---------------------------------------------------------------------------------------- */
/* A square column of spheres (fixed_bed, fluidised_bed)                                      */

static hf_status column_walls(const hf_config *cfg, hf_dem *s, const hf_psd *psd,
                              const double W[2], double radius, double zlid,
                              const hf_contact_law *wl, hf_diag *diag);

hf_status hf_column_setup(const hf_config *cfg, hf_dem *s, const hf_psd *psd, double rho_p,
                          const double W[2], double radius, double ztop, double zlid,
                          double *kn_out, hf_diag *diag)
{
    const double g = hf_config_gravity_magnitude(cfg);
    const double d = psd->hi; /* the largest sphere: the largest overlap at a stiffness */
    const double vp = M_PI / 6.0 * d * d * d, m = rho_p * vp;
    if (cfg->particles.contact_model == HF_CONTACT_MODEL_HERTZ_MINDLIN) {
        /* the modulus auto as the stiffness below; the contact time at the pour's impact (the
         * step, with its Rayleigh bound, is hf_case_dt's) */
        hf_contact_law wl;
        const double v = sqrt(2.0 * g * ztop);
        hf_status st = hf_case_hertz_laws(cfg, d, m, psd->lo, rho_p, v, m * g * ztop / d, v,
                                          1.0, &s->law, &wl, NULL, NULL, diag);
        if (st == HF_OK)
            st = column_walls(cfg, s, psd, W, radius, zlid, &wl, diag);
        if (kn_out)
            *kn_out = 0.0;
        return st;
    }
    /* stiffness: the overlap target at the pour's impact speed and under the bed's weight */
    const double kn = cfg->particles.stiffness > 0.0
                          ? cfg->particles.stiffness
                          : hf_contact_stiffness_auto(m, cfg->particles.max_overlap * d,
                                                      sqrt(2.0 * g * ztop), m * g * ztop / d);
    const double kt = isnan(cfg->particles.tangential_stiffness)
                          ? 2.0 / 7.0 * kn
                          : cfg->particles.tangential_stiffness;
    s->law = hf_contact_law_make(kn, kt, cfg->particles.restitution,
                                 cfg->particles.tangential_damping, cfg->particles.friction);
    const hf_contact_law wl = hf_contact_law_make(kn, kt, cfg->walls.restitution,
                                                  cfg->particles.tangential_damping,
                                                  cfg->walls.friction);
    if (kn_out)
        *kn_out = kn;
    return column_walls(cfg, s, psd, W, radius, zlid, &wl, diag);
}

/* The column's six planes (and with radius > 0 its cylinder) with the wall law wl, the kill
 * box two largest diameters outside them, gravity and the skin. */
static hf_status column_walls(const hf_config *cfg, hf_dem *s, const hf_psd *psd,
                              const double W[2], double radius, double zlid,
                              const hf_contact_law *wl, hf_diag *diag)
{
    const double d = psd->hi;
    static const char *const names[6] = {"xlo", "xhi", "ylo", "yhi", "floor", "lid"};
    for (int f = 0; f < 6; f++) {
        double pt[3] = {0.0, 0.0, 0.0}, nn[3] = {0.0, 0.0, 0.0};
        const int k = f / 2, hi = f % 2;
        pt[k] = hi ? (k < 2 ? W[k] : zlid) : 0.0;
        nn[k] = hi ? -1.0 : 1.0;
        hf_wall w = hf_wall_plane(names[f], pt, nn);
        w.law = *wl;
        hf_status st = hf_dem_add_wall(s, &w, diag);
        if (st != HF_OK)
            return st;
    }
    if (radius > 0.0) {
        hf_wall w = hf_wall_cylinder(0.5 * W[0], 0.5 * W[1], radius, 0.0, zlid);
        w.law = *wl;
        hf_status st = hf_dem_add_wall(s, &w, diag);
        if (st != HF_OK)
            return st;
    }
    for (int k = 0; k < 3; k++) {
        s->kill_lo[k] = -2.0 * d;
        s->kill_hi[k] = (k < 2 ? W[k] : zlid) + 2.0 * d;
    }
    memcpy(s->g, cfg->run.gravity, sizeof s->g);
    s->skin = cfg->run.skin * hf_psd_mass_mean(psd);
    return HF_OK;
}

/* The spheres' kinetic energy of translation, J. The pour's rest test leaves their spin out:
 * a sphere can spin in place for ever about the normal of its one frictional contact while it
 * touches only frictionless walls besides (found in a lognormal bed against walls.friction =
 * 0: one sphere in a corner spun on at about 500 rad/s and alone held the bed's mean above
 * the threshold after every sphere had stopped), and a bed is settled when its spheres no
 * longer move. */
static double translational_energy(const hf_particles *p)
{
    double e = 0.0;
    for (size_t i = 0; i < p->n; i++) {
        const double *v = p->v + 3 * i;
        e += 0.5 * p->mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    return e;
}

hf_status hf_column_pour(const hf_config *cfg, hf_dem *s, long n, const hf_psd *psd,
                         double rho_p, const double W[2], double radius, double ztop,
                         const char *who, double *settle_time, hf_diag *diag)
{
    /* random sequential addition in [0, W0] x [0, W1] x [0, ztop]; with a size distribution
     * the diameters drawn first and placed largest first (the small ones fit between them) */
    const int sized = psd->kind != HF_SIZE_MONO;
    const double d = sized ? hf_psd_mass_mean(psd) : psd->d50;
    const double rmin = 0.5 * psd->lo * 1.001, d2 = d * d * 1.0001;
    const double lo[3] = {rmin, rmin, rmin}, hi[3] = {W[0] - rmin, W[1] - rmin, ztop - rmin};
    hf_rsa grid;
    if ((sized ? hf_rsa_init_sized(&grid, lo, hi, psd->hi, n)
               : hf_rsa_init(&grid, lo, hi, d, n, d2)) != HF_OK)
        return HF_ENOMEM;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    double *dia = sized ? malloc((size_t)(n > 0 ? n : 1) * sizeof *dia) : NULL;
    if (!rng || (sized && !dia)) {
        gsl_rng_free(rng);
        free(dia);
        hf_rsa_free(&grid);
        return HF_ENOMEM;
    }
    gsl_rng_set(rng, (unsigned long)cfg->fill.seed);
    if (sized)
        hf_psd_draw_sorted(psd, rng, dia, n);
    long tries = 0;
    while (grid.placed < n && tries < 1000 * n + 100000) {
        tries++;
        const double r = 0.5 * (sized ? dia[grid.placed] : d) * 1.001;
        double p[3];
        p[0] = r + gsl_rng_uniform(rng) * (W[0] - 2.0 * r);
        p[1] = r + gsl_rng_uniform(rng) * (W[1] - 2.0 * r);
        p[2] = r + gsl_rng_uniform(rng) * (ztop - 2.0 * r);
        if (radius > 0.0 && hypot(p[0] - 0.5 * W[0], p[1] - 0.5 * W[1]) > radius - r)
            continue; /* outside the round column */
        sized ? hf_rsa_try_radius(&grid, p, 0.5 * dia[grid.placed]) : hf_rsa_try(&grid, p);
    }
    gsl_rng_free(rng);
    free(dia);
    hf_status st = HF_OK;
    if (grid.placed < n) {
        hf_diag_error(diag, "%s: placed only %ld of %ld spheres", who, grid.placed, n);
        st = HF_ECONVERGE;
    }
    if (st == HF_OK)
        st = hf_rsa_add_to_dem(&grid, s, d, rho_p);
    hf_rsa_free(&grid);
    if (st != HF_OK)
        return st;
    /* settle under gravity until the kinetic energy per sphere is below the threshold */
    const double g = hf_config_gravity_magnitude(cfg);
    const double m = rho_p * M_PI / 6.0 * d * d * d;
    s->dt = hf_case_dt(cfg, s, hf_fill_dt_fraction(cfg, &s->law), psd->lo, rho_p, NULL);
    const double tmin = 2.0 * sqrt(2.0 * ztop / g);
    const double tmax = cfg->fill.max_time > 0.0 ? cfg->fill.max_time : 30.0 * sqrt(ztop / g);
    const double thresh = cfg->fill.settle_energy * m * g * d;
    const long chunk = (long)ceil(0.01 * sqrt(d / g) / s->dt) + 1;
    for (;;) {
        st = hf_dem_run(s, chunk, diag);
        if (st != HF_OK)
            return st;
        if (s->p.n != (size_t)n) {
            hf_diag_error(diag, "%s: %ld spheres left the container while packing", who,
                          n - (long)s->p.n);
            return HF_ECONVERGE;
        }
        const double ke = translational_energy(&s->p) / (double)n;
        if (s->time >= tmin && ke < thresh)
            break;
        if (s->time > tmax) {
            hf_diag_error(diag, "%s: the packing did not settle within %g s (fill.max_time)",
                          who, tmax);
            return HF_ECONVERGE;
        }
    }
    if (settle_time)
        *settle_time = s->time;
    return HF_OK;
}

void hf_bed_diameters(const hf_particles *p, double *d_mass, double *d_sauter, double *v_mean,
                      double *d_min, double *d_max)
{
    double m[6] = {0.0, 0.0, 0.0, 0.0, INFINITY, -INFINITY}; /* n, sum d^2, d^3, d^4; min, max */
    for (size_t i = 0; i < p->n; i++) {
        const double d = 2.0 * p->radius[i], d2 = d * d;
        m[0] += 1.0;
        m[1] += d2;
        m[2] += d2 * d;
        m[3] += d2 * d2;
        m[4] = fmin(m[4], d);
        m[5] = fmax(m[5], d);
    }
    const double d = m[4];
    if (d_min)
        *d_min = m[4];
    if (d_max)
        *d_max = m[5];
    if (d == m[5]) { /* equal spheres: exactly their d and volume */
        *d_mass = *d_sauter = d;
        *v_mean = M_PI / 6.0 * d * d * d;
    } else {
        *d_mass = m[3] / m[2];
        *d_sauter = m[2] / m[1];
        *v_mean = M_PI / 6.0 * m[2] / m[0];
    }
}

void hf_case_json_sizes(hf_json *j, const char *kind_name, int kind, double d50, double spread,
                        double d_sauter, double d_min, double d_max)
{
    hf_json_string(j, "size_distribution", kind_name);
    if (kind == HF_SIZE_MONO && d_min == d_max)
        return;
    /* particle_diameter is then the bed's mass-weighted mean */
    if (kind != HF_SIZE_MONO)
        hf_json_number(j, "particle_diameter_median", d50);
    if (isfinite(d_sauter))
        hf_json_number(j, "particle_diameter_sauter", d_sauter);
    hf_json_number(j, "particle_diameter_min", d_min);
    hf_json_number(j, "particle_diameter_max", d_max);
    if (kind == HF_SIZE_UNIFORM || kind == HF_SIZE_LOGNORMAL)
        hf_json_number(j, "size_spread", spread);
}
