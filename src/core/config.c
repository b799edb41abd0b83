/*
 * Configuration: INI text -> validated hf_config.
 *
 * One const table lists every key: section, name, type, field, default, unit, allowed range
 * and a one-line description. Parsing, range checks, error messages, the nearest-key hint and
 * `hopperflow config` all read this table, so a new key is one line here plus its field in
 * include/hopperflow.h. The INI syntax is parsed by inih (Debian libinih); line numbers come
 * from our own line reader, since Debian's inih is built without INI_HANDLER_LINENO.
 */
#include "hopperflow.h"
#include "config_table.h"
#include "core/psd.h"

#include <ini.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define F(field) offsetof(hf_config, field)
#define INF HUGE_VAL

/* Ranges: lo/hi with inclusive flags. POS = (0, inf), NONNEG = [0, inf). */
#define POS 0.0, INF, 0, 0
#define NONNEG 0.0, INF, 1, 0
#define ANY -INF, INF, 0, 0
#define OPEN01 0.0, 1.0, 0, 0

#define FACES "xlo xhi ylo yhi zlo zhi"
#define UNIT01 0.0, 1.0, 0, 1

const hf_cfg_key hf_cfg_keys[] = {
    {"case", "type", HF_CFG_ENUM, F(case_.type), "hopper", "", ANY, 0,
     "what `hopperflow run` simulates: hopper, box, or the gas checks settling, fixed_bed, "
     "fluidised_bed",
     "hopper box settling fixed_bed fluidised_bed"},
    {"box", "lo", HF_CFG_VEC3, F(box.lo), "0 0 0", "m", ANY, 0, "lower corner x y z of the box",
     NULL},
    {"box", "hi", HF_CFG_VEC3, F(box.hi), "1 1 1", "m", ANY, 0, "upper corner x y z of the box",
     NULL},
    {"box", "walls", HF_CFG_FACES, F(box.walls), FACES, "", ANY, 0,
     "solid faces of the box (the others are open: particles leaving there are removed)", FACES},
    {"hopper", "outlet_diameter", HF_CFG_REAL, F(hopper.outlet_diameter), "1.0", "m", POS,
     HF_CFG_LENGTH, "outlet (orifice) diameter D0", NULL},
    {"hopper", "diameter", HF_CFG_REAL, F(hopper.diameter), "3.0", "m", POS, HF_CFG_LENGTH,
     "hopper (cylinder) diameter D", NULL},
    {"hopper", "fill_height", HF_CFG_REAL, F(hopper.fill_height), "6.0", "m", POS, HF_CFG_LENGTH,
     "fill height H of the packed bed", NULL},
    {"hopper", "cone_half_angle", HF_CFG_REAL, F(hopper.cone_half_angle), "90", "deg", 0.0,
     90.0, 0, 1, 0,
     "half-angle of a conical bottom from the vertical, from the outlet D0 up to the cylinder "
     "D (90: the flat base)", NULL},
    {"hopper", "beverloo_k", HF_CFG_REAL, F(hopper.beverloo_k), "1.5", "", NONNEG, 0,
     "k in the Beverloo diameter D_B = D0 - k d", NULL},
    {"hopper", "lid_height", HF_CFG_REAL_AUTO, F(hopper.lid_height), "auto", "m", POS,
     HF_CFG_LENGTH,
     "height of the closed lid above the base, or auto (1.2 fill_height, at least 4 d above it)",
     NULL},
    {"hopper", "plane_depth", HF_CFG_REAL_AUTO, F(hopper.plane_depth), "auto", "m", POS,
     HF_CFG_LENGTH,
     "depth below the outlet of the plane where the mass flow is measured, or auto (D0)", NULL},
    {"fill", "solid_fraction", HF_CFG_REAL, F(fill.solid_fraction), "0.6", "", 0.2, 0.74, 0, 0,
     0, "expected solid fraction of the settled bed, which sets the number of particles", NULL},
    {"fill", "settle_energy", HF_CFG_REAL, F(fill.settle_energy), "1e-3", "", POS, 0,
     "the bed is settled when the kinetic energy per particle (in the gas columns: of "
     "translation) is below this times m g d (d: the mass-weighted mean)", NULL},
    {"fill", "seed", HF_CFG_REAL, F(fill.seed), "1", "", 0.0, 4294967295.0, 1, 1, 0,
     "seed of the random placement (an integer)", NULL},
    {"fill", "max_time", HF_CFG_REAL_AUTO, F(fill.max_time), "auto", "s", POS, 0,
     "simulated time allowed for filling and settling, or auto (30 sqrt(H/g))", NULL},
    {"fill", "dt_fraction", HF_CFG_REAL_AUTO, F(fill.dt_fraction), "auto", "", 0.0, 0.2, 0, 1,
     0,
     "fill time step / contact time, or auto (min(0.05, 1/(8 pi zeta_t)): stable tangential "
     "damping)",
     NULL},
    {"measure", "sample_interval", HF_CFG_REAL_AUTO, F(measure.sample_interval), "auto", "s",
     POS, 0, "time between flow measurements, or auto (0.01 sqrt(D0/g), times Eq. 14 / Eq. 25 with gas)", NULL},
    {"measure", "target_error", HF_CFG_REAL, F(measure.target_error), "0.02", "", OPEN01, 0,
     "the discharge stops once the flow rate's relative standard error is below this", NULL},
    {"measure", "min_bed_height", HF_CFG_REAL_AUTO, F(measure.min_bed_height), "auto", "m", POS,
     HF_CFG_LENGTH,
     "the steady window ends when the bed is lower than this, or auto: min(D, max(D0, H/2))",
     NULL},
    {"measure", "profile_bins", HF_CFG_REAL, F(measure.profile_bins), "12", "", 2.0, 64.0, 1, 1,
     0, "rings of the outlet velocity profile (an integer)", NULL},
    {"output", "vtk", HF_CFG_ENUM, F(output.vtk), "yes", "", ANY, 0,
     "write VTK files (particles, walls, .pvd) for ParaView", "no yes"},
    {"output", "vtk_interval", HF_CFG_REAL_AUTO, F(output.vtk_interval), "auto", "s", POS, 0,
     "simulated time between VTK frames, or auto (10 sample intervals)", NULL},
    {"output", "checkpoint_interval", HF_CFG_REAL, F(output.checkpoint_interval), "300", "s",
     POS, 0, "wall-clock seconds between checkpoints", NULL},
    {"output", "plots", HF_CFG_ENUM, F(output.plots), "yes", "", ANY, 0,
     "draw the PNG pictures at the end (needs python3-matplotlib)", "no yes"},
    {"particles", "diameter", HF_CFG_REAL, F(particles.diameter), "0.0625", "m", POS,
     HF_CFG_LENGTH, "particle diameter d", NULL},
    {"particles", "density", HF_CFG_REAL, F(particles.density), "2700", "kg/m^3", POS, 0,
     "particle (solid) density rho_p", NULL},
    {"particles", "friction", HF_CFG_REAL, F(particles.friction), "0.3", "", NONNEG, 0,
     "particle-particle Coulomb friction coefficient mu", NULL},
    {"particles", "file", HF_CFG_STRING, F(particles.file), "", "", ANY, HF_CFG_PATH,
     "CSV of the initial particles, header x,y,z,vx,vy,vz,wx,wy,wz,diameter,density (SI)", NULL},
    {"particles", "stiffness", HF_CFG_REAL_AUTO, F(particles.stiffness), "auto", "N/m", POS, 0,
     "normal spring stiffness k_n, or auto (from max_overlap and the case's velocity and load)",
     NULL},
    {"particles", "tangential_stiffness", HF_CFG_REAL, F(particles.tangential_stiffness), NULL,
     "N/m", POS, HF_CFG_OPTIONAL, "tangential spring stiffness k_t; default 2/7 of k_n", NULL},
    {"particles", "restitution", HF_CFG_REAL, F(particles.restitution), "0.5", "", UNIT01, 0,
     "normal coefficient of restitution e (sets the dashpot C_n)", NULL},
    {"particles", "tangential_damping", HF_CFG_REAL, F(particles.tangential_damping), "1", "",
     NONNEG, 0, "tangential dashpot C_t as a fraction of C_n", NULL},
    {"particles", "max_overlap", HF_CFG_REAL, F(particles.max_overlap), "0.001", "", OPEN01, 0,
     "target largest overlap as a fraction of d, for stiffness = auto", NULL},
    {"particles", "rolling_friction", HF_CFG_REAL, F(particles.rolling_friction), "0", "", NONNEG,
     0, "rolling friction mu_r (torque mu_r R* |F_n| against rolling; 0: none, as the paper)",
     NULL},
    {"particles", "size_distribution", HF_CFG_ENUM, F(particles.size_distribution), "mono", "",
     ANY, 0,
     "particle sizes: mono (all particles.diameter), uniform or lognormal by mass about the "
     "mass-median particles.diameter (width size_spread), or table (particles.size_table)",
     "mono uniform lognormal table"},
    {"particles", "size_spread", HF_CFG_REAL, F(particles.size_spread), "0.15", "", OPEN01, 0,
     "width of the distribution: uniform, half-width over the median; lognormal, the standard "
     "deviation of ln d (truncated at 3)",
     NULL},
    {"particles", "size_table", HF_CFG_STRING, F(particles.size_table), "", "", ANY,
     HF_CFG_PATH,
     "CSV of size classes, header diameter,mass_fraction (m at scale 1; fractions normalised), "
     "for size_distribution = table",
     NULL},
    {"particles", "contact_model", HF_CFG_ENUM, F(particles.contact_model), "linear", "", ANY,
     0,
     "contact law: linear (the paper's spring-dashpot, stiffness in N/m) or hertz_mindlin "
     "(Hertz normal, Mindlin tangential, from youngs_modulus and poisson_ratio)",
     "linear hertz_mindlin"},
    {"particles", "youngs_modulus", HF_CFG_REAL_AUTO, F(particles.youngs_modulus), "auto", "Pa",
     POS, 0,
     "Young's modulus E of the particles for hertz_mindlin, or auto (from max_overlap and the "
     "case's velocity and load); the hopper takes it at scale 1 and scales it with run.scale",
     NULL},
    {"particles", "poisson_ratio", HF_CFG_REAL, F(particles.poisson_ratio), "0.25", "", 0.0, 0.5,
     1, 1, 0, "Poisson's ratio nu of the particles for hertz_mindlin", NULL},
    {"walls", "youngs_modulus", HF_CFG_REAL, F(walls.youngs_modulus), "2.1e11", "Pa", POS, 0,
     "Young's modulus of the walls for hertz_mindlin (default steel; the hopper scales it as "
     "particles.youngs_modulus)",
     NULL},
    {"walls", "poisson_ratio", HF_CFG_REAL, F(walls.poisson_ratio), "0.3", "", 0.0, 0.5, 1, 1,
     0, "Poisson's ratio of the walls for hertz_mindlin (default steel)", NULL},
    {"walls", "friction", HF_CFG_REAL, F(walls.friction), NULL, "", NONNEG, HF_CFG_OPTIONAL,
     "particle-wall Coulomb friction; default particles.friction", NULL},
    {"walls", "restitution", HF_CFG_REAL, F(walls.restitution), NULL, "", UNIT01,
     HF_CFG_OPTIONAL, "particle-wall restitution; default particles.restitution", NULL},
    {"gas", "viscosity", HF_CFG_REAL, F(gas.viscosity), "1.8e-5", "Pa s", POS, 0,
     "dynamic viscosity eta", NULL},
    {"gas", "density", HF_CFG_REAL, F(gas.density), "1.2", "kg/m^3", POS, 0, "gas density rho_g", NULL},
    {"gas", "enabled", HF_CFG_ENUM, F(gas.enabled), "no", "", ANY, 0,
     "interstitial gas on (yes) or vacuum (no); settling and fixed_bed always use the gas",
     "no yes"},
    {"gas", "pressure_gradient_force", HF_CFG_ENUM, F(gas.pressure_gradient_force), "yes", "",
     ANY, 0, "the force -V grad p on each particle (Eq. 33); no: drag alone (for studies)",
     "no yes"},
    {"gas", "rotational_drag", HF_CFG_ENUM, F(gas.rotational_drag), "yes", "", ANY, 0,
     "the gas's torque on spinning particles (Eq. 38)", "no yes"},
    {"gas", "drag", HF_CFG_ENUM, F(gas.drag), "difelice", "", ANY, 0,
     "drag law: difelice (superficial Re, Holzer C_d), difelice_paper (as printed: interstitial "
     "Re, C_d = 27/Re + 0.42), stokes (Eq. 15)",
     "difelice difelice_paper stokes"},
    {"gas", "solve", HF_CFG_ENUM, F(gas.solve), "yes", "", ANY, 0,
     "solve the gas, or no: hold it at rest (no gas step, no pressure gradient; the theory's "
     "alpha = 0)",
     "no yes"},
    {"gas", "cell_size", HF_CFG_REAL_AUTO, F(gas.cell_size), "auto", "m", POS, HF_CFG_LENGTH,
     "side of the cubic gas cells, or auto (3.2 particles.diameter, the paper's grid; settling: 160)", NULL},
    {"gas", "steps_per_gas_step", HF_CFG_REAL_AUTO, F(gas.steps_per_gas_step), "auto", "", 1.0,
     1e9, 1, 1, 0, "DEM steps per gas step (an integer), or auto (from the gas's stable dt)",
     NULL},
    {"gas", "force_interval", HF_CFG_REAL_AUTO, F(gas.force_interval), "auto", "", 1.0, 1e6, 1,
     1, 0,
     "DEM steps a particle's gas force is held (an integer; 1: every step), or auto (1/20 of "
     "the drag relaxation and cell-crossing times)",
     NULL},
    {"gas", "superficial_velocity", HF_CFG_REAL, F(gas.superficial_velocity), "0.01", "m/s",
     POS, 0, "fixed_bed, fluidised_bed: superficial gas velocity U up through the bed", NULL},
    {"gas", "pressure", HF_CFG_REAL, F(gas.pressure), "0", "Pa", ANY, 0,
     "gauge pressure at the open boundary (incompressible gas: only differences act)", NULL},
    {"gas", "depth_below", HF_CFG_REAL_AUTO, F(gas.depth_below), "auto", "m", POS,
     HF_CFG_LENGTH,
     "hopper: depth of the gas domain under the base, to its open bottom, or auto (6 D0, the "
     "paper's grid)", NULL},
    {"gas", "solver_tolerance", HF_CFG_REAL, F(gas.solver_tolerance), "1e-8", "", OPEN01, 0,
     "pressure solve: relative residual |b - A p| / |b| reached every gas step", NULL},
    {"gas", "pressure_solver", HF_CFG_ENUM, F(gas.pressure_solver), "auto", "", ANY, 0,
     "pressure solve: multigrid (our CG with a geometric multigrid V-cycle, every rank the "
     "whole grid), hypre (hypre's structured-grid CG with PFMG, the grid's planes split over "
     "the ranks) or auto (multigrid on one or two ranks, hypre on three or more, where it is "
     "the faster); the same operator and residual, docs/gas.md",
     "multigrid hypre auto"},
    {"fluidised_bed", "velocities", HF_CFG_LIST, F(fluidised_bed.velocities), "", "m/s", POS,
     0, "a ramp of superficial velocities, rising then falling; empty: "
     "gas.superficial_velocity alone", NULL},
    {"fluidised_bed", "stage_time", HF_CFG_REAL_AUTO, F(fluidised_bed.stage_time), "auto", "s",
     POS, 0, "shortest time at each velocity, or auto (40 sqrt(H/g), H the packed bed)",
     NULL},
    {"fluidised_bed", "target_error", HF_CFG_REAL, F(fluidised_bed.target_error), "0.005", "",
     OPEN01, 0, "hold a velocity (up to 4 stage_time) until the pressure drop's relative "
     "error is below this", NULL},
    {"fluidised_bed", "column_height", HF_CFG_REAL_AUTO, F(fluidised_bed.column_height), "auto",
     "m", POS, HF_CFG_LENGTH, "height of the column's lid, or auto (3 x the packed bed)",
     NULL},
    {"fluidised_bed", "gas_walls", HF_CFG_ENUM, F(fluidised_bed.gas_walls), "slip", "", ANY, 0,
     "the column's side walls for the gas: slip, or wall (no slip: many cells across)",
     "wall slip"},
    {"fluidised_bed", "column", HF_CFG_ENUM, F(fluidised_bed.column), "square", "", ANY, 0,
     "the cross-section: square ([box] x and y), or cylinder (diameter the [box] x width, "
     "auto 8 cells)", "square cylinder"},
    {"run", "scale", HF_CFG_REAL, F(run.scale), "1.0", "", POS, 0,
     "scale factor s multiplying every length (Table I)", NULL},
    {"run", "gravity", HF_CFG_GRAVITY, F(run.gravity), "0 0 -9.8", "m/s^2", ANY, 0,
     "gravity vector gx gy gz, or one number: its magnitude g, pointing along -z", NULL},
    {"run", "duration", HF_CFG_REAL_AUTO, F(run.duration), "auto", "s", POS, 0,
     "simulated time (hopper: of the discharge at most), or auto (hopper only)",
     NULL},
    {"run", "max_steps", HF_CFG_REAL_AUTO, F(run.max_steps), "auto", "", 1.0, 1e15, 1, 1, 0,
     "hopper: DEM steps of the discharge after which it ends, at the next sample, with the "
     "error it reached; auto: no limit",
     NULL},
    {"run", "dt", HF_CFG_REAL_AUTO, F(run.dt), "auto", "s", POS, 0,
     "DEM time step, or auto (dt_fraction of the shortest contact time)", NULL},
    {"run", "dt_fraction", HF_CFG_REAL_AUTO, F(run.dt_fraction), "auto", "", 0.0, 1.0, 0, 1, 0,
     "auto time step as a fraction of the contact time t_c of the smallest particle, or auto "
     "(as fill.dt_fraction: min(0.05, 1/(8 pi zeta_t)), t_c/20 at e = 0.5)",
     NULL},
    {"run", "skin", HF_CFG_REAL, F(run.skin), "0.1", "", POS, 0,
     "Verlet neighbour-list skin as a fraction of the largest particle diameter", NULL},
    {"run", "overlap_limit", HF_CFG_REAL_AUTO, F(run.overlap_limit), "auto", "", UNIT01, 0,
     "box and hopper: a contact overlapping more than this fraction of the smaller diameter "
     "stops the run as a blow-up (the state written, the last checkpoint kept); auto: "
     "the larger of 0.05 and 20 particles.max_overlap (a fill's impacts reach 5-6 times it)",
     NULL},
    {"run", "speed_limit", HF_CFG_REAL_AUTO, F(run.speed_limit), "auto", "m/s", POS, 0,
     "box and hopper: a particle faster than this stops the run as a blow-up; auto: 10 times "
     "the case's largest physical speed (the fall from the top, or the initial speeds)", NULL},
    {"theory", "voidage", HF_CFG_REAL, F(theory.voidage), "0.44", "", OPEN01, 0,
     "eps_b, gas volume fraction in the free-fall region", NULL},
    {"theory", "alpha", HF_CFG_REAL, F(theory.alpha), "-1", "", ANY, 0,
     "ratio of gas to solid volume flow in the gas law, Eq. (19); -1 for a closed hopper", NULL},
    {"theory", "carman_kozeny", HF_CFG_REAL, F(theory.carman_kozeny), "180", "", POS, 0,
     "Carman-Kozeny constant K (Crewdson, Altenkirch)", NULL},
    {"theory", "cone_angle", HF_CFG_REAL, F(theory.cone_angle), "45", "degrees", 0.0, 90.0, 0, 1,
     0, "angle beta of the stagnant zone from the vertical (Crewdson, Altenkirch)", NULL},
    {"theory", "compressibility", HF_CFG_REAL, F(theory.compressibility), "0.025", "", NONNEG, 0,
     "Crewdson's compressibility index c", NULL},
    {"theory", "bulk_density", HF_CFG_REAL, F(theory.bulk_density), NULL, "kg/m^3", POS,
     HF_CFG_OPTIONAL,
     "bulk density rho_b in the free-fall region; default (1 - voidage) * particles.density", NULL},
    {"theory", "beverloo_c", HF_CFG_REAL, F(theory.beverloo_c), "0.62831853071795865", "", POS,
     0, "Beverloo constant C in Eq. (1); pi/5 from Eq. (14)", NULL},
};
const size_t hf_cfg_n_keys = sizeof hf_cfg_keys / sizeof hf_cfg_keys[0];

