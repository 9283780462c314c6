/* kernel.h: the compiled kernel of rpr_flex_ros.model, one header for its files.
 *
 *   model.c                 equations of motion (M, Q), closure, Schur-complement
 *                           accelerations, projection, residual, energy (dynamics.py), the
 *                           model check of every entry point, the exported layout
 *   actuation_prescribed.c  the driving constraints of Eqs 23-25 (rho_d, theta_d, phi_p
 *                           follow the drive samples)
 *   actuation_effort.c      efforts as generalised forces on the actuated coordinates
 *   dense.c                 dense LU with partial pivoting, real and complex (the implicit
 *                           methods' Newton matrices)
 *   dop853.c                adaptive DOP853 over one output interval, step control constants
 *   radau5.c                adaptive Radau IIA (order 5, implicit) over one output interval
 *   exprb.c                 adaptive exponential Rosenbrock exprb43 (order 4) over one interval,
 *                           in the chart of exprb_chart.c, with the phi-functions of exprb_phi.c
 *   run.c                   the output-grid loop shared by every integrator (integrator.py)
 *   trajectory.c            reference circle, rigid IK, quintic Hermite drive (trajectory.py)
 *   registry.c              the tables: method id -> integrator, actuation id -> actuation,
 *                           and the names of statuses, counters and layout entries
 *
 * Plain C99, no Python API: setuptools builds every *.c of this folder into
 * rpr_flex_ros/model/_kernel*.so with -fvisibility=hidden, so only functions marked RPR_API
 * are exported (those _clib.py and its users call); the RPR_INTERNAL ones are shared between
 * the files here. Build without -ffast-math and with -ffp-contract=off (setup.py): every
 * operation keeps the order written, so results do not depend on compiler or CPU.
 *
 * Python mirrors the structs below once, as ctypes.Structure in _clib.py, and checks
 * their sizes against rpr_struct_sizes at import. The names of statuses, methods,
 * actuations, counters (rpr_stat) and layout entries (rpr_layout_entry) come from
 * rpr_status_name / rpr_method_name / rpr_actuation_name / rpr_stat_name /
 * rpr_layout_name: Python holds no copy of the enums.
 *
 * Every exported function that takes an rpr_model checks it first (rpr_check_model: known
 * actuation, sizes in range) and fails with RPR_BAD_OPTION (or its documented failure value)
 * otherwise; the internal functions take checked models only, so rpr_actuation_of never
 * returns NULL inside.
 *
 * Adding an integrator: write <name>.c defining a `const rpr_integrator rpr_<name>` (a
 * workspace size and an `interval` function with the contract below; use rpr_accelerations
 * for the right-hand side and rpr_project after each accepted step; `memory` if it carries
 * state between calls), add its id before
 * RPR_N_METHODS in enum rpr_method and its entry to rpr_integrators[] in registry.c. Python
 * selects it by the name given in the struct (RunOptions.method = _clib.METHODS[name]).
 *
 * Adding an actuation mode (e.g. effort): write actuation_<name>.c defining a
 * `const rpr_actuation rpr_actuation_<name>` (how many driving-constraint rows it appends to
 * the 2n closure rows, their Phi / Phi_q / gamma / velocity target, and any generalised
 * actuator forces added to Q), add its id before RPR_N_ACTUATIONS and its entry to
 * rpr_actuations[] in registry.c. rpr_model.actuation selects it; everything in model.c
 * (constraint count, Schur solve, projection) follows from the entry, and on the Python side
 * dynamics.Packed(m, actuation=<name>) sizes its Layout from rpr_actuation_rows.
 */
#ifndef RPR_KERNEL_H
#define RPR_KERNEL_H

#include <stdint.h>

#define RPR_API __attribute__((visibility("default")))
#define RPR_INTERNAL __attribute__((visibility("hidden")))

typedef int64_t i64;

