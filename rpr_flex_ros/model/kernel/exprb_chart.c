/* The chart exprb.c integrates in: a partition of the coordinates X into mc dependent ones
 * and d = N - mc independent ones (Wehage & Haug 1982, J. Mech. Design 104): the dependent
 * ones are the first mc rigid coordinates, i.e. all of them when the drive prescribes
 * rho_d, theta_d, phi_p (the prescribed rigid Jacobian is regular away from singular poses)
 * and every chain's rho_i, theta_i in effort mode (closure alone: chain i's 2 x 2 block has
 * determinant rho_i + l > 0, so the platform pose is always a valid chart); the modal
 * coordinates eta are always independent. Pi_t(u), the
 * chart projection, keeps u's independent coordinates and rates and solves the constraints
 * (position, then velocity level) for the dependent ones. The linearisation of
 * F^(t, u) = F(t, Pi_t(u)) at a state y on the manifold is then of rank 2d: with the tangent
 * basis T (2N x 2d; column j moves independent coordinate j, or its rate, and the dependent
 * ones with it so that both constraint levels hold to first order) and T^+ (2N -> 2d: read
 * the independent coordinates and rates),
 *   F^'(y) = U T^+,  U = F'(y) T  (2d directional derivatives of F),  A = T^+ U (2d x 2d).
 * The modal coordinates, where the link stiffness acts, are coordinates of the chart, so
 * composing F with Pi_t adds no curvature to the stiff terms.
 */
#include <math.h>
#include <string.h>

#include "kernel.h"

/* chord-Newton iterations of the chart projection and the constraint residual that ends
 * them (m; rad for angle rows), as rpr_project's */
#define CHART_ITERATIONS 10
static const double CHART_CONVERGED = 1e-14;
/* forward-difference step of the directional derivatives: sqrt(DBL_EPSILON) times the
 * largest coordinate (rate) of the state, at least FD_FLOOR (m or rad; per s for rates): the
 * rounding of y + step t in the rigid coordinates stays ~1e-8 of the step, and the
 * truncation (F'' ~ omega^2 / l along a modal direction) ~1e-8 of the derivative */
static const double FD_FLOOR = 1e-3;
/* central-difference time step of dF^/dt, s: its truncation (drive time scale ~ 16 ms at
 * 10 Hz) ~1e-7 relative, its rounding ~1e-12 */
static const double TIME_STEP = 1e-5;
static const double SQRT_EPS = 1.4901161193847656e-08; /* sqrt(DBL_EPSILON) */

/* Phi_q's dependent columns (jac: mc x N) into sub (mc x mc), factorised (rpr_lu): at the
 * step's start (chord Newton, tangent basis) and at each projected stage (its rates) */
static int factor_dependent(const rpr_model *m, const rpr_chart *c, const double *jac,
                            double *sub, i64 *piv)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    for (i64 r = 0; r < mc; r++)
        for (i64 k = 0; k < mc; k++)
            sub[r * mc + k] = jac[r * N + c->dep[k]];
    return rpr_lu(sub, piv, mc);
}

/* rpr_chart_project's scratch: phi, b (mc), jac (mc N), dependent_rates' (mc mc + mc) */
i64 rpr_chart_project_workspace(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return 3 * mc + mc * N + mc * mc;
}

/* rpr_chart_linearise's: phi, lam (mc), jac (mc N), yy, fy, dir (2N), F's */
i64 rpr_chart_workspace(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return 2 * mc + mc * N + 6 * N + rpr_accelerations_workspace(m);
}

/* the state's largest coordinate (half 0) or rate (half 1) times sqrt(eps), at least the floor */
static double fd_step(const double *y, i64 N, int half)
{
    double big = FD_FLOOR;
    for (i64 i = 0; i < N; i++)
        big = rpr_max(big, fabs(y[half * N + i]));
    return SQRT_EPS * big;
}

/* the velocity-level dependent rates of u at its (projected) q from the factor of the
 * dependent columns of jac: Phi_q qd = target */
static int dependent_rates(const rpr_model *m, const rpr_chart *c, const double *drv,
                           const double *jac, double *u, double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m), rows = rpr_closure_rows(m);
    double *sub = ws, *b = sub + mc * mc;
    i64 piv[mc];
    if (!factor_dependent(m, c, jac, sub, piv))
        return 0;
    memset(b, 0, sizeof(double) * (size_t)mc);
    rpr_actuation_of(m)->velocity(m, drv, b + rows); /* minus the driving rows' target */
    for (i64 r = 0; r < mc; r++) {
        double acc = -b[r];
        for (i64 j = 0; j < c->d; j++)
            acc -= jac[r * N + c->ind[j]] * u[N + c->ind[j]];
        b[r] = acc;
    }
    rpr_lu_solve(sub, piv, mc, b);
    for (i64 k = 0; k < mc; k++)
        u[N + c->dep[k]] = b[k];
    return 1;
}