_Static_assert(sizeof hf_cfg_keys / sizeof hf_cfg_keys[0] <= HF_CONFIG_MAX_KEYS,
               "raise HF_CONFIG_MAX_KEYS");

/* ------------------------------------------------------------------------------------------ */

static double *real_field(hf_config *cfg, const hf_cfg_key *k)
{
    return (double *)((char *)cfg + k->offset);
}

const hf_cfg_key *hf_cfg_find(const char *section, const char *key)
{
    for (size_t i = 0; i < hf_cfg_n_keys; i++)
        if (!strcmp(hf_cfg_keys[i].section, section) && !strcmp(hf_cfg_keys[i].key, key))
            return &hf_cfg_keys[i];
    return NULL;
}

static size_t key_index(const hf_cfg_key *k) { return (size_t)(k - hf_cfg_keys); }

void hf_cfg_range_text(const hf_cfg_key *k, char *buf, size_t n)
{
    char lo[32], hi[32];
    if (isinf(k->lo))
        snprintf(lo, sizeof lo, "-inf");
    else
        snprintf(lo, sizeof lo, "%g", k->lo);
    if (isinf(k->hi))
        snprintf(hi, sizeof hi, "inf");
    else
        snprintf(hi, sizeof hi, "%g", k->hi);
    snprintf(buf, n, "%c%s, %s%c%s%s", k->lo_incl ? '[' : '(', lo, hi, k->hi_incl ? ']' : ')',
             k->unit[0] ? " " : "", k->unit);
}

