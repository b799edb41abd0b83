/*
 * The gas phase: volume-averaged, constant-density gas on a uniform Cartesian grid
 * (paper Sec. III B, Eqs. 39-41). See docs/gas.md for the equations, the grid, the scheme
 * and what the tests show.
 *
 * Grid (semi-staggered, as in the paper): nx*ny*nz cubic cells of side h covering the box
 * [lo, lo + n h]. Superficial velocity u' and the particle-gas force density f_g live at the
 * (nx+1)(ny+1)(nz+1) cell VERTICES; voidage eps, its time derivative and the pressure p at the
 * nx*ny*nz cell CENTRES. In addition the solver keeps the volume flux through every cell face
 * (the conservative velocity, see gas.c): mass conservation holds exactly for those fluxes.
 *
 * Array layouts (all arrays the caller passes or receives):
 *   cell   c = i + nx*(j + ny*k)                    0 <= i < nx, ...
 *   vertex v = i + (nx+1)*(j + (ny+1)*k)            0 <= i <= nx, ...
 *   vertex vectors interleaved: f[3*v + d], d = 0, 1, 2 for x, y, z.
 * Box faces are numbered 0..5 = x-, x+, y-, y+, z-, z+ (HF_CFD_FACE_*).
 *
 * Ownership: the caller owns what *_init returns and frees it with the matching *_free.
 * Functions return hf_status and never print or exit.
 */
#ifndef HF_CFD_H
#define HF_CFD_H

#include "hopperflow.h"

#include <stddef.h>

enum { HF_CFD_FACE_XLO = 0, HF_CFD_FACE_XHI, HF_CFD_FACE_YLO, HF_CFD_FACE_YHI,
       HF_CFD_FACE_ZLO, HF_CFD_FACE_ZHI };

typedef enum hf_cfd_bc_type {
    HF_CFD_BC_WALL = 0, /* no slip: u' = 0 on the face */
    HF_CFD_BC_SLIP,     /* symmetry plane: normal u' = 0, zero normal gradient of the rest */
    HF_CFD_BC_OPEN,     /* fixed pressure p (hydrostatic along the face, see below) and zero
                           normal gradient of every velocity component */
    HF_CFD_BC_INFLOW,   /* fixed superficial velocity p (m/s) into the domain, normal to the face
                           (tangential u' = 0): the volume flux through every cell face of the
                           box face is exactly p h^2; zero normal gradient of p' (a wall
                           for the pressure correction). Needs an open face elsewhere. */
    HF_CFD_BC_HALO      /* internal (gas_split.c, not for callers): a z face of a rank's part of
                           a split grid, inside the whole grid; no condition of its own (no held
                           components, no pressure coefficient, even ghosts): the halo planes
                           next to it carry the neighbouring ranks' values */
} hf_cfd_bc_type;

typedef struct hf_cfd_bc {
    hf_cfd_bc_type type; /* boundary type of this box face; default (0) wall */
    double p;            /* OPEN: pressure at the face centre, Pa; along the face the fixed
                            value is p + rho_g g.(x - x_centre), so that a face that is not
                            horizontal is in hydrostatic balance.
                            INFLOW: the superficial velocity into the box through the face,
                            m/s (one number for both, so that the positional initialisers
                            {type, p} stay complete) */
} hf_cfd_bc;

/* Caller-supplied solid predicate for a cell with corners cell_lo, cell_hi (m): nonzero when
 * the cell is solid or intersects a solid boundary (its vertices then get u' = 0). */
typedef int (*hf_cfd_solid_fn)(const double cell_lo[3], const double cell_hi[3], void *ctx);

