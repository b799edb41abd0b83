/*
 * hopperflow: granular discharge from flat-based cylindrical hoppers.
 *
 * The one public header of the library. Conventions (see docs/architecture.md):
 *   - SI units everywhere.
 *   - Fallible functions return an hf_status; detail goes into an hf_diag that the
 *     caller owns. The library never prints and never calls exit().
 *   - Exported names are hf_<module>_<verb>.
 */
#ifndef HOPPERFLOW_H
#define HOPPERFLOW_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HF_VERSION "0.1.0"

/* ------------------------------------------------------------------------------------------ */
/* Status codes: one X-macro list makes both the enum and the messages.                       */

#define HF_STATUS_LIST(X)                                                   \
    X(HF_OK, "success")                                                     \
    X(HF_EINVAL, "invalid input")                                           \
    X(HF_EIO, "input/output error")                                         \
    X(HF_ENOMEM, "out of memory")                                           \
    X(HF_EDOM, "argument outside the domain of the function")               \
    X(HF_ECONVERGE, "numerical method did not converge to the tolerance")   \
    X(HF_ECORRUPT, "corrupt or mismatched file")                            \
    X(HF_ENONFINITE, "non-finite value")                                    \
    X(HF_EINTERRUPTED, "interrupted")                                       \
    X(HF_EBLOWUP, "the state went wrong (a blow-up)")

typedef enum hf_status {
#define HF_STATUS_ENUM(name, msg) name,
    HF_STATUS_LIST(HF_STATUS_ENUM)
#undef HF_STATUS_ENUM
    HF_STATUS_COUNT
} hf_status;

/* The message of a status code (never NULL). */
const char *hf_status_message(hf_status s);

/* ------------------------------------------------------------------------------------------ */
/* Diagnostics: errors and warnings collected as text lines, owned by the caller.            */

typedef struct hf_diag {
    int n_errors;   /* number of "error:" lines appended */
    int n_warnings; /* number of "warning:" lines appended */
    char *text;     /* all lines, each ending in '\n'; NULL until the first line */
    size_t len;     /* bytes used in text, excluding the terminating NUL */
    size_t cap;     /* bytes allocated for text */
} hf_diag;