/* Levenshtein distance, for "did you mean". */
static size_t edit_distance(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    if (na > 63 || nb > 63)
        return 64;
    size_t row[64];
    for (size_t j = 0; j <= nb; j++)
        row[j] = j;
    for (size_t i = 1; i <= na; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= nb; j++) {
            size_t up = row[j];
            size_t best = diag + (a[i - 1] != b[j - 1]);
            if (row[j] + 1 < best)
                best = row[j] + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[nb];
}

/* The nearest "section.key" to the unknown pair, or NULL when none is close. */
static void nearest_key(const char *section, const char *key, char *out, size_t n)
{
    char want[160], cand[160];
    snprintf(want, sizeof want, "%s.%s", section, key);
    size_t best = (size_t)-1;
    out[0] = '\0';
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        snprintf(cand, sizeof cand, "%s.%s", hf_cfg_keys[i].section, hf_cfg_keys[i].key);
        size_t dist = edit_distance(want, cand);
        /* a key that exists under another section is a near miss too */
        if (!strcmp(hf_cfg_keys[i].key, key) && dist > 1)
            dist = 1;
        if (dist < best) {
            best = dist;
            snprintf(out, n, "%s", cand);
        }
    }
    size_t limit = strlen(want) / 3 > 2 ? strlen(want) / 3 : 2;
    if (best > limit)
        out[0] = '\0';
}