/* Result of a run (rpr_run) and of the checked entry points. */
enum rpr_status {
    RPR_OK,
    RPR_SINGULAR,        /* the KKT system became singular or the state non-finite */
    RPR_STEP_UNDERFLOW,  /* the step size fell below its floor */
    RPR_TOO_MANY_STEPS,  /* the step budget of an interval was exhausted */
    RPR_STROKE,          /* a chain left its stroke 0 <= rho_i <= l (rpr_run_io.stroke_chain) */
    RPR_DRIFT,           /* the closure residual exceeded max_residual */
    RPR_NO_MEMORY,       /* a scratch allocation failed */
    RPR_BAD_OPTION,      /* unknown method / actuation id, sizes out of range, or a workspace
                            too small */
    RPR_N_STATUS
};

enum rpr_method { RPR_METHOD_DOP853, RPR_METHOD_RADAU, RPR_METHOD_EXPRB, RPR_N_METHODS };
enum rpr_actuation_mode { RPR_ACTUATION_PRESCRIBED, RPR_ACTUATION_EFFORT, RPR_N_ACTUATIONS };

/* The counters of a run (rpr_run_io.stats), summed over its intervals. */
enum rpr_stat {
    RPR_STAT_ACCEPTED,       /* accepted steps */
    RPR_STAT_REJECTED,       /* rejected step attempts (error too large, Newton failed) */
    RPR_STAT_EVALUATIONS,    /* right-hand-side evaluations (rpr_accelerations calls) */
    RPR_STAT_FACTORISATIONS, /* LU factorisations (implicit methods: a real and a complex
                                one count as one) */
    RPR_STAT_JACOBIANS,      /* Jacobians of the right-hand side (implicit methods, exprb) */
    RPR_STAT_PHI,            /* phi-function preparations (exprb: one per linearisation and
                                step size) */
    RPR_N_STATS
};

/* Where the coordinates and constraint rows sit (rpr_layout; kinematics.Layout mirrors it):
 * X = [rho_1..n, theta_1..n, x_p, y_p, phi_p, eta_11..eta_1r, .., eta_n1..eta_nr], the
 * constraint rows the 2n closure rows (Eqs 18-19, two per chain), then the actuation's. */
enum rpr_layout_entry {
    RPR_LAYOUT_COORDINATES,   /* N, entries of X */
    RPR_LAYOUT_RHO,           /* index of rho_1 (rho_i at RHO + i) */
    RPR_LAYOUT_THETA,         /* index of theta_1 */
    RPR_LAYOUT_PLATFORM,      /* index of x_p (then y_p, phi_p) */
    RPR_LAYOUT_ETA,           /* index of eta_11 (eta_ij at ETA + i r + j) */
    RPR_LAYOUT_CONSTRAINTS,   /* mc, constraint rows */
    RPR_LAYOUT_CLOSURE_ROWS,  /* first closure row (chain i: rows 2i, 2i + 1) */
    RPR_LAYOUT_DRIVING_ROWS,  /* first row of the actuation's driving constraints */
    RPR_LAYOUT_DRIVING,       /* how many driving rows */
    RPR_N_LAYOUT
};

/* One manipulator (dynamics.Packed builds it from params.Manipulator). SI units. */
typedef struct {
    i64 n;                    /* chains, 1..RPR_MAX_CHAINS */
    i64 r;                    /* assumed modes per link, >= 0 (0: rigid links) */
    i64 driven;               /* driven chain, 0-based */
    i64 axial_term;           /* 1: keep -w theta' in the axial link velocity (kappa), 0: not */
    i64 actuation;            /* enum rpr_actuation_mode */
    double length;            /* l, link length = stroke, m */
    double mass;              /* m, link mass, kg */
    double cylinder_inertia;  /* I_c, about the base joint A_i, kg m^2 */
    double platform_mass;     /* m_p, kg */
    double platform_inertia;  /* I_p, about P, kg m^2 */
    double attachment_radius; /* r_PC, m */
    double load[3];           /* constant F_x (N), F_y (N), T_z (N m) on the platform */
    double harmonic[3];       /* amplitudes of the harmonic load, same units */
    double harmonic_omega;    /* angular frequency of the harmonic load, rad/s */
    double harmonic_phase;    /* its phase (sin), rad */
    const double *chains;     /* (n, 3): base joint x, y (m), attachment angle phi_i (rad) */
    const double *mean;       /* (r) a_j = int_0^1 psi_j dxi, - */
    const double *moment;     /* (r) b_j = int_0^1 xi psi_j dxi, - */
    const double *tip;        /* (r) psi_j(1), - */
    const double *stiffness;  /* (r) k_j = EI alpha_j^4 / l^3, N/m */
    const double *damping;    /* (r) c_j = 2 zeta m omega_j, N s/m */
    i64 n_actuated;           /* effort actuation: joints taking efforts, 0..3 */
    i64 actuated[3];          /* their indices in X, in the order of the drive columns */
} rpr_model;