typedef struct hf_cfd_grid {
    int n[3];              /* cells per direction, >= 1 */
    double h;              /* cell side, m */
    double lo[3];          /* lower corner of the box, m */
    double hi[3];          /* upper corner, lo + n h, m */
    hf_cfd_bc bc[6];       /* boundary condition per box face */
    unsigned char *solid;  /* per cell: 1 solid, 0 fluid (owned) */
    unsigned solid_slip;   /* the components of u' that a vertex between solid and fluid cells
                              leaves free, bit d for component d (0, the default: none, no
                              slip; 4: the axis of a vertical column free, its walls slip
                              along z; gas.c "slip along solid cells") */
    size_t n_cells;        /* nx ny nz */
    size_t n_vertices;     /* (nx+1)(ny+1)(nz+1) */
} hf_cfd_grid;

/* A grid of n cells of side h from lo; bc: six face conditions (NULL: all walls); solid:
 * predicate (NULL: all fluid). HF_EINVAL on a non-positive size or count or a non-finite
 * corner; HF_ENOMEM. */
hf_status hf_cfd_grid_init(hf_cfd_grid *g, const int n[3], const double lo[3], double h,
                           const hf_cfd_bc bc[6], hf_cfd_solid_fn solid, void *ctx);
void hf_cfd_grid_free(hf_cfd_grid *g);
/* Index helpers (no bounds checks). */
static inline size_t hf_cfd_cell_index(const hf_cfd_grid *g, int i, int j, int k)
{
    return (size_t)i + (size_t)g->n[0] * ((size_t)j + (size_t)g->n[1] * (size_t)k);
}
static inline size_t hf_cfd_vertex_index(const hf_cfd_grid *g, int i, int j, int k)
{
    return (size_t)i + (size_t)(g->n[0] + 1) * ((size_t)j + (size_t)(g->n[1] + 1) * (size_t)k);
}
/* How many of the 8 cells around vertex (i, j, k) are fluid, the cells beyond a box face
 * counted as the face's own (clamped): 0 inside the solid, 8 away from it. */
int hf_cfd_vertex_fluid_cells(const hf_cfd_grid *g, int i, int j, int k);

/* Physical and numerical parameters. hf_gas_params_default fills the defaults given here. */
typedef struct hf_gas_params {
    double rho;          /* gas density rho_g, kg/m^3; default 1.2 (air) */
    double eta;          /* gas dynamic viscosity, Pa s; default 1.8e-5 (air) */
    double gravity[3];   /* gravitational acceleration, m/s^2; default (0, 0, -9.81) */
    double rtol;         /* pressure solve: relative residual |r|/|b|; default 1e-8 */
    double atol;         /* pressure solve: absolute residual floor, same units as the
                            right-hand side (Pa m); default 0 */
    int max_iter;        /* pressure solve: most PCG iterations; default 500 */
    int precond;         /* 0: geometric multigrid V-cycle (default); 1: Jacobi (for
                            comparison only); multigrid solver only */
    int pressure_solver; /* hf_poisson_solver: HF_POISSON_MULTIGRID (default) or
                            HF_POISSON_HYPRE (gas.pressure_solver, docs/gas.md) */
    int project_stages;  /* 1: project the first Runge-Kutta stage onto the continuity
                            constraint too (two pressure solves per step; ten times more
                            accurate in time when the caller gives deps/dt at the end of the
                            step, little gain with the default volume-exact source, see
                            docs/gas.md); 0: only the end of the step; default 0 */
    int implicit_viscous; /* 1: a step longer than the explicit viscous limit dt_v takes the
                            viscous operator's diagonal bound 1/dt_v implicitly, like the
                            drag (stable at any dt; the steady state is unchanged; viscous
                            modes relax 1 + dt/dt_v times slower), and hf_gas_stable_dt allows
                            10 dt_v; 0 (default): explicit, dt must stay below dt_v. For gas
                            that is quasi-steady on the particles' time scale (small scales) */
    double mode_damping; /* C >= 0: the vertex modes that no face flux sees (a checkerboard of
                            u'_c across c) are damped at the rate C |w|_1 / h by the term
                            C |w|_1 / h (I - S_c)^2 u'_c, a fourth difference across c (an
                            h^3 dissipation, the order of the upwind advection's own); default
                            0.25; 0: off, and a grid-scale jet can then grow without bound
                            (docs/gas.md, "Pressure-invisible modes") */
    int distributed;     /* 1: the grid split over the ranks of the run (src/par/par.h) by
                            z-planes of cells (gas_split.c): every rank calls every function
                            with the same arguments (collectives) and reads the same bits of
                            the whole grid's fields: with the multigrid solver those of one
                            rank, with hypre its distributed solve's (docs/gas.md, "On several
                            ranks"); 0 (default): this rank alone */
    int threads;         /* OpenMP threads of the explicit terms (0: the OpenMP default);
                            default 1; the results do not depend on it */
} hf_gas_params;