static int section_known(const char *section)
{
    for (size_t i = 0; i < hf_cfg_n_keys; i++)
        if (!strcmp(hf_cfg_keys[i].section, section))
            return 1;
    return 0;
}

/* Parse a real number that fills the whole string (surrounding blanks allowed). */
int hf_cfg_parse_real(const char *s, double *out)
{
    char *end;
    while (*s == ' ' || *s == '\t')
        s++;
    if (!*s)
        return 0;
    double v = strtod(s, &end);
    while (*end == ' ' || *end == '\t')
        end++;
    if (*end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

static int in_range(const hf_cfg_key *k, double v)
{
    if (k->lo_incl ? v < k->lo : v <= k->lo)
        return 0;
    if (k->hi_incl ? v > k->hi : v >= k->hi)
        return 0;
    return 1;
}

/* Split text into blank-separated words (at most max); returns the count, max + 1 if more,
 * or -1 when a word is longer than 63 characters (it would not fit: refused, not cut). */
static int split_words(const char *text, char words[][64], int max)
{
    int n = 0;
    const char *p = text;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == ',')
            p++;
        if (!*p)
            return n;
        if (n == max)
            return max + 1;
        size_t len = strcspn(p, " \t,");
        if (len > 63)
            return -1;
        memcpy(words[n], p, len);
        words[n][len] = '\0';
        n++;
        p += strcspn(p, " \t,");
    }
}

/* Index of word in the blank-separated list, or -1. */
static int choice_index(const char *choices, const char *word)
{
    char list[256], *save = NULL;
    snprintf(list, sizeof list, "%s", choices);
    int i = 0;
    for (char *t = strtok_r(list, " ", &save); t; t = strtok_r(NULL, " ", &save), i++)
        if (!strcmp(t, word))
            return i;
    return -1;
}

static int is_auto(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t'))
        n--;
    return n == 4 && !strncmp(s, "auto", 4);
}

/* Parse text for key k into cfg. Returns 0 on success, 1 when the text has the wrong form and
 * 2 when a number is out of range; *bad receives the offending word. base_dir: directory that
 * relative paths are relative to ("" for the working directory). */
static int parse_value(hf_config *cfg, const hf_cfg_key *k, const char *value,
                       const char *base_dir, char *bad, size_t nbad)
{
    void *field = (char *)cfg + k->offset;
    snprintf(bad, nbad, "%s", value);
    switch (k->type) {
    case HF_CFG_REAL: {
        double v;
        if (!hf_cfg_parse_real(value, &v))
            return 1;
        if (!in_range(k, v))
            return 2;
        *(double *)field = v;
        return 0;
    }
    case HF_CFG_REAL_AUTO: {
        double v;
        if (is_auto(value)) {
            *(double *)field = 0.0;
            return 0;
        }
        if (!hf_cfg_parse_real(value, &v))
            return 1;
        if (!in_range(k, v))
            return 2;
        *(double *)field = v;
        return 0;
    }
    case HF_CFG_VEC3:
    case HF_CFG_GRAVITY: {
        char w[4][64];
        int n = split_words(value, w, 3);
        double v[3];
        if (k->type == HF_CFG_GRAVITY && n == 1) {
            if (!hf_cfg_parse_real(w[0], &v[0]))
                return 1;
            if (v[0] < 0.0) /* a magnitude */
                return 2;
            double *g = field;
            g[0] = g[1] = 0.0;
            g[2] = -v[0];
            return 0;
        }
        if (n != 3)
            return 1;
        for (int i = 0; i < 3; i++) {
            if (!hf_cfg_parse_real(w[i], &v[i])) {
                snprintf(bad, nbad, "%.63s", w[i]);
                return 1;
            }
            if (!in_range(k, v[i])) {
                snprintf(bad, nbad, "%.63s", w[i]);
                return 2;
            }
        }
        memcpy(field, v, sizeof v);
        return 0;
    }
    case HF_CFG_STRING: {
        char *dst = field;
        while (*value == ' ' || *value == '\t')
            value++;
        if ((k->flags & HF_CFG_PATH) && value[0] && value[0] != '/' && base_dir && base_dir[0]) {
            if ((size_t)snprintf(dst, HF_CONFIG_STR, "%s/%s", base_dir, value) >= HF_CONFIG_STR)
                return 1;
        } else if ((size_t)snprintf(dst, HF_CONFIG_STR, "%s", value) >= HF_CONFIG_STR) {
            return 1;
        }
        return 0;
    }
    case HF_CFG_ENUM: {
        char w[2][64];
        if (split_words(value, w, 1) != 1)
            return 1;
        int i = choice_index(k->choices, w[0]);
        /* other spellings of a value */
        if (i < 0 && !strcmp(w[0], "fluidized_bed"))
            i = choice_index(k->choices, "fluidised_bed");
        /* the usual spellings of a switch */
        static const char *const other[] = {"false true", "off on", "0 1"};
        for (int o = 0; i < 0 && o < 3 && !strcmp(k->choices, "no yes"); o++)
            i = choice_index(other[o], w[0]);
        if (i < 0)
            return 1;
        *(int *)field = i;
        return 0;
    }
    case HF_CFG_LIST: {
        char w[HF_CONFIG_LIST_MAX + 1][64];
        int n = split_words(value, w, HF_CONFIG_LIST_MAX);
        if (n > HF_CONFIG_LIST_MAX || n < 0) {
            if (n < 0)
                snprintf(bad, nbad, "a value longer than 63 characters");
            else
                snprintf(bad, nbad, "more than %d values", HF_CONFIG_LIST_MAX);
            return 1;
        }
        hf_real_list l;
        l.n = n;
        for (int i = 0; i < n; i++) {
            if (!hf_cfg_parse_real(w[i], &l.v[i])) {
                snprintf(bad, nbad, "%.63s", w[i]);
                return 1;
            }
            if (!in_range(k, l.v[i])) {
                snprintf(bad, nbad, "%.63s", w[i]);
                return 2;
            }
        }
        for (int i = n; i < HF_CONFIG_LIST_MAX; i++)
            l.v[i] = 0.0;
        memcpy(field, &l, sizeof l);
        return 0;
    }
    case HF_CFG_FACES: {
        char w[8][64];
        int n = split_words(value, w, 7);
        if (n > 7 || n < 0)
            return 1;
        unsigned mask = 0;
        if (n == 1 && !strcmp(w[0], "none")) {
            *(unsigned *)field = 0;
            return 0;
        }
        for (int i = 0; i < n; i++) {
            int c = choice_index(k->choices, w[i]);
            if (c < 0) {
                snprintf(bad, nbad, "%.63s", w[i]);
                return 1;
            }
            mask |= 1u << c;
        }
        *(unsigned *)field = mask;
        return 0;
    }
    }
    return 1;
}