void hf_diag_init(hf_diag *d);
void hf_diag_free(hf_diag *d);
/* Append one line "error: ..." / "warning: ..." (printf-style; the newline is added). */
void hf_diag_error(hf_diag *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void hf_diag_warning(hf_diag *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ------------------------------------------------------------------------------------------ */
/* Configuration: INI file -> validated struct (src/core/config.c holds the key table).      */

/* Where a value came from, for error messages. */
typedef struct hf_origin {
    char where[256]; /* "file.ini:12", "--set", or "" for the default */
} hf_origin;

#define HF_CONFIG_MAX_KEYS 128
#define HF_CONFIG_STR 256 /* bytes of a string value (file names) */

/* Case types ([case] type). */
typedef enum hf_case_type {
    HF_CASE_HOPPER = 0,   /* hopper discharge */
    HF_CASE_BOX = 1,      /* particles from a file in a box of planes */
    HF_CASE_SETTLING = 2, /* one sphere falling from rest in still gas (gas verification) */
    HF_CASE_FIXED_BED = 3, /* gas driven through a packed bed of fixed spheres (verification) */
    HF_CASE_FLUIDISED_BED = 4 /* gas driven up through a bed of free particles (verification) */
} hf_case_type;

/* Particle size distributions (particles.size_distribution). */
typedef enum hf_size_distribution {
    HF_SIZE_MONO = 0,      /* every particle particles.diameter */
    HF_SIZE_UNIFORM = 1,   /* mass uniform in d over median (1 -+ spread) */
    HF_SIZE_LOGNORMAL = 2, /* mass lognormal in d, median particles.diameter, sd of ln d spread,
                              truncated at 3 sd */
    HF_SIZE_TABLE = 3      /* size classes with mass fractions from particles.size_table */
} hf_size_distribution;
#define HF_SIZE_CLASSES_MAX 64 /* rows of a size table */

/* Contact laws (particles.contact_model). */
typedef enum hf_contact_model {
    HF_CONTACT_MODEL_LINEAR = 0,       /* the paper's linear spring-dashpot */
    HF_CONTACT_MODEL_HERTZ_MINDLIN = 1 /* Hertz normal, Mindlin tangential, from E and nu */
} hf_contact_model;

/* A list of real numbers (a key of type list: blank- or comma-separated values). */
#define HF_CONFIG_LIST_MAX 32
typedef struct hf_real_list {
    int n;                         /* values given (0: none) */
    double v[HF_CONFIG_LIST_MAX];  /* the values, in the order given */
} hf_real_list;

/* Faces of a box ([box] walls): bit HF_FACE_BIT(k, side) for axis k (0 x, 1 y, 2 z) and side
 * 0 lo / 1 hi, in the order xlo xhi ylo yhi zlo zhi. */
#define HF_FACE_BIT(axis, side) (1u << (2 * (axis) + (side)))

typedef struct hf_config {
    struct {
        int type; /* hf_case_type: hopper, box, settling, fixed_bed, fluidised_bed; default
                     hopper */
    } case_;
    struct {
        double lo[3];   /* lower corner, m, default 0 0 0 */
        double hi[3];   /* upper corner, m, default 1 1 1 */
        unsigned walls; /* solid faces (HF_FACE_BIT mask), default all six; the others are open */
    } box;
    struct {
        double outlet_diameter; /* D0, m, default 1.0 */
        double diameter;        /* D, m, default 3.0 */
        double fill_height;     /* H, m, default 6.0 */
        double beverloo_k;      /* k in D_B = D0 - k d, default 1.5 */
        double cone_half_angle; /* half-angle of a conical bottom from the vertical, degrees,
                                   (0, 90]; default 90: the flat base */
        double lid_height;      /* height of the closed lid above the base, m; 0 = auto (1.2 H) */
        double plane_depth;     /* depth of the measurement plane below the outlet, m; 0 = auto
                                   (D0, the paper's 1 m for D0 = 1 m) */
    } hopper;
    struct {
        double solid_fraction; /* expected solid fraction of the settled bed (sets N), 0.6 */
        double settle_energy;  /* settled when kinetic energy per particle < this * m g d, 1e-4 */
        double seed;           /* random seed of the placement (an integer), default 1 */
        double max_time;       /* simulated time allowed for filling, s; 0 = auto */
        double dt_fraction;    /* time step of the fill as a fraction of t_c; 0 = auto
                                  (src/cases/hopper.c) */
    } fill;
    struct {
        double sample_interval; /* time between measurements, s; 0 = auto (0.01 sqrt(D0/g)) */
        double target_error;    /* stop when the flow rate's relative error is below, 0.02 */
        double min_bed_height;  /* stop when the bed is lower, m; 0 = auto: min(D, max(D0, H/2)) */
        double profile_bins;    /* rings of the outlet velocity profile (an integer), 12 */
    } measure;
    struct {
        int vtk;                    /* write VTK files (0 no, 1 yes), default yes */
        double vtk_interval;        /* simulated time between VTK frames, s; 0 = auto */
        double checkpoint_interval; /* wall seconds between checkpoints, default 300 */
        int plots;                  /* draw the PNG pictures at the end (0 no, 1 yes), yes */
    } output;
    struct {
        double diameter; /* d, m, default 0.0625 */
        double density;  /* rho_p, kg/m^3, default 2700 */
        double friction; /* mu, default 0.3 */
        char file[HF_CONFIG_STR];    /* CSV x,y,z,vx,vy,vz,wx,wy,wz,diameter,density; relative
                                        to the case file; default "" */
        double stiffness;            /* k_n, N/m; 0 = auto (from max_overlap), default auto */
        double tangential_stiffness; /* k_t, N/m; NAN until derived: default 2/7 k_n */
        double restitution;          /* normal coefficient of restitution e, default 0.5 */
        double tangential_damping;   /* C_t / C_n, default 1 */
        double max_overlap;          /* target largest overlap / d for auto stiffness, 0.001 */
        double rolling_friction;     /* mu_r: rolling torque mu_r R* |F_n|, default 0 (none) */
        int size_distribution;       /* HF_SIZE_MONO (default), _UNIFORM, _LOGNORMAL, _TABLE */
        double size_spread;          /* uniform: half-width / median; lognormal: sd of ln d;
                                        default 0.15 */
        char size_table[HF_CONFIG_STR]; /* CSV diameter,mass_fraction (table); default "" */
        struct {
            int n;                   /* size classes read from size_table (validate) */
            double d[HF_SIZE_CLASSES_MAX]; /* their diameters at scale 1, ascending, m */
            double w[HF_SIZE_CLASSES_MAX]; /* their mass fractions, summing to 1 */
        } size_classes;
        int contact_model;           /* HF_CONTACT_MODEL_LINEAR (default) or _HERTZ_MINDLIN */
        double youngs_modulus;       /* E for hertz_mindlin, Pa; 0 = auto (from max_overlap) */
        double poisson_ratio;        /* nu for hertz_mindlin, default 0.25 */
    } particles;
    struct {
        double friction;    /* wall friction; default particles.friction */
        double restitution; /* wall restitution; default particles.restitution */
        double youngs_modulus; /* wall E for hertz_mindlin, Pa, default 2.1e11 (steel) */
        double poisson_ratio;  /* wall nu for hertz_mindlin, default 0.3 */
    } walls;
    struct {
        double viscosity; /* eta, Pa s, default 1.8e-5 */
        double density;   /* rho_g, kg/m^3, default 1.2 */
        int enabled;      /* gas phase on (1) or vacuum (0), default 0 (no) */
        int pressure_gradient_force; /* -V grad p on the particles (Eq. 33), default 1 */
        int rotational_drag;         /* rotational drag torque (Eq. 38), default 1 */
        int drag;         /* drag law: 0 difelice (default), 1 difelice_paper, 2 stokes
                             (src/coupling/drag.c, hf_drag_law) */
        int solve;        /* 1 (default): solve the gas; 0: hold it at rest (no gas step, no
                             pressure gradient) */
        double cell_size; /* gas cell side, m (scaled by run.scale); 0 = auto (3.2 d) */
        double steps_per_gas_step; /* DEM steps per gas step (an integer); 0 = auto (the gas
                                      solver's stable dt over the DEM dt, re-evaluated) */
        double depth_below; /* hopper: gas domain depth under the base, m (scaled by
                               run.scale); 0 = auto (6 D0) */
        double force_interval; /* DEM steps a particle's gas force is held (an integer);
                                  0 = auto (src/coupling/exchange.c) */
        double superficial_velocity; /* fixed_bed: superficial gas velocity U, m/s, 0.01 */
        double pressure;  /* pressure at the open boundary, Pa, gauge (default 0): the gas is
                             incompressible, only differences act */
        double solver_tolerance; /* pressure solve: relative residual, default 1e-8 */
        int pressure_solver; /* pressure solve: 0 multigrid (our PCG with a geometric V-cycle),
                                1 hypre (PCG with PFMG, distributed over the ranks), 2 auto:
                                multigrid on 1-2 ranks, hypre on more (default; docs/gas.md) */
    } gas;
    struct {
        hf_real_list velocities; /* superficial velocities of the ramp, m/s, up then down;
                                    empty (default): gas.superficial_velocity alone */
        double stage_time;    /* shortest simulated time at each velocity, s; 0 = auto */
        double target_error;  /* a stage ends once the pressure drop's relative standard
                                 error is below this (after stage_time, at most 4 stage_time),
                                 default 0.005 */
        double column_height; /* height of the column (the lid) above the distributor, m
                                 (scaled by run.scale); 0 = auto (3 x the packed bed) */
        int gas_walls;        /* the column's side walls for the gas: 0 wall (no slip),
                                 1 slip (default; a cylinder's slip along its axis) */
        int column;           /* the cross-section: 0 square (default: [box] x and y), 1
                                 cylinder (diameter the [box] x width, auto 8 cells; the gas
                                 cells outside it solid) */
    } fluidised_bed;
    struct {
        double scale;      /* s, multiplies every length (Table I), default 1 */
        double gravity[3]; /* gravity vector, m/s^2, default 0 0 -9.8 (one number: magnitude
                              along -z); hf_config_gravity_magnitude() gives |g| */
        double duration;   /* simulated time, s; 0 = auto (hopper: until the bed falls below
                              measure.min_bed_height or the error target is met; box: needed) */
        double max_steps;  /* hopper: most DEM steps of the discharge; 0 = auto (none) */
        double dt;         /* time step, s; 0 = auto (dt_fraction of the contact time) */
        double dt_fraction; /* auto time step as a fraction of the shortest contact time;
                               0 = auto (hf_contact_dt_fraction_auto: 0.05 at e = 0.5) */
        double skin;       /* Verlet skin as a fraction of the largest diameter, default 0.1 */
        double overlap_limit; /* a blow-up above this overlap / smaller diameter; 0 = auto
                                 (max(0.05, 20 particles.max_overlap)) */
        double speed_limit;   /* a blow-up above this speed, m/s; 0 = auto */
    } run;
    struct {
        double voidage;         /* eps_b, gas fraction in the free-fall region, default 0.44 */
        double alpha;           /* ratio of gas to solid volume flow, default -1 */
        double carman_kozeny;   /* K, default 180 */
        double cone_angle;      /* beta, degrees, default 45 */
        double compressibility; /* Crewdson's c, default 0.025 */
        double bulk_density;    /* rho_b, kg/m^3; default (1 - voidage) * particles.density */
        double beverloo_c;      /* C in Eq. (1), default pi/5 (Eq. 14) */
    } theory;

    /* Book-keeping, filled by the loader. */
    char file[256];                       /* the last file loaded, "" for none */
    hf_origin origins[HF_CONFIG_MAX_KEYS]; /* per key of the table: "" while at default */
} hf_config;

/* Fill cfg with the defaults of the key table. */
void hf_config_init(hf_config *cfg);
/* Read an INI file over the current values. Errors name file:line, key, value and range. */
hf_status hf_config_load_file(hf_config *cfg, const char *path, hf_diag *diag);
/* Read INI text held in memory (the embedded default case); name appears in messages. */
hf_status hf_config_load_text(hf_config *cfg, const char *name, const char *text, hf_diag *diag);
/* Apply one "section.key=value" override (from --set). */
hf_status hf_config_set(hf_config *cfg, const char *assignment, const char *origin, hf_diag *diag);
/* Cross-key checks (D0 > k d, ...) and the range warnings. Call after all loads and sets. */
hf_status hf_config_validate(hf_config *cfg, hf_diag *diag);
/* Was "section.key" given explicitly (file or --set)? */
int hf_config_is_set(const hf_config *cfg, const char *section, const char *key);
/* Write the effective configuration as INI text with units and origins (valid input again). */
void hf_config_print(const hf_config *cfg, void *stdio_file);
/* Effective length: value times run.scale. */
double hf_config_length(const hf_config *cfg, double value);
/* |run.gravity|, m/s^2 (the theory's g). */
double hf_config_gravity_magnitude(const hf_config *cfg);

/* ------------------------------------------------------------------------------------------ */
/* Run control: how a long case reports progress and learns that it should stop.             */

typedef struct hf_progress_info {
    const char *phase;    /* "fill", "settle", "discharge", ... */
    double sim_time;      /* simulated time, s */
    double end_time;      /* simulated time at which the phase ends at the latest, s */
    double fraction_done; /* best estimate of the fraction of the whole run done, [0, 1] */
    double wall_seconds;  /* wall time since the run started, s */
    long long step;       /* steps taken */
    size_t particles;     /* particles in the domain */
    double flow_rate;     /* current flow-rate estimate, kg/s (NaN when none) */
    double flow_rate_rel_err; /* its relative standard error (NaN when none) */
} hf_progress_info;

typedef struct hf_run_control {
    /* Set to non-zero (from a signal handler, say) to ask the run to write a checkpoint and
     * return HF_EINTERRUPTED. NULL: never. */
    volatile int *stop;
    /* Called about every `interval` wall seconds, and once at the end of each phase. */
    void (*progress)(void *user, const hf_progress_info *info);
    void *user;      /* passed to progress */
    double interval; /* wall seconds between progress calls, default 1 */
} hf_run_control;

/* ------------------------------------------------------------------------------------------ */
/* Time-series analysis (src/core/series.c): steady window and error bar of a sampled rate.   */

#define HF_SERIES_MIN_BLOCKS 16 /* fewest blocks a blocking level may have */
#define HF_SERIES_MIN_WINDOW 128 /* fewest samples in a steady window the hopper case accepts */
/* fewest samples (2.56 sqrt(D0/g) at the hopper's sampling) in a window the hopper's run may
 * stop on: long against the start-up overshoot of the flow (about 1.5 sqrt(D0/g) after it
 * reaches the plane), which shorter windows keep too much of (docs/validation.md) */
#define HF_SERIES_STOP_WINDOW 256

typedef struct hf_series_result {
    size_t start, end; /* steady window [start, end) in samples (MSER-5 at both ends) */
    double mean;       /* mean over the window */
    double stderr_;    /* standard error of the mean, blocking (Flyvbjerg-Petersen) */
    int levels;        /* blocking levels examined */
    int stationary;    /* the window passed Schruben's test (after dropping its head) */
    double cvm;        /* the test's last Cramer-von Mises statistic (0.46 at 5 %) */
} hf_series_result;

/* Mean of x[0..n) and its standard error accounting for correlation (blocking); HF_EDOM
 * when n < 2 HF_SERIES_MIN_BLOCKS. */
hf_status hf_series_mean_stderr(const double *x, size_t n, double *mean, double *stderr_,
                                int *levels);
/* Steady window of a uniformly sampled rate q[0..n): start-up and end transients cut by
 * MSER-5, the head dropped in tenths until the window passes a stationarity test
 * (Heidelberger-Welch), then the mean and its error over what is left. */
hf_status hf_series_steady(const double *q, size_t n, hf_series_result *r);

/* ------------------------------------------------------------------------------------------ */
/* Discharge-rate theory (src/theory): pure functions of their arguments.                   */

typedef struct hf_theory_params {
    double D0;         /* outlet diameter, m */
    double d;          /* particle diameter, m */
    double k_beverloo; /* k in D_B = D0 - k d */
    double rho_p;      /* particle density, kg/m^3 */
    double rho_b;      /* bulk density in the free-fall region, kg/m^3 */
    double voidage;    /* eps_b, gas volume fraction there */
    double eta;        /* gas viscosity, Pa s */
    double g;          /* gravity, m/s^2 */
    double alpha;      /* gas/solid volume-flow ratio for the gas law, Eq. (19) */
    double K;          /* Carman-Kozeny constant */
    double beta;       /* cone angle of the stagnant zone, radians */
    double c;          /* Crewdson's compressibility index */
    double C;          /* Beverloo constant for Eq. (1), pi/5 from Eq. (14) */
    double hopper_angle; /* half-angle of a conical bottom from the vertical, radians (pi/2,
                            or 0 as left by an initialiser: the flat base) */
} hf_theory_params;

#define HF_THEORY_N_ALTENKIRCH 3
extern const double hf_theory_altenkirch_alpha[HF_THEORY_N_ALTENKIRCH]; /* -1, 0, 1 */

typedef struct hf_theory_result {
    double D_B, R_B;        /* Beverloo diameter and hemisphere radius, m */
    double tau_i, tau_eta;  /* Eq. (18), (19), s */
    double k, stokes;       /* k = (tau_i/tau_eta)^2, St = 1/sqrt(k) */
    double bracket_quad;    /* bracket of Eq. (25) by quadrature */
    double bracket_closed;  /* bracket of Eq. (26), corrected sign */
    double Q_beverloo;      /* Eq. (1) with C, kg/s */
    double F_hopper;        /* the hopper-angle factor (Rose & Tanaka; 1 for a flat base) */
    double Q_beverloo_hopper; /* Q_beverloo F_hopper: the conical hopper's rate, kg/s */
    double Q_gas;           /* Eq. (25), kg/s */
    double Q_gas_closed;    /* Eq. (26), kg/s */
    double Q_terminal;      /* Eq. (28), kg/s */
    double Q_crewdson;      /* Eq. (4), kg/s */
    double C_crewdson;      /* Q_crewdson / (rho_b sqrt(g) D_B^(5/2)) */
    double gamma_altenkirch[HF_THEORY_N_ALTENKIRCH]; /* Eq. (7) */
    double C_altenkirch[HF_THEORY_N_ALTENKIRCH];     /* Eq. (6) */
    double Q_altenkirch[HF_THEORY_N_ALTENKIRCH];     /* Eq. (1) with Eq. (6), kg/s */
} hf_theory_result;

/* v(a) = 1 + W0(-exp(-1 - a)), a >= 0: the nondimensional outlet velocity, Eq. (24), with
 * a = k h. Accurate to a few ulp for every a >= 0, including a -> 0 where v ~ sqrt(2a). */
double hf_theory_lambert_v(double a);
/* Bracket of Eq. (25), I(k) = 2 int_0^1 h v(k h) dh, by adaptive quadrature. */
hf_status hf_theory_bracket_quad(double k, double *bracket);
/* Bracket of the closed form, Eq. (26)-(27) (sign corrected), evaluated without cancellation. */
double hf_theory_bracket_closed(double k);
/* Nondimensional outlet profiles over rbar = r/R_B in [0,1]: Eq. (13) normalised by its
 * centre value sqrt(2k), i.e. (1 - rbar^2)^(1/4), and Eq. (24), 1 + W(-exp(-k h - 1)). */
double hf_theory_profile_free(double rbar);
double hf_theory_profile_drag(double k, double rbar);
/* Eq. (1)/(14): Q = C rho_b sqrt(g) D_B^(5/2). */
double hf_theory_beverloo(double C, double rho_b, double g, double D_B);
/* The hopper-angle factor of the Beverloo rate for a conical hopper of half-angle theta from
 * the vertical when the stagnant zone of a flat base would stand at beta from the vertical
 * (radians): (tan beta / tan theta)^0.35 for theta < beta, 1 otherwise (Rose & Tanaka 1956,
 * F = (tan theta tan phi_d)^-0.35 with phi_d = pi/2 - beta from the horizontal; docs/theory.md). */
double hf_theory_hopper_angle_factor(double theta, double beta);
/* Eq. (6)-(7): Altenkirch's C for a given gamma and cone angle beta (radians). */
double hf_theory_altenkirch_C(double gamma, double beta);
/* Fill p from a validated configuration (lengths times run.scale). */
void hf_theory_params_from_config(const hf_config *cfg, hf_theory_params *p);
/* Evaluate every model. HF_EDOM when D_B <= 0 or a parameter is non-positive. */
hf_status hf_theory_evaluate(const hf_theory_params *p, hf_theory_result *r);

#ifdef __cplusplus
}
#endif
#endif