/* the chain count's bound: a constraint row's group mask has one bit per chain and one for
 * the platform (model.c) */
#define RPR_MAX_CHAINS 62

/* How to integrate (integrator.py fills it from params.Solver). */
typedef struct {
    i64 method;                /* enum rpr_method */
    double rtol;               /* relative local error tolerance of the adaptive step, - */
    double atol;               /* absolute one, m or rad (m/s, rad/s on the rates) */
    double max_residual;       /* closure residual bound at the output times, m */
    i64 max_steps;             /* step budget per output interval (attempts) */
    i64 projection_iterations; /* Gauss-Newton steps of the projection after each step */
} rpr_run_options;

/* The built-in reference of Eq (22): the platform centre on a circle, phi_p constant. */
typedef struct {
    double centre[2];   /* m */
    double radius;      /* m */
    double omega;       /* 2 pi f, rad/s */
    double orientation; /* phi_p, rad */
} rpr_reference;

/* The arrays of one run over an output grid (N coordinates, mc constraint rows). */
typedef struct {
    double *y;             /* (2N) state [X, X'] at t_grid[0] in, the last state reached out */
    const double *t_grid;  /* (n_grid) output times, s */
    i64 n_grid;            /* output times, >= 2 */
    double *drives;        /* (n_grid, 3, 3): rows pos, vel, acc of the drive at t_grid[k]
                              (prescribed: m, rad; effort: N, N m, per s, per s^2) */
    const rpr_reference *reference; /* NULL, or drives[1..] are computed here from it */
    double *out_y;         /* (n_grid, 2N): rows 1.. filled */
    double *out_lam;       /* (n_grid, mc) multipliers: N, N m (per unit of each row) */
    double *out_res;       /* (n_grid) closure residual max|Gamma|, m */
    double *workspace;     /* scratch of rpr_run_workspace doubles, or NULL: allocated here */
    i64 workspace_size;    /* doubles */
    double *memory;        /* rpr_run_memory 8-byte words the method carries from one call to
                              the next (zeroed by the owner once, before the first call), or
                              NULL when that is 0 */
    i64 memory_size;       /* 8-byte words */
    double h;              /* initial step in, the step to continue with out, s */
    i64 k;                 /* out: last completed grid index */
    i64 stats[RPR_N_STATS]; /* out: the counters of this call, enum rpr_stat */
    i64 stroke_chain;      /* out: on RPR_STROKE the chain (0-based) that left its stroke,
                              else -1 */
} rpr_run_io;

/* ------------------------------------------------- index layout (enum rpr_layout_entry) */
static inline i64 rpr_coords(const rpr_model *m) { return 2 * m->n + 3 + m->n * m->r; }
static inline i64 rpr_rho(const rpr_model *m, i64 i) { (void)m; return i; }
static inline i64 rpr_theta(const rpr_model *m, i64 i) { return m->n + i; }
static inline i64 rpr_platform(const rpr_model *m) { return 2 * m->n; }
static inline i64 rpr_eta(const rpr_model *m, i64 i) { return 2 * m->n + 3 + i * m->r; }
/* constraint rows: 2n closure rows (Eqs 18-19), then the actuation's driving rows */
static inline i64 rpr_closure_rows(const rpr_model *m) { return 2 * m->n; }

/* max(a, b) and min(a, b) as Python evaluates them: b only if b > a (b < a) */
static inline double rpr_max(double a, double b) { return b > a ? b : a; }
static inline double rpr_min(double a, double b) { return b < a ? b : a; }

/* ------------------------------------------------- actuation (driving constraints) */
/* drv (3, 3) is the drive at one time: rows value, rate, second derivative of the three
 * driving quantities (for "prescribed": rho_d, theta_d, phi_p). */