/* What a key expects, for error messages. */
static void expected_text(const hf_cfg_key *k, char *buf, size_t n)
{
    char range[96];
    hf_cfg_range_text(k, range, sizeof range);
    switch (k->type) {
    case HF_CFG_REAL:
        snprintf(buf, n, "a real number in %s", range);
        break;
    case HF_CFG_REAL_AUTO:
        snprintf(buf, n, "auto or a real number in %s", range);
        break;
    case HF_CFG_VEC3:
        snprintf(buf, n, "three real numbers x y z%s%s", k->unit[0] ? ", " : "", k->unit);
        break;
    case HF_CFG_GRAVITY:
        snprintf(buf, n, "three real numbers gx gy gz, or one magnitude >= 0 (along -z)%s%s",
                 k->unit[0] ? ", " : "", k->unit);
        break;
    case HF_CFG_STRING:
        snprintf(buf, n, "a text of at most %d characters", HF_CONFIG_STR - 1);
        break;
    case HF_CFG_ENUM:
        snprintf(buf, n, "one of: %s%s", k->choices,
                 strcmp(k->choices, "no yes") ? "" : " (or false true, off on, 0 1)");
        break;
    case HF_CFG_FACES:
        snprintf(buf, n, "a list of faces from: %s, or none", k->choices);
        break;
    case HF_CFG_LIST:
        snprintf(buf, n, "a list of at most %d real numbers, each in %s", HF_CONFIG_LIST_MAX,
                 range);
        break;
    }
}

/* Set one key from its text; on failure append an error naming origin, key, value, range. */
static hf_status assign(hf_config *cfg, const char *section, const char *key, const char *value,
                        const char *origin, const char *base_dir, hf_diag *diag)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    if (!k) {
        char hint[160];
        if (!section_known(section)) {
            nearest_key(section, key, hint, sizeof hint);
            hf_diag_error(diag, "%s: unknown section [%s] (key %s = %s)%s%s%s", origin, section,
                          key, value, hint[0] ? "; did you mean " : "", hint,
                          hint[0] ? "?" : "");
        } else {
            nearest_key(section, key, hint, sizeof hint);
            hf_diag_error(diag, "%s: unknown key '%s' in section [%s] (value %s)%s%s%s", origin,
                          key, section, value, hint[0] ? "; did you mean " : "", hint,
                          hint[0] ? "?" : "");
        }
        return HF_EINVAL;
    }
    char range[96], bad[256], expected[256];
    hf_cfg_range_text(k, range, sizeof range);
    expected_text(k, expected, sizeof expected);
    int rc = parse_value(cfg, k, value, base_dir, bad, sizeof bad);
    if (rc == 1) {
        if (k->type == HF_CFG_REAL)
            hf_diag_error(diag, "%s: %s.%s = '%s' is not a number (expected a real number in %s)",
                          origin, section, key, value, range);
        else if (strcmp(bad, value))
            hf_diag_error(diag, "%s: %s.%s = '%s': '%s' is not valid (expected %s)", origin,
                          section, key, value, bad, expected);
        else
            hf_diag_error(diag, "%s: %s.%s = '%s' is not valid (expected %s)", origin, section,
                          key, value, expected);
        return HF_EINVAL;
    }
    if (rc == 2) {
        if (k->type == HF_CFG_GRAVITY && !strcmp(bad, value))
            hf_diag_error(diag, "%s: %s.%s = %s is out of range: a magnitude must be >= 0 (%s)",
                          origin, section, key, value, k->doc);
        else if (strcmp(bad, value))
            hf_diag_error(diag, "%s: %s.%s = %s is out of range: component %s, allowed %s (%s)",
                          origin, section, key, value, bad, range, k->doc);
        else
            hf_diag_error(diag, "%s: %s.%s = %s is out of range: allowed %s (%s)", origin,
                          section, key, value, range, k->doc);
        return HF_EINVAL;
    }
    size_t i = key_index(k);
    snprintf(cfg->origins[i].where, sizeof cfg->origins[i].where, "%s", origin);
    return HF_OK;
}

void hf_config_init(hf_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        const hf_cfg_key *k = &hf_cfg_keys[i];
        char bad[256];
        if (!k->def) {
            /* optional, derived later: NAN marks "not given" (real keys only) */
            if (k->type == HF_CFG_REAL || k->type == HF_CFG_REAL_AUTO)
                *real_field(cfg, k) = NAN;
            continue;
        }
        if (parse_value(cfg, k, k->def, NULL, bad, sizeof bad) != 0 &&
            (k->type == HF_CFG_REAL || k->type == HF_CFG_REAL_AUTO))
            *real_field(cfg, k) = NAN; /* a table bug; the unit test of the table catches it */
    }
}

double hf_config_gravity_magnitude(const hf_config *cfg)
{
    const double *g = cfg->run.gravity;
    return sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
}

int hf_config_is_set(const hf_config *cfg, const char *section, const char *key)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    return k && cfg->origins[key_index(k)].where[0] != '\0';
}

double hf_config_length(const hf_config *cfg, double value) { return value * cfg->run.scale; }

/* ------------------------------------------------------------------------------------------ */
/* Files                                                                                      */

typedef struct reader_state {
    FILE *f;
    int line;      /* number of the line last read */
    int long_line; /* first line longer than the parser's limit, 0 if none */
} reader_state;

static char *read_line(char *buf, int n, void *stream)
{
    reader_state *st = stream;
    char *r = fgets(buf, n, st->f);
    if (!r)
        return NULL;
    st->line++;
    size_t len = strlen(buf);
    if (len == (size_t)n - 1 && buf[len - 1] != '\n') {
        int c;
        while ((c = fgetc(st->f)) != EOF && c != '\n')
            ;
        if (!st->long_line)
            st->long_line = st->line;
    }
    return r;
}

typedef struct load_state {
    hf_config *cfg;
    hf_diag *diag;
    reader_state *reader;
    const char *path;
    char base_dir[HF_CONFIG_STR]; /* directory of the file: relative paths start there */
    int failed;
} load_state;

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    load_state *ls = user;
    char origin[256], val[256];
    snprintf(origin, sizeof origin, "%s:%d", ls->path, ls->reader->line);
    /* allow "key = value   # comment" as well as inih's ';' comments */
    snprintf(val, sizeof val, "%s", value);
    for (char *p = val; *p; p++)
        if (*p == '#' && (p == val || p[-1] == ' ' || p[-1] == '\t')) {
            *p = '\0';
            break;
        }
    for (size_t n = strlen(val); n && (val[n - 1] == ' ' || val[n - 1] == '\t'); n--)
        val[n - 1] = '\0';

    const hf_cfg_key *k = hf_cfg_find(section, name);
    if (k) {
        const char *prev = ls->cfg->origins[key_index(k)].where;
        size_t plen = strlen(ls->path);
        if (!strncmp(prev, ls->path, plen) && prev[plen] == ':')
            hf_diag_warning(ls->diag, "%s: %s.%s given again (first at %s); the later value wins",
                            origin, section, name, prev);
    }
    if (assign(ls->cfg, section, name, val, origin, ls->base_dir, ls->diag) != HF_OK)
        ls->failed = 1;
    return 1; /* keep going: report every error of the file at once */
}

/* Parse an open stream named `name` (for messages); relative paths resolve against base. */
static hf_status load_stream(hf_config *cfg, FILE *f, const char *name, const char *base,
                             hf_diag *diag)
{
    reader_state rs = {f, 0, 0};
    load_state ls = {cfg, diag, &rs, name, "", 0};
    snprintf(ls.base_dir, sizeof ls.base_dir, "%s", base);
    int rc = ini_parse_stream(read_line, &rs, on_key, &ls);
    if (rs.long_line) {
        hf_diag_error(diag, "%s:%d: line longer than %d characters", name, rs.long_line,
                      INI_MAX_LINE - 1);
        ls.failed = 1;
    } else if (rc > 0) {
        hf_diag_error(diag,
                      "%s:%d: malformed line (expected '[section]', 'key = value' or a comment)",
                      name, rc);
        ls.failed = 1;
    } else if (rc < 0) {
        hf_diag_error(diag, "%s: cannot read the configuration file", name);
        return HF_EIO;
    }
    snprintf(cfg->file, sizeof cfg->file, "%s", name);
    return ls.failed ? HF_EINVAL : HF_OK;
}