void hf_gas_params_default(hf_gas_params *p);

/* Statistics of the last step and totals. */
typedef struct hf_gas_stats {
    int iterations;         /* PCG iterations of the last step's final pressure solve */
    double residual;        /* its final true relative residual |b - A p'| / |b| */
    double residual_abs;    /* its final true absolute residual |b - A p'|_2 */
    double div_max;         /* max over fluid cells of |sum of face fluxes + V deps/dt| / V
                               after the last step, 1/s (the continuity error, Eq. 39) */
    long steps;             /* steps taken */
    long iterations_total;  /* PCG iterations over all steps and solves */
    long solves;            /* pressure solves over all steps (1 or 2 per step) */
    int iterations_max;     /* most PCG iterations in one step */
} hf_gas_stats;

typedef struct hf_gas hf_gas;

/* A gas at rest with eps = 1 everywhere and the hydrostatic pressure p = p_ref + rho_g g.(x -
 * x_ref), referenced to the centre of the first open face (x-, x+, y-, ... order) and its
 * pressure, or to p = 0 at the box centre when there is no open face. The grid is copied.
 * HF_EINVAL on bad parameters (par NULL: defaults). */
hf_status hf_gas_init(hf_gas **out, const hf_cfd_grid *grid, const hf_gas_params *par);
void hf_gas_free(hf_gas *gas);

/* Voidage eps at the cell centres (n_cells values, 0 < eps <= 1 in fluid cells; solid cells
 * are ignored) for the end of the next step, and its time derivative deps_dt (1/s, kept until
 * the next call). With deps_dt NULL the next step uses (eps - eps_previous) / dt, which makes
 * the gas-volume balance exact. Before the first step the voidage set is the initial one (no
 * change over the first step). HF_EINVAL on a value out of range or non-finite. */
hf_status hf_gas_set_voidage(hf_gas *gas, const double *eps, const double *deps_dt);

/* The particle-gas interaction force density f_g of Eq. (42) at the vertices (the drag of the
 * gas on the particles per unit volume; the gas momentum gets -f_g), given as
 * f_g = beta u' + f_explicit (N/m^3): f_explicit 3 values per vertex (NULL: zero), beta
 * (kg/(m^3 s), >= 0) one per vertex (NULL: zero). The beta part is integrated implicitly.
 * Kept until set again. */
hf_status hf_gas_set_forces(hf_gas *gas, const double *f_explicit, const double *beta);

/* Advance by dt (s). On failure (HF_ECONVERGE: the pressure solve did not reach its
 * tolerance; HF_EINVAL: bad dt or, in a connected fluid region without an open face (a closed
 * box, a sealed pocket), a voidage change that does not conserve its gas volume;
 * HF_ENONFINITE) the state is left as before the call; the statistics describe the failed
 * solve. */
hf_status hf_gas_step(hf_gas *gas, double dt);

/* A time step the explicit parts of the scheme are stable for (advection CFL 0.5 and the
 * viscous limit dt_v, or 10 dt_v with implicit_viscous), s. */
double hf_gas_stable_dt(const hf_gas *gas);

const hf_gas_stats *hf_gas_get_stats(const hf_gas *gas);
/* The explicit terms' OpenMP threads from the next step on (hf_gas_params.threads). */
void hf_gas_set_threads(hf_gas *gas, int threads);