typedef struct {
    const char *name;
    i64 rows; /* driving-constraint rows after the 2n closure rows */
    /* their Phi into phi (rows) and Phi_q into jac (rows, N), jac already zero */
    void (*constraints)(const rpr_model *m, const double *q, const double *drv, double *phi,
                        double *jac);
    /* their gamma (right side of Phi_q q'' = gamma) into out (rows) */
    void (*gamma)(const rpr_model *m, const double *q, const double *qd, const double *drv,
                  double *out);
    /* v (rows) holds Phi_q qd of these rows: subtract their velocity target */
    void (*velocity)(const rpr_model *m, const double *drv, double *v);
    /* add generalised actuator forces to Q (N); NULL when the mode applies none */
    void (*forces)(const rpr_model *m, const double *q, const double *qd, const double *drv,
                   double *force);
} rpr_actuation;

RPR_INTERNAL extern const rpr_actuation *const rpr_actuations[RPR_N_ACTUATIONS];
/* RPR_OK if m can be used (known actuation, 1 <= n <= RPR_MAX_CHAINS, r >= 0 (0: rigid
 * links), driven chain and actuated coordinates in range), else RPR_BAD_OPTION: the first
 * thing of every exported function taking a model */
RPR_INTERNAL i64 rpr_check_model(const rpr_model *m);
/* the model's actuation entry: NULL for an unknown id (never for a checked model) */
RPR_INTERNAL const rpr_actuation *rpr_actuation_of(const rpr_model *m);
/* all constraint rows: 2n + the actuation's rows (a checked model) */
RPR_INTERNAL i64 rpr_cons(const rpr_model *m);

/* ------------------------------------------------- model.c */
/* Phi into phi (mc) and Phi_q into jac (mc, N) at q and the drive drv (3, 3) */
RPR_API i64 rpr_constraints(const rpr_model *m, const double *q, const double *drv,
                            double *phi, double *jac);
/* gamma (mc), the right side of Phi_q q'' = gamma */
RPR_API i64 rpr_gamma(const rpr_model *m, const double *q, const double *qd,
                      const double *drv, double *out);
RPR_API i64 rpr_mass_and_forces(const rpr_model *m, const double *q, const double *qd,
                                double t, double *mass, double *force);
/* doubles of scratch rpr_accelerations needs, -1 for a bad model */
RPR_API i64 rpr_accelerations_workspace(const rpr_model *m);
/* y = [q, qd] -> ydot = [qd, q''] and lam (mc); 1 if solved, 0 if S was singular or the
 * model bad */
RPR_API int rpr_accelerations(const rpr_model *m, const double *y, double t,
                              const double *drv, double *ydot, double *lam, double *ws);
RPR_API i64 rpr_closure_residual(const rpr_model *m, const double *y, const double *drv,
                                 double *out);
RPR_API i64 rpr_energy(const rpr_model *m, const double *y, double *out);
/* the layout of m's vectors into out (RPR_N_LAYOUT, enum rpr_layout_entry) */
RPR_API i64 rpr_layout(const rpr_model *m, i64 *out);
/* in-place Cholesky factor of an SPD a (n x n), 0 if not positive definite; the solve of
 * a x = b into b with that factor */
RPR_INTERNAL int rpr_cholesky(double *a, i64 n);
RPR_INTERNAL void rpr_cholesky_solve(const double *a, double *b, i64 n);
/* doubles of scratch rpr_project / rpr_closure_residual_ws need */
RPR_INTERNAL i64 rpr_project_workspace(const rpr_model *m);
/* drift control: Gauss-Newton projection of q onto Phi = 0, then of qd onto the velocity
 * constraints, in place on y; returns the closure residual before the velocity step */
RPR_INTERNAL double rpr_project(const rpr_model *m, double *y, const double *drv,
                                i64 iterations, double *ws);
RPR_INTERNAL double rpr_closure_residual_ws(const rpr_model *m, const double *y,
                                            const double *drv, double *ws);