hf_status hf_config_load_file(hf_config *cfg, const char *path, hf_diag *diag)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        hf_diag_error(diag, "%s: cannot open the configuration file", path);
        return HF_EIO;
    }
    char base[HF_CONFIG_STR] = "";
    const char *slash = strrchr(path, '/');
    if (slash)
        snprintf(base, sizeof base, "%.*s", (int)(slash - path + (slash == path)), path);
    hf_status st = load_stream(cfg, f, path, base, diag);
    fclose(f);
    return st;
}

hf_status hf_config_load_text(hf_config *cfg, const char *name, const char *text, hf_diag *diag)
{
    FILE *f = fmemopen((void *)text, strlen(text), "r");
    if (!f) {
        hf_diag_error(diag, "%s: cannot read the embedded configuration", name);
        return HF_EIO;
    }
    hf_status st = load_stream(cfg, f, name, "", diag);
    fclose(f);
    return st;
}

hf_status hf_config_set(hf_config *cfg, const char *assignment, const char *origin, hf_diag *diag)
{
    char buf[512];
    if ((size_t)snprintf(buf, sizeof buf, "%s", assignment) >= sizeof buf) {
        hf_diag_error(diag, "%s %.40s...: longer than %zu characters", origin, assignment,
                      sizeof buf - 1);
        return HF_EINVAL;
    }
    char *eq = strchr(buf, '=');
    char *dot = strchr(buf, '.');
    if (!eq || !dot || dot > eq || dot == buf || eq == dot + 1) {
        hf_diag_error(diag, "%s %s: expected section.key=value", origin, assignment);
        return HF_EINVAL;
    }
    *eq = '\0';
    *dot = '\0';
    char where[600];
    snprintf(where, sizeof where, "%s %s", origin, assignment);
    /* trim blanks around the key and the value */
    char *key = dot + 1, *value = eq + 1;
    while (*value == ' ')
        value++;
    for (size_t n = strlen(key); n && key[n - 1] == ' '; n--)
        key[n - 1] = '\0';
    return assign(cfg, buf, key, value, where, NULL, diag);
}

/* ------------------------------------------------------------------------------------------ */
/* Cross-key validation                                                                       */

static const char *origin_of(const hf_config *cfg, const char *section, const char *key)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    const char *w = k ? cfg->origins[key_index(k)].where : "";
    return w[0] ? w : "default";
}