/* Checkpoint (gas_io.c, records "gas.*" of src/io/checkpoint.h): the state a step carries to
 * the next, so that a restored gas continues bit for bit. load wants gas made by hf_gas_init
 * from the same grid and parameters and refuses (HF_ECORRUPT, diag) another size or solid
 * mask; a failed load leaves gas unchanged. */
struct hf_ckpt;
hf_status hf_gas_save(const hf_gas *gas, struct hf_ckpt *ck);
hf_status hf_gas_load(hf_gas *gas, const struct hf_ckpt *ck, hf_diag *diag);
const hf_cfd_grid *hf_gas_grid(const hf_gas *gas);
double hf_gas_time(const hf_gas *gas);

/* Field access. */
void hf_gas_vertex_velocity(const hf_gas *gas, int i, int j, int k, double u[3]); /* u' */
double hf_gas_cell_pressure(const hf_gas *gas, int i, int j, int k);
double hf_gas_cell_voidage(const hf_gas *gas, int i, int j, int k);
/* Copy u' (3 n_vertices, interleaved) / p (n_cells) out. */
void hf_gas_copy_velocity(const hf_gas *gas, double *u);
void hf_gas_copy_pressure(const hf_gas *gas, double *p);
/* Change the velocity of inflow face `face` (HF_CFD_FACE_*) to u_in, m/s, from the next step
 * on (the face's vertices take it now). HF_EINVAL when the face is not an inflow. */
hf_status hf_gas_set_inflow(hf_gas *gas, int face, double u_in);
/* Set u' at the vertices (initial condition; fixed components keep their held values: zero,
 * or an inflow's velocity). */
hf_status hf_gas_set_velocity(hf_gas *gas, const double *u);
/* Volume flux (m^3/s) through cell face: dir 0, 1, 2 for faces normal to x, y, z; the face
 * of index (i, j, k) is the lower face of cell (i, j, k) (i in 0..nx for dir 0, ...); positive
 * in the +dir direction. */
double hf_gas_face_flux(const hf_gas *gas, int dir, int i, int j, int k);
/* Net outward volume flux (m^3/s) through each box face (6 values) and their sum (return). */
double hf_gas_boundary_flux(const hf_gas *gas, double flux[6]);
/* Continuity residual of cell (i, j, k): (sum of outward face fluxes)/V + deps/dt, 1/s. */
double hf_gas_cell_divergence(const hf_gas *gas, int i, int j, int k);

/* At a point x (m) in the box: the interstitial velocity u = u'/eps (trilinear in the vertex
 * values of u'/eps), the pressure gradient (trilinear in the vertex gradients of the
 * semi-staggered stencil), the vorticity curl u (curl of that trilinear field). HF_EDOM
 * outside the box. */
hf_status hf_gas_interp_velocity(const hf_gas *gas, const double x[3], double u[3]);
hf_status hf_gas_interp_grad_p(const hf_gas *gas, const double x[3], double gp[3]);
hf_status hf_gas_interp_vorticity(const hf_gas *gas, const double x[3], double w[3]);
/* The same two fields at vertex (i, j, k) (0..n on each axis), where the interpolants take the
 * vertex values themselves: u'/eps_v and the vertex gradient of p. */
void hf_gas_vertex_fields(const hf_gas *gas, int i, int j, int k, double u[3], double gp[3]);

/* ------------------------------------------------------------------------------------------ */
/* The pressure solver on its own (poisson.c), exposed for the tests and for reuse:
 * A x = b with A x|_c = sum over the faces f of c of k_f (x_c - x_nb(f)), the 7-point
 * cell-centred operator with face coefficients k_f >= 0; boundary faces (i = 0, n) act as a
 * Dirichlet neighbour x = 0 with their coefficient (0: Neumann). Cells whose faces all have
 * k = 0 are inactive (x = 0). Face arrays as the face fluxes above: kx[(i) + (nx+1)(j + ny k)]
 * and so on. A connected set of active cells with no positive boundary coefficient makes the
 * operator singular: b is then projected to zero mean on that set and x returned with zero
 * mean there. */