int rpr_chart_project(const rpr_model *m, const rpr_chart *c, const double *drv, double *u,
                      double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    double *phi = ws, *jac = phi + mc, *b = jac + mc * N, *rates_ws = b + mc;
    for (i64 it = 0;; it++) {
        rpr_constraints(m, u, drv, phi, jac);
        double res = 0.0;
        for (i64 k = 0; k < mc; k++)
            res = rpr_max(res, fabs(phi[k]));
        if (!isfinite(res))
            return 0;
        if (res <= CHART_CONVERGED)
            break;
        if (it == CHART_ITERATIONS)
            return 0;
        memcpy(b, phi, sizeof(double) * (size_t)mc);
        rpr_lu_solve(c->lu, c->rowp, mc, b);
        for (i64 k = 0; k < mc; k++)
            u[c->dep[k]] -= b[k];
    }
    return dependent_rates(m, c, drv, jac, u, rates_ws);
}

/* out = -H x, H x = d/de Phi_q(q + e x) qd by a forward difference of step e (mc) */
static void minus_rate_sensitivity(const rpr_model *m, const rpr_chart *c, const double *y,
                                   const double *x, const double *drv, double e, double *yy,
                                   double *phi, double *jac, double *out)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    memcpy(yy, y, sizeof(double) * (size_t)N);
    for (i64 i = 0; i < N; i++)
        yy[i] += e * x[i];
    rpr_constraints(m, yy, drv, phi, jac);
    for (i64 r = 0; r < mc; r++) {
        double moved = 0.0, here = 0.0;
        for (i64 i = 0; i < N; i++) {
            moved += jac[r * N + i] * y[N + i];
            here += c->jac[r * N + i] * y[N + i];
        }
        out[r] = -(moved - here) / e;
    }
}

/* dir = d/dt Pi_t(y) for y on the manifold: at fixed independent coordinates and rates, the
 * dependent ones follow Phi(q, t) = 0 (dq = -G_dep^-1 Phi_t) and Phi_q qd = target(t)
 * (dqd = G_dep^-1 (target' - H dq)); Phi_t and target' by central differences in t */
static void time_direction(const rpr_model *m, const rpr_interval *iv, double tau,
                           const double *y, const rpr_chart *c, double e, double *yy,
                           double *phi, double *jac, double *dir)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    const i64 rows = rpr_closure_rows(m);
    double phi_t[mc], target_t[mc], b[mc], drs[9];
    memset(phi_t, 0, sizeof phi_t);
    memset(target_t, 0, sizeof target_t);
    for (int side = -1; side <= 1; side += 2) {
        const double w = side / (2.0 * TIME_STEP);
        rpr_drive_eval(iv->dc, tau + side * TIME_STEP, drs);
        rpr_constraints(m, y, drs, phi, jac);
        memset(b, 0, sizeof b);
        rpr_actuation_of(m)->velocity(m, drs, b + rows); /* minus the driving rows' target */
        for (i64 r = 0; r < mc; r++) {
            phi_t[r] += w * phi[r];
            target_t[r] -= w * b[r];
        }
    }
    memset(dir, 0, sizeof(double) * (size_t)(2 * N));
    for (i64 r = 0; r < mc; r++)
        b[r] = -phi_t[r];
    rpr_lu_solve(c->lu, c->rowp, mc, b);
    for (i64 k = 0; k < mc; k++)
        dir[c->dep[k]] = b[k];
    double drv[9];
    rpr_drive_eval(iv->dc, tau, drv);
    minus_rate_sensitivity(m, c, y, dir, drv, e, yy, phi, jac, b);
    for (i64 r = 0; r < mc; r++)
        b[r] += target_t[r];
    rpr_lu_solve(c->lu, c->rowp, mc, b);
    for (i64 k = 0; k < mc; k++)
        dir[N + c->dep[k]] = b[k];
}

int rpr_interval_rhs(const rpr_model *m, const rpr_interval *iv, double tau, const double *y,
                     double *out, double *lam, double *ws, i64 *evaluations)
{
    double drv[9];
    rpr_drive_eval(iv->dc, tau, drv);
    *evaluations += 1;
    return rpr_accelerations(m, y, iv->t0 + tau, drv, out, lam, ws);
}