hf_status hf_config_validate(hf_config *cfg, hf_diag *diag)
{
    int bad = 0;
    const double D0 = cfg->hopper.outlet_diameter, D = cfg->hopper.diameter;
    const double H = cfg->hopper.fill_height, d = cfg->particles.diameter;
    const double kb = cfg->hopper.beverloo_k, s = cfg->run.scale;

    if (D0 <= kb * d) {
        hf_diag_error(diag,
                      "hopper.outlet_diameter = %g m (%s) must exceed hopper.beverloo_k * "
                      "particles.diameter = %g * %g = %g m (%s): the Beverloo diameter "
                      "D_B = D0 - k d must be positive",
                      D0, origin_of(cfg, "hopper", "outlet_diameter"), kb, d, kb * d,
                      origin_of(cfg, "particles", "diameter"));
        bad = 1;
    }
    if (D <= D0) {
        hf_diag_error(diag,
                      "hopper.diameter = %g m (%s) must exceed hopper.outlet_diameter = %g m (%s)",
                      D, origin_of(cfg, "hopper", "diameter"), D0,
                      origin_of(cfg, "hopper", "outlet_diameter"));
        bad = 1;
    }
    /* the gas law needs a positive viscous time scale, Eq. (19) */
    const double eps = cfg->theory.voidage, alpha = cfg->theory.alpha;
    const double factor = 1.0 - alpha * (1.0 - eps) / eps;
    if (factor <= 0.0) {
        hf_diag_error(diag,
                      "theory.alpha = %g (%s) with theory.voidage = %g gives 1 - alpha (1 - eps)/eps "
                      "= %g <= 0, so tau_eta of Eq. (19) is not positive; allowed alpha < eps/(1 - "
                      "eps) = %g",
                      alpha, origin_of(cfg, "theory", "alpha"), eps, factor, eps / (1.0 - eps));
        bad = 1;
    }
    /* bulk density and voidage: derive the one not given from the other */
    const int rho_set = hf_config_is_set(cfg, "theory", "bulk_density");
    const int eps_set = hf_config_is_set(cfg, "theory", "voidage");
    const double rho_p = cfg->particles.density;
    if (!rho_set) {
        cfg->theory.bulk_density = (1.0 - eps) * rho_p;
    } else if (cfg->theory.bulk_density >= rho_p) {
        hf_diag_error(diag,
                      "theory.bulk_density = %g kg/m^3 (%s) must be below particles.density = %g "
                      "kg/m^3 (a solid fraction below 1)",
                      cfg->theory.bulk_density, origin_of(cfg, "theory", "bulk_density"), rho_p);
        bad = 1;
    } else if (!eps_set) {
        cfg->theory.voidage = 1.0 - cfg->theory.bulk_density / rho_p;
    } else {
        double implied = (1.0 - eps) * rho_p;
        if (fabs(cfg->theory.bulk_density - implied) > 1e-6 * implied)
            hf_diag_warning(diag,
                            "theory.bulk_density = %g kg/m^3 and theory.voidage = %g (solid "
                            "fraction times particle density gives %g kg/m^3) disagree; rho_b is "
                            "used as the prefactor and eps_b in the drag time scale",
                            cfg->theory.bulk_density, eps, implied);
    }
    /* the keys of one contact law cannot apply to the other (compared with the defaults,
     * which a printed configuration read back lists) */
    {
        const int hertz = cfg->particles.contact_model == HF_CONTACT_MODEL_HERTZ_MINDLIN;
        static const struct {
            const char *section, *key;
            int hertz; /* 1: a key of hertz_mindlin, 0: of linear */
        } own[] = {{"particles", "stiffness", 0},      {"particles", "tangential_stiffness", 0},
                   {"particles", "youngs_modulus", 1}, {"particles", "poisson_ratio", 1},
                   {"walls", "youngs_modulus", 1},     {"walls", "poisson_ratio", 1}};
        const int not_default[] = {cfg->particles.stiffness > 0.0,
                                   !isnan(cfg->particles.tangential_stiffness),
                                   cfg->particles.youngs_modulus > 0.0,
                                   cfg->particles.poisson_ratio != 0.25,
                                   cfg->walls.youngs_modulus != 2.1e11,
                                   cfg->walls.poisson_ratio != 0.3};
        for (size_t k = 0; k < sizeof own / sizeof own[0]; k++)
            if (own[k].hertz != hertz && not_default[k]) {
                char val[64];
                hf_cfg_format_value(cfg, hf_cfg_find(own[k].section, own[k].key), val,
                                    sizeof val);
                hf_diag_error(diag,
                              "%s.%s = %s (%s) cannot apply to particles.contact_model = %s "
                              "(%s): it belongs to %s (allowed: its default, or "
                              "particles.contact_model = %s)",
                              own[k].section, own[k].key, val,
                              origin_of(cfg, own[k].section, own[k].key),
                              hertz ? "hertz_mindlin" : "linear",
                              origin_of(cfg, "particles", "contact_model"),
                              own[k].hertz ? "hertz_mindlin" : "linear",
                              own[k].hertz ? "hertz_mindlin" : "linear");
                bad = 1;
            }
    }
    /* the size distribution: its own keys only, a table read now (its median becomes
     * particles.diameter), the ratio of the largest to the smallest size bounded */
    {
        const int kind = cfg->particles.size_distribution;
        const char *name = hf_psd_kind_name(kind);
        if (kind != HF_SIZE_TABLE && cfg->particles.size_table[0]) {
            hf_diag_error(diag,
                          "particles.size_table = %s (%s) cannot apply to "
                          "particles.size_distribution = %s (%s) (allowed: "
                          "particles.size_distribution = table)",
                          cfg->particles.size_table, origin_of(cfg, "particles", "size_table"),
                          name, origin_of(cfg, "particles", "size_distribution"));
            bad = 1;
        }
        if ((kind == HF_SIZE_MONO || kind == HF_SIZE_TABLE) && cfg->particles.size_spread != 0.15) {
            hf_diag_error(diag,
                          "particles.size_spread = %g (%s) cannot apply to "
                          "particles.size_distribution = %s (%s) (allowed: uniform or "
                          "lognormal)",
                          cfg->particles.size_spread, origin_of(cfg, "particles", "size_spread"),
                          name, origin_of(cfg, "particles", "size_distribution"));
            bad = 1;
        }
        if (kind == HF_SIZE_TABLE) {
            double median;
            if (!cfg->particles.size_table[0]) {
                hf_diag_error(diag, "particles.size_distribution = table (%s) needs "
                                    "particles.size_table, a CSV with the columns diameter and "
                                    "mass_fraction",
                              origin_of(cfg, "particles", "size_distribution"));
                bad = 1;
            } else if (cfg->particles.size_classes.n == 0) {
                if (hf_psd_read_table(cfg->particles.size_table, cfg, &median, diag) != HF_OK) {
                    bad = 1;
                } else if (hf_config_is_set(cfg, "particles", "diameter") &&
                           !(fabs(cfg->particles.diameter - median) <= 1e-9 * median)) {
                    hf_diag_error(diag,
                                  "particles.diameter = %g m (%s) cannot apply to "
                                  "particles.size_distribution = table (%s): the mass-median "
                                  "of %s, %g m, is the diameter (allowed: leave it out, or "
                                  "%g)",
                                  cfg->particles.diameter, origin_of(cfg, "particles", "diameter"),
                                  origin_of(cfg, "particles", "size_distribution"),
                                  cfg->particles.size_table, median, median);
                    bad = 1;
                } else {
                    cfg->particles.diameter = median;
                }
            }
        }
        if (!bad && kind != HF_SIZE_MONO) {
            hf_psd psd;
            hf_psd_from_config(cfg, &psd);
            const double ratio = psd.hi / psd.lo;
            if (ratio > 5.0) {
                hf_diag_error(diag,
                              "particles.size_distribution = %s (%s) spans diameters %g to %g m, "
                              "a ratio of %.3g: allowed up to 5 (the neighbour search's cells "
                              "are sized by the largest particle)",
                              name, origin_of(cfg, "particles", "size_distribution"),
                              psd.lo, psd.hi, ratio);
                bad = 1;
            } else if (ratio > 3.0) {
                hf_diag_warning(diag,
                                "particles.size_distribution = %s spans a size ratio of %.3g: "
                                "the neighbour search slows beyond 3 (docs/physics.md)",
                                name, ratio);
            }
            const int poured = cfg->case_.type == HF_CASE_HOPPER ||
                               cfg->case_.type == HF_CASE_FIXED_BED ||
                               cfg->case_.type == HF_CASE_FLUIDISED_BED;
            if (!poured || cfg->particles.file[0]) {
                char case_name[32];
                hf_cfg_format_value(cfg, hf_cfg_find("case", "type"), case_name,
                                    sizeof case_name);
                hf_diag_error(diag,
                              "particles.size_distribution = %s (%s) cannot apply to case.type "
                              "= %s%s (allowed: mono)",
                              name, origin_of(cfg, "particles", "size_distribution"),
                              case_name,
                              cfg->case_.type == HF_CASE_BOX || cfg->particles.file[0]
                                  ? " with particles.file: the sizes come from the file"
                                  : ": a single sphere");
                bad = 1;
            }
        }
    }
    /* walls default to the particles' coefficients */
    if (isnan(cfg->walls.friction))
        cfg->walls.friction = cfg->particles.friction;
    if (isnan(cfg->walls.restitution))
        cfg->walls.restitution = cfg->particles.restitution;
    const double nsg = cfg->gas.steps_per_gas_step;
    if (nsg > 0.0 && nsg != floor(nsg)) {
        hf_diag_error(diag,
                      "gas.steps_per_gas_step = %g (%s) must be auto or an integer in [1, 1e9]",
                      nsg, origin_of(cfg, "gas", "steps_per_gas_step"));
        bad = 1;
    }
    const double nfi = cfg->gas.force_interval;
    if (nfi > 0.0 && nfi != floor(nfi)) {
        hf_diag_error(diag, "gas.force_interval = %g (%s) must be auto or an integer in [1, 1e6]",
                      nfi, origin_of(cfg, "gas", "force_interval"));
        bad = 1;
    }
    /* the drag settings need a gas: the box case has none (refused when not the defaults,
     * which a printed configuration read back lists) */
    static const char *const gas_only[] = {"drag", "solve"};
    const int not_default[] = {cfg->gas.drag != 0 /* difelice */, !cfg->gas.solve};
    for (size_t k = 0; k < sizeof gas_only / sizeof gas_only[0]; k++)
        if (cfg->case_.type == HF_CASE_BOX && not_default[k]) {
            hf_diag_error(diag,
                          "gas.%s (%s) cannot apply to case.type = box, which has no gas (it "
                          "applies to the hopper with gas.enabled = yes, settling, fixed_bed and "
                          "fluidised_bed)",
                          gas_only[k], origin_of(cfg, "gas", gas_only[k]));
            bad = 1;
        }
    /* a gas held at rest has no pressure gradient to push the particles */
    if (!cfg->gas.solve) {
        if (cfg->case_.type == HF_CASE_FIXED_BED || cfg->case_.type == HF_CASE_FLUIDISED_BED) {
            hf_diag_error(diag,
                          "gas.solve = no (%s) cannot apply to case.type = %s: the gas "
                          "must flow through the bed (allowed: yes)",
                          origin_of(cfg, "gas", "solve"),
                          cfg->case_.type == HF_CASE_FIXED_BED ? "fixed_bed" : "fluidised_bed");
            bad = 1;
        } else if (cfg->gas.pressure_gradient_force &&
                   hf_config_is_set(cfg, "gas", "pressure_gradient_force")) {
            hf_diag_error(diag,
                          "gas.pressure_gradient_force = yes (%s) cannot apply with gas.solve = "
                          "no (%s): the gas held at rest has no pressure gradient (allowed: no, "
                          "or gas.solve = yes)",
                          origin_of(cfg, "gas", "pressure_gradient_force"),
                          origin_of(cfg, "gas", "solve"));
            bad = 1;
        }
        cfg->gas.pressure_gradient_force = 0;
    }
    if (cfg->case_.type == HF_CASE_BOX ||
        ((cfg->case_.type == HF_CASE_SETTLING || cfg->case_.type == HF_CASE_FIXED_BED ||
          cfg->case_.type == HF_CASE_FLUIDISED_BED) &&
         (hf_config_is_set(cfg, "box", "lo") || hf_config_is_set(cfg, "box", "hi"))))
        for (int k = 0; k < 3; k++)
            if (!(cfg->box.hi[k] > cfg->box.lo[k])) {
                hf_diag_error(diag,
                              "box.hi = %g %g %g (%s) must exceed box.lo = %g %g %g (%s) in "
                              "every component",
                              cfg->box.hi[0], cfg->box.hi[1], cfg->box.hi[2],
                              origin_of(cfg, "box", "hi"), cfg->box.lo[0], cfg->box.lo[1],
                              cfg->box.lo[2], origin_of(cfg, "box", "lo"));
                bad = 1;
                break;
            }
    /* a ramp rises, then falls (as in the experiment): strictly up to its largest value, then
     * strictly down */
    const hf_real_list *vl = &cfg->fluidised_bed.velocities;
    for (int i = 1, down = 0; i < vl->n; i++) {
        if (vl->v[i] == vl->v[i - 1] || (down && vl->v[i] > vl->v[i - 1])) {
            char val[HF_CONFIG_LIST_MAX * 32];
            hf_cfg_format_value(cfg, hf_cfg_find("fluidised_bed", "velocities"), val, sizeof val);
            hf_diag_error(diag,
                          "%s: fluidised_bed.velocities = %s: value %d (%g m/s) %s; the ramp "
                          "must rise strictly to its largest velocity, then fall strictly",
                          origin_of(cfg, "fluidised_bed", "velocities"), val, i + 1, vl->v[i],
                          vl->v[i] == vl->v[i - 1] ? "repeats the one before"
                                                   : "rises again after the ramp fell");
            bad = 1;
            break;
        }
        if (vl->v[i] < vl->v[i - 1])
            down = 1;
    }
    /* a round column: its diameter is the box's x width */
    if (!bad && cfg->case_.type == HF_CASE_FLUIDISED_BED && cfg->fluidised_bed.column == 1) {
        const double wx = cfg->box.hi[0] - cfg->box.lo[0], wy = cfg->box.hi[1] - cfg->box.lo[1];
        if ((hf_config_is_set(cfg, "box", "lo") || hf_config_is_set(cfg, "box", "hi")) &&
            fabs(wy - wx) > 1e-9 * wx) {
            hf_diag_error(diag,
                          "box.hi - box.lo = %g x %g m across (%s, %s): fluidised_bed.column = "
                          "cylinder (%s) takes its diameter from the x width and needs the same "
                          "y width",
                          wx, wy, origin_of(cfg, "box", "lo"), origin_of(cfg, "box", "hi"),
                          origin_of(cfg, "fluidised_bed", "column"));
            bad = 1;
        }
    }
    if (bad)
        return HF_EINVAL;

    /* outside the range where the discharge laws hold: warn, do not refuse */
    if (D0 < 6.0 * d)
        hf_diag_warning(diag,
                        "hopper.outlet_diameter = %g m is below 6 particle diameters (%g m): flow "
                        "is intermittent and may jam; Eq. (1) holds for D0 > 6 d",
                        D0 * s, 6.0 * d * s);
    if (D < 2.5 * D0)
        hf_diag_warning(diag,
                        "hopper.diameter = %g m is below 2.5 outlet diameters (%g m): the walls "
                        "may change the flow rate",
                        D * s, 2.5 * D0 * s);
    if (H < D)
        hf_diag_warning(diag,
                        "hopper.fill_height = %g m is below the hopper diameter %g m: the base "
                        "pressure has not saturated (Janssen) and the rate may not be constant",
                        H * s, D * s);
    return HF_OK;
}