typedef struct hf_poisson hf_poisson;
hf_status hf_poisson_init(hf_poisson **out, const int n[3]);
void hf_poisson_free(hf_poisson *ps);

/* Which solver hf_poisson_solve uses (gas.pressure_solver): our PCG with the geometric
 * multigrid V-cycle (poisson.c), or hypre's structured-grid PCG with a PFMG or SMG
 * preconditioner (poisson_hypre.c). The same operator, stopping test and reported true
 * residuals either way. */
typedef enum hf_poisson_solver {
    HF_POISSON_MULTIGRID = 0,
    HF_POISSON_HYPRE = 1
} hf_poisson_solver;
/* hypre's settings; hf_poisson_hypre_default gives the ones the comparison in docs/gas.md
 * chose. */
typedef struct hf_poisson_hypre_opts {
    int precond;    /* 0 PFMG (default), 1 SMG, 2 none (plain CG) */
    int relax_type; /* PFMG relaxation: 0 Jacobi, 1 weighted Jacobi, 2 red-black
                       Gauss-Seidel (symmetric), 3 red-black Gauss-Seidel (non-symmetric) */
    int rap_type;   /* PFMG coarse operator: 0 Galerkin, 1 non-Galerkin */
    int skip_relax; /* PFMG: skip relaxation on levels where the coarsening is
                       semi-coarsening in one direction only (1) or not (0) */
    int pre, post;  /* relaxation sweeps before and after the coarse correction */
    int distributed; /* 1: the grid's z-planes of cells split over the run's ranks
                        (hf_par_comm()), each rank hypre's box of its planes; every rank passes
                        the whole b and receives the whole x; 0 (default): this rank alone */
} hf_poisson_hypre_opts;
void hf_poisson_hypre_default(hf_poisson_hypre_opts *o);
/* Select the solver (before hf_poisson_set_coeffs; default multigrid); o: hypre's settings
 * (NULL: the defaults). HF_EINVAL on an unknown solver or setting; HF_ENOMEM, HF_EINVAL when
 * hypre cannot be set up. */
hf_status hf_poisson_set_solver(hf_poisson *ps, hf_poisson_solver solver,
                                const hf_poisson_hypre_opts *o);
hf_poisson_solver hf_poisson_get_solver(const hf_poisson *ps);
/* Copy the coefficients in and rebuild the coarse levels (O(n) work); with hypre: assemble
 * hypre's matrix and set up its solver and preconditioner. */
hf_status hf_poisson_set_coeffs(hf_poisson *ps, const double *kx, const double *ky,
                                const double *kz);
/* Solve to |b - A x| <= max(rtol |b|, atol) from x = 0 with PCG; precond 0 multigrid,
 * 1 Jacobi (ignored by hypre, which uses its own preconditioner). The test is on PCG's
 * recursive residual in both solvers; iters, relres, absres: the count and the final TRUE
 * residuals, computed here from x (any may be NULL). HF_ECONVERGE after max_iter. */
hf_status hf_poisson_solve(hf_poisson *ps, const double *b, double *x, double rtol, double atol,
                           int max_iter, int precond, int *iters, double *relres,
                           double *absres);
/* Connected component of the active cells that a cell belongs to (-1: inactive), and whether
 * a component is closed (reaches no Dirichlet face: singular, zero-mean solution). Valid
 * after hf_poisson_set_coeffs. */
int hf_poisson_component(const hf_poisson *ps, size_t cell);
int hf_poisson_component_closed(const hf_poisson *ps, int id);
/* y = A x (for checks). */
void hf_poisson_apply(const hf_poisson *ps, const double *x, double *y);
int hf_poisson_levels(const hf_poisson *ps);

#endif