/* ------------------------------------------------- dense.c */
/* LU with partial pivoting in place of a (n x n, row-major; whole rows swapped, so
 * P A = L U), the row swaps in piv (n); 0 if a pivot is zero. The solve of A x = b into b. */
RPR_INTERNAL int rpr_lu(double *a, i64 *piv, i64 n);
RPR_INTERNAL void rpr_lu_solve(const double *a, const i64 *piv, i64 n, double *b);
/* the same for a complex a stored as (re, im) pairs, b as separate real and imaginary parts */
RPR_INTERNAL int rpr_lu_complex(double *a, i64 *piv, i64 n);
RPR_INTERNAL void rpr_lu_complex_solve(const double *a, const i64 *piv, i64 n, double *br,
                                       double *bi);

/* ------------------------------------------------- trajectory.c */
RPR_API void rpr_drive_eval(const double *dc, double tau, double *out);
RPR_API void rpr_hermite(double h, const double *start, const double *end, double *dc);
RPR_API void rpr_circle(const double *t, i64 count, double cx, double cy, double radius,
                        double omega, double phi, double *out);
RPR_API void rpr_chain_ik(const double *pose, i64 count, double ax, double ay, double phi_i,
                          double r_pc, double length, double *out);
/* the drive (3, 3) of the driven chain at t for the reference: rows pos, vel, acc of
 * (rho_d, theta_d, phi_p), as trajectory.driving computes it */
RPR_INTERNAL void rpr_reference_drive(const rpr_model *m, const rpr_reference *ref, double t,
                                      double *drive);

/* ------------------------------------------------- integrators */
/* One output interval [t0, t0 + span] with the drive polynomial dc (3, 6) of
 * rpr_hermite, in tau = t - t0. */
typedef struct {
    double t0;      /* start, s */
    double span;    /* length, s */
    double dc[18];  /* the drive's quintic per driving quantity, coefficients of tau^0..5 */
    double h_min;   /* step floor, s: below it the step has underflowed */
    double *memory; /* the method's memory (rpr_integrator.memory words) or NULL */
} rpr_interval;

typedef struct {
    const char *name;
    /* doubles of scratch `interval` needs (it may use all of it freely) */
    i64 (*workspace)(const rpr_model *m);
    /* 8-byte words it keeps between intervals and calls (Jacobian, factors, step history;
     * the owner zeroes them before the first call, so stepping equals batch); NULL: none */
    i64 (*memory)(const rpr_model *m);
    /* Advance y (2N) over the interval: on RPR_OK y is the (projected) state at t0 + span
     * and lam (mc) its multipliers there; *h is the step to start with in and the step to
     * continue with out; stats (enum rpr_stat) are incremented. Returns RPR_OK or a failure
     * status (the grid loop in run.c adds the residual, stroke and finiteness checks at the
     * output time). */
    i64 (*interval)(const rpr_model *m, const rpr_run_options *opt, const rpr_interval *iv,
                    double *y, double *lam, double *h, i64 *stats, double *ws);
} rpr_integrator;

RPR_INTERNAL extern const rpr_integrator *const rpr_integrators[RPR_N_METHODS];
/* the DOP853 tableau as used (A 12x12, B 12, C 12, E3 13, E5 13: 194 doubles), for the test
 * that compares it with scipy's */
RPR_API void rpr_dop853_tableau(double *out);

/* ------------------------------------------------- exprb_phi.c, exprb_chart.c (exprb.c) */
/* phi-functions of h a (n x n) applied to vectors, by scaling and squaring (exprb_phi.c).
 * A plan (rpr_phi_plan_size doubles of data) holds the scaled matrix and its exponentials;
 * rpr_phi_apply puts phi_1..phi_k (k <= RPR_PHI_MAX_ORDER) of h a, applied to x, into the k
 * rows (n) of out and, unless half is NULL, the same of h a / 2 into half. */
#define RPR_PHI_MAX_ORDER 5
#define RPR_PHI_MAX_LEVELS 24 /* doublings: ||h a||_1 up to 2^24 */
typedef struct {
    i64 n;
    int levels;
    double *data;
} rpr_phi_plan;
RPR_INTERNAL i64 rpr_phi_plan_size(i64 n);
RPR_INTERNAL i64 rpr_phi_workspace(i64 n);
/* 0 if a is not finite or ||h a|| needs more than RPR_PHI_MAX_LEVELS doublings */
RPR_INTERNAL int rpr_phi_prepare(const double *a, i64 n, double h, rpr_phi_plan *plan,
                                 double *ws);