/* ------------------------------------------------------------------------------------------ */

/* Shortest decimal that reads back to the same double. */
void hf_cfg_format_real(double v, char *buf, size_t n)
{
    for (int prec = 6; prec <= 17; prec++) {
        snprintf(buf, n, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

void hf_cfg_format_value(const hf_config *cfg, const hf_cfg_key *k, char *buf, size_t n)
{
    const void *field = (const char *)cfg + k->offset;
    char a[40], b[40], c[40];
    switch (k->type) {
    case HF_CFG_REAL:
        hf_cfg_format_real(*(const double *)field, buf, n);
        return;
    case HF_CFG_REAL_AUTO:
        if (*(const double *)field == 0.0)
            snprintf(buf, n, "auto");
        else
            hf_cfg_format_real(*(const double *)field, buf, n);
        return;
    case HF_CFG_VEC3:
    case HF_CFG_GRAVITY: {
        const double *v = field;
        hf_cfg_format_real(v[0], a, sizeof a);
        hf_cfg_format_real(v[1], b, sizeof b);
        hf_cfg_format_real(v[2], c, sizeof c);
        snprintf(buf, n, "%s %s %s", a, b, c);
        return;
    }
    case HF_CFG_STRING:
        snprintf(buf, n, "%s", (const char *)field);
        return;
    case HF_CFG_LIST: {
        const hf_real_list *l = field;
        size_t len = 0;
        buf[0] = '\0';
        for (int i = 0; i < l->n; i++) {
            hf_cfg_format_real(l->v[i], a, sizeof a);
            len += (size_t)snprintf(buf + len, len < n ? n - len : 0, "%s%s", i ? " " : "", a);
        }
        return;
    }
    case HF_CFG_ENUM:
    case HF_CFG_FACES: {
        char list[256], *save = NULL;
        snprintf(list, sizeof list, "%s", k->choices);
        const unsigned mask = k->type == HF_CFG_FACES ? *(const unsigned *)field
                                                      : 1u << *(const int *)field;
        size_t len = 0;
        buf[0] = '\0';
        int i = 0;
        for (char *t = strtok_r(list, " ", &save); t; t = strtok_r(NULL, " ", &save), i++)
            if (mask & (1u << i))
                len += (size_t)snprintf(buf + len, len < n ? n - len : 0, "%s%s", len ? " " : "",
                                        t);
        if (!len)
            snprintf(buf, n, "none");
        return;
    }
    }
    snprintf(buf, n, "?");
}

void hf_config_print(const hf_config *cfg, void *stdio_file)
{
    FILE *out = stdio_file;
    const char *section = "";
    fprintf(out, "; hopperflow %s effective configuration%s%s\n", HF_VERSION,
            cfg->file[0] ? " from " : " (defaults)", cfg->file);
    if (cfg->run.scale != 1.0)
        fprintf(out, "; lengths are as given; run.scale = %g multiplies them\n", cfg->run.scale);
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        const hf_cfg_key *k = &hf_cfg_keys[i];
        if (strcmp(section, k->section)) {
            section = k->section;
            fprintf(out, "%s[%s]\n", i ? "\n" : "", section);
        }
        char val[HF_CONFIG_STR + 64], line[HF_CONFIG_STR + 96];
        hf_cfg_format_value(cfg, k, val, sizeof val);
        const char *where = cfg->origins[i].where;
        /* an optional key still at "not given": a comment, so the output reads back */
        const int unset = (k->type == HF_CFG_REAL || k->type == HF_CFG_REAL_AUTO) &&
                          isnan(*(const double *)((const char *)cfg + k->offset));
        snprintf(line, sizeof line, "%s%s = %s", unset ? "; " : "", k->key, val);
        char note[2 * HF_CONFIG_STR + 512];
        size_t nl = (size_t)snprintf(note, sizeof note, "%s%s%s", k->unit[0] ? k->unit : "-",
                                     ", ", k->doc);
        if (where[0] && nl < sizeof note)
            nl += (size_t)snprintf(note + nl, sizeof note - nl, " [%s]", where);
        else if (!k->def && nl < sizeof note)
            nl += (size_t)snprintf(note + nl, sizeof note - nl, " [derived]");
        if ((k->flags & HF_CFG_LENGTH) && cfg->run.scale != 1.0 && k->type == HF_CFG_REAL &&
            nl < sizeof note) {
            char eff[40];
            hf_cfg_format_real(hf_config_length(cfg, *(const double *)((const char *)cfg +
                                                                        k->offset)),
                               eff, sizeof eff);
            snprintf(note + nl, sizeof note - nl, " (effective %s m)", eff);
        }
        /* a long value (a list) that would take its line past the INI reader's limit
         * (inih: 200 with its newline) gets its comment on the line before, cut to fit */
        const size_t width = strlen(line) > 34 ? strlen(line) : 34;
        if (width + 3 + strlen(note) < 199)
            fprintf(out, "%-34s ; %s\n", line, note);
        else
            fprintf(out, "; %.195s\n%s\n", note, line);
    }
}