/* the interval's right-hand side has no explicit time dependence: a constant drive (e.g. a
 * held effort) and no harmonic load */
static int autonomous(const rpr_model *m, const rpr_interval *iv)
{
    for (int k = 0; k < 3; k++) {
        for (int p = 1; p < 6; p++)
            if (iv->dc[6 * k + p] != 0.0)
                return 0;
        if (m->harmonic[k] != 0.0 && m->harmonic_omega != 0.0)
            return 0;
    }
    return 1;
}

int rpr_chart_linearise(const rpr_model *m, const rpr_interval *iv, double tau,
                        const double *y, const double *f0, rpr_chart *c, i64 *evaluations,
                        double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m), d = c->d, D = 2 * d;
    double *phi = ws, *jac = phi + mc, *yy = jac + mc * N, *fy = yy + 2 * N;
    double *lam = fy + 2 * N, *acc_ws = lam + mc;
    double *dir = acc_ws + rpr_accelerations_workspace(m);
    double drv[9];
    rpr_drive_eval(iv->dc, tau, drv);
    rpr_constraints(m, y, drv, phi, c->jac);
    for (i64 k = 0; k < mc; k++)
        c->dep[k] = k;
    for (i64 j = 0; j < d; j++)
        c->ind[j] = mc + j;
    if (!factor_dependent(m, c, c->jac, c->lu, c->rowp))
        return 0;
    /* tangent basis: Z (position level), K (the rates that keep the velocity level) */
    const double eq = fd_step(y, N, 0);
    memset(c->Z, 0, sizeof(double) * (size_t)(N * d));
    memset(c->K, 0, sizeof(double) * (size_t)(N * d));
    for (i64 j = 0; j < d; j++) {
        double b[mc];
        for (i64 r = 0; r < mc; r++)
            b[r] = -c->jac[r * N + c->ind[j]];
        rpr_lu_solve(c->lu, c->rowp, mc, b);
        c->Z[c->ind[j] * d + j] = 1.0;
        for (i64 k = 0; k < mc; k++)
            c->Z[c->dep[k] * d + j] = b[k];
        /* K_j: the dependent rates that keep Phi_q qd with q moved along Z_j */
        double zj[N];
        for (i64 i = 0; i < N; i++)
            zj[i] = c->Z[i * d + j];
        minus_rate_sensitivity(m, c, y, zj, drv, eq, yy, phi, jac, b);
        rpr_lu_solve(c->lu, c->rowp, mc, b);
        for (i64 k = 0; k < mc; k++)
            c->K[c->dep[k] * d + j] = b[k];
    }
    /* U = F'(y) T by forward differences along the 2d directions */
    const double ev = fd_step(y, N, 1);
    for (i64 j = 0; j < D; j++) {
        const int rate = j >= d;
        const i64 col = rate ? j - d : j;
        const double e = rate ? ev : eq;
        memcpy(yy, y, sizeof(double) * (size_t)(2 * N));
        for (i64 i = 0; i < N; i++) {
            if (rate)
                yy[N + i] += e * c->Z[i * d + col];
            else {
                yy[i] += e * c->Z[i * d + col];
                yy[N + i] += e * c->K[i * d + col];
            }
        }
        if (!rpr_interval_rhs(m, iv, tau, yy, fy, lam, acc_ws, evaluations))
            return 0;
        for (i64 i = 0; i < 2 * N; i++)
            c->U[i * D + j] = (fy[i] - f0[i]) / e;
    }
    for (i64 i = 0; i < d; i++)
        for (i64 j = 0; j < D; j++) {
            c->A[i * D + j] = c->U[c->ind[i] * D + j];
            c->A[(d + i) * D + j] = c->U[(N + c->ind[i]) * D + j];
        }
    /* dF^/dt = d/dt F(t, Pi_t(y)): F along (1, dir), central difference */
    memset(c->v, 0, sizeof(double) * (size_t)(2 * N));
    if (autonomous(m, iv))
        return 1;
    time_direction(m, iv, tau, y, c, eq, yy, phi, jac, dir);
    for (int side = -1; side <= 1; side += 2) {
        const double ts = tau + side * TIME_STEP;
        for (i64 i = 0; i < 2 * N; i++)
            yy[i] = y[i] + side * TIME_STEP * dir[i];
        if (!rpr_interval_rhs(m, iv, ts, yy, fy, lam, acc_ws, evaluations))
            return 0;
        for (i64 i = 0; i < 2 * N; i++)
            c->v[i] += side * fy[i] / (2.0 * TIME_STEP);
    }
    return 1;
}