RPR_INTERNAL void rpr_phi_apply(const rpr_phi_plan *plan, const double *x, i64 k, double *out,
                                double *half, double *ws);
/* the matrices phi_1..phi_p of h a (p n x n) and of h a / 2 (or NULL), with their own
 * scratch, for the test against scipy: RPR_OK, RPR_NO_MEMORY or RPR_BAD_OPTION */
RPR_API i64 rpr_phi_functions(const double *a, i64 n, double h, i64 p, double *out,
                              double *half);

/* The chart of a linearisation state y (exprb_chart.c): coordinate partition, tangent basis,
 * the right-hand side's derivatives along it. Arrays owned by the caller. */
typedef struct {
    i64 d;          /* independent coordinates, N - mc */
    i64 *dep;       /* (mc) dependent coordinates (indices into X): the first mc rigid ones */
    i64 *ind;       /* (d) independent coordinates, ascending */
    i64 *rowp;      /* (mc) row pivots of lu */
    double *lu;     /* (mc, mc) LU of the dependent columns of Phi_q(y) */
    double *jac;    /* (mc, N) Phi_q(y), X order */
    double *Z, *K;  /* (N, d) position part of tangent direction j, and its rate part */
    double *U;      /* (2N, 2d) F'(y) T: the derivative along each tangent direction */
    double *A;      /* (2d, 2d) T^+ U */
    double *v;      /* (2N) d/dt F(t, Pi_t(y)) */
} rpr_chart;

/* F at local time tau of the interval (multipliers into lam), counted in *evaluations */
RPR_INTERNAL int rpr_interval_rhs(const rpr_model *m, const rpr_interval *iv, double tau,
                                  const double *y, double *out, double *lam, double *ws,
                                  i64 *evaluations);
RPR_INTERNAL i64 rpr_chart_workspace(const rpr_model *m);
RPR_INTERNAL i64 rpr_chart_project_workspace(const rpr_model *m);
/* linearise F^ at (tau, y), y on the manifold, f0 = F(tau, y); 0 if a right-hand side failed
 * or the rigid columns lost rank; evaluations counts right-hand sides */
RPR_INTERNAL int rpr_chart_linearise(const rpr_model *m, const rpr_interval *iv, double tau,
                                     const double *y, const double *f0, rpr_chart *c,
                                     i64 *evaluations, double *ws);
/* u := Pi(u) at the drive drv with c's partition; 0 if it does not converge */
RPR_INTERNAL int rpr_chart_project(const rpr_model *m, const rpr_chart *c, const double *drv,
                                   double *u, double *ws);

/* ------------------------------------------------- run.c */
/* doubles of rpr_run_io.workspace the run needs, -1 for unknown options or a bad model */
RPR_API i64 rpr_run_workspace(const rpr_model *m, const rpr_run_options *opt);
/* 8-byte words of rpr_run_io.memory the method needs (0: none), -1 as above */
RPR_API i64 rpr_run_memory(const rpr_model *m, const rpr_run_options *opt);
RPR_API i64 rpr_run(const rpr_model *m, const rpr_run_options *opt, rpr_run_io *io);

/* ------------------------------------------------- registry.c */
/* names by id, NULL past the last one (how Python enumerates the enums) */
RPR_API const char *rpr_status_name(i64 status);
RPR_API const char *rpr_method_name(i64 method);
RPR_API const char *rpr_actuation_name(i64 actuation);
RPR_API const char *rpr_stat_name(i64 stat);
RPR_API const char *rpr_layout_name(i64 entry);
/* driving-constraint rows of an actuation mode (kinematics.Layout.driving), -1 if unknown */
RPR_API i64 rpr_actuation_rows(i64 actuation);
/* sizeof rpr_model, rpr_run_options, rpr_run_io, rpr_reference: _clib.py checks its
 * mirrors */
RPR_API void rpr_struct_sizes(i64 *out);

#endif
