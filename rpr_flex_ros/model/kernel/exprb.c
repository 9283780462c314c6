/* Adaptive exponential Rosenbrock method exprb43 (Hochbruck, Ostermann & Schweitzer 2009,
 * SIAM J. Numer. Anal. 47(1); as given in Hochbruck & Ostermann 2010, Acta Numerica 19,
 * 209-286) over one output interval.
 *
 * What is integrated: u' = F^(t, u) = F(t, Pi_t(u)), F = [qd, q''] the index-1 right-hand
 * side (rpr_accelerations) and Pi_t the chart projection of exprb_chart.c. On the constraint
 * manifold F^ = F, so from a consistent state F^ and F have the same solution; off it F^
 * keeps the modal coordinates (the chart's coordinates) and moves only the rigid ones, and
 * its Jacobian at the step's start y is of rank 2d: J = U T^+, with v = dF^/dt.
 *
 * One step of size h from (t, y), f = F^(t, y), with the remainder g(s, u) = F^(s, u) - J u
 * - v s and D_i = g(t + c_i h, U_i) - g(t, y):
 *   U2 = y + (h/2) phi_1(hJ/2) f + (h/2)^2 phi_2(hJ/2) v
 *   U3 = y + h phi_1(hJ) f + h^2 phi_2(hJ) v + h phi_1(hJ) D2
 *   y+ = y + h phi_1(hJ) f + h^2 phi_2(hJ) v + h phi_3(hJ) (16 D2 - 2 D3)
 *          + h phi_4(hJ) (-48 D2 + 12 D3)
 * of order 4; without its last term of order 3, so that term is the error estimate. The
 * linearisation (J, v) at the step's start, the link modes' oscillation and a held effort
 * included, is integrated exactly: the step follows how fast the configuration (and so J)
 * changes, not the 2.6 kHz mode. As J = U T^+ and A = T^+ U,
 *   phi_k(hJ) w = w / k! + h U phi_{k+1}(hA) T^+ w,
 * so only the 2d x 2d phi-functions of hA are formed (exprb_phi.c), with the rate rows of A
 * scaled by a power of 2, sigma ~ sqrt(||A_rate,position||), to balance its norm.
 *
 * As in the other two methods: steps end on the output times (the rest of the interval in
 * equal steps no longer than the controller's), the error is the RMS of the estimate over
 * atol + rtol max(|y|, |y+|), and each accepted state is projected (rpr_project). Nothing is
 * kept between intervals but the step size: J is new at every step.
 */
#include <math.h>
#include <string.h>

#include "kernel.h"

/* step control */
static const double SAFETY = 0.9;
static const double MIN_FACTOR = 0.2;
static const double MAX_FACTOR = 10.0;
static const double ERROR_EXPONENT = -0.25; /* 1 / (order of the estimate + 1) */
static const double FAILED_FACTOR = 0.2;    /* shrink after a failed stage or projection */

typedef struct {
    i64 N, mc, d, D;
} sizes;

static sizes sizes_of(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m), d = N - mc;
    sizes s = {N, mc, d, 2 * d};
    return s;
}

/* chart arrays, A scaled, the phi plan and its results, stage vectors (9 of 2N), tangent
 * vectors (5 of 2d), then the scratch of phi, the chart, F and the projections */
static i64 workspace(const rpr_model *m)
{
    const sizes z = sizes_of(m);
    const i64 N = z.N, mc = z.mc, d = z.d, D = z.D;
    const i64 chart = mc * mc + mc * N + 2 * N * d + 2 * N * D + D * D + 2 * N;
    const i64 phi = D * D + rpr_phi_plan_size(D) + 3 * RPR_PHI_MAX_ORDER * D
                    + rpr_phi_workspace(D);
    return chart + phi + 9 * 2 * N + 5 * D + rpr_chart_workspace(m)
           + rpr_chart_project_workspace(m) + rpr_accelerations_workspace(m)
           + rpr_project_workspace(m);
}

/* x = S^-1 T^+ w: w's independent coordinates, and their rates over sigma */
static void tangent(const rpr_chart *c, i64 N, double sigma, const double *w, double *x)
{
    for (i64 j = 0; j < c->d; j++) {
        x[j] = w[c->ind[j]];
        x[c->d + j] = w[N + c->ind[j]] / sigma;
    }
}

/* out += U S x */
static void lift(const rpr_chart *c, i64 N, double sigma, const double *x, double *out)
{
    const i64 d = c->d, D = 2 * d;
    double sx[D];
    for (i64 j = 0; j < d; j++) {
        sx[j] = x[j];
        sx[d + j] = sigma * x[d + j];
    }
    for (i64 i = 0; i < 2 * N; i++) {
        const double *row = c->U + i * D;
        double acc = 0.0;
        for (i64 j = 0; j < D; j++)
            acc += row[j] * sx[j];
        out[i] += acc;
    }
}

/* out = a row_j of r (the phi_j results of rpr_phi_apply, rows j = 1..), + out if add */
static void take(const double *r, i64 j, double a, i64 D, int add, double *out)
{
    for (i64 i = 0; i < D; i++)
        out[i] = (add ? out[i] : 0.0) + a * r[(j - 1) * D + i];
}

/* out = y + a f + b v (2N) */
static void affine(const double *y, double a, const double *f, double b, const double *v,
                   i64 n, double *out)
{
    for (i64 i = 0; i < n; i++)
        out[i] = y[i] + a * f[i] + b * v[i];
}

/* the power of 2 nearest to sqrt(||A_rate,position||_1): balances hA's norm */
static double balance(const double *A, i64 d)
{
    const i64 D = 2 * d;
    double norm = 0.0;
    for (i64 j = 0; j < d; j++) {
        double col = 0.0;
        for (i64 i = d; i < D; i++)
            col += fabs(A[i * D + j]);
        norm = rpr_max(norm, col);
    }
    if (!(norm > 0.0) || !isfinite(norm))
        return 1.0;
    return ldexp(1.0, (int)lround(0.5 * log2(norm)));
}

static double rms_error(const double *err, const double *y, const double *ynew, i64 n,
                        double rtol, double atol)
{
    double s = 0.0;
    for (i64 i = 0; i < n; i++) {
        const double a = err[i] / (atol + rtol * rpr_max(fabs(y[i]), fabs(ynew[i])));
        s += a * a;
    }
    return sqrt(s / (double)n);
}

typedef struct {
    const rpr_model *m;
    const rpr_interval *iv;
    double *lam, *ws;
    i64 *evaluations;
} rhs_ctx;

static int rhs(const rhs_ctx *c, double tau, const double *y, double *out)
{
    return rpr_interval_rhs(c->m, c->iv, tau, y, out, c->lam, c->ws, c->evaluations);
}

/* D = F^(tau, u) - f - J (u - y) - (tau - tau0) v, F^ at the chart projection of u (into
 * proj), 0 if the projection or F failed */
static int stage_remainder(const rhs_ctx *ctx, const rpr_chart *c, double sigma, double tau,
                           double dt, const double *u, const double *y, const double *f,
                           double *proj, double *x, double *out, double *chart_ws)
{
    const i64 N = rpr_coords(ctx->m);
    double drv[9];
    memcpy(proj, u, sizeof(double) * (size_t)(2 * N));
    rpr_drive_eval(ctx->iv->dc, tau, drv);
    if (!rpr_chart_project(ctx->m, c, drv, proj, chart_ws) || !rhs(ctx, tau, proj, out))
        return 0;
    for (i64 i = 0; i < 2 * N; i++) {
        out[i] -= f[i] + dt * c->v[i];
        proj[i] = y[i] - u[i]; /* -(u - y), lifted below */
    }
    tangent(c, N, sigma, proj, x);
    lift(c, N, sigma, x, out);
    return 1;
}

static i64 interval(const rpr_model *m, const rpr_run_options *opt, const rpr_interval *iv,
                    double *y, double *lam, double *h_io, i64 *stats, double *wsp)
{
    const sizes z = sizes_of(m);
    const i64 N = z.N, mc = z.mc, d = z.d, D = z.D, S2 = 2 * N, DD = D * D;
    const double span = iv->span, rtol = opt->rtol, atol = opt->atol;
    i64 dep[mc], ind[d], rowp[mc];
    rpr_chart c = {d, dep, ind, rowp, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    double *o = wsp;
    c.lu = o; o += mc * mc;
    c.jac = o; o += mc * N;
    c.Z = o; o += N * d;
    c.K = o; o += N * d;
    c.U = o; o += S2 * D;
    c.A = o; o += DD;
    c.v = o; o += S2;
    double *As = o; o += DD;
    rpr_phi_plan plan = {D, 0, o};
    o += rpr_phi_plan_size(D);
    double *ph = o; o += RPR_PHI_MAX_ORDER * D;  /* phi_j(h A_s) x, rows j = 1.. */
    double *phh = o; o += RPR_PHI_MAX_ORDER * D; /* phi_j(h A_s / 2) x */
    double *p2 = o; o += RPR_PHI_MAX_ORDER * D;  /* phi_j(h A_s) T^+ D2 */
    double *phi_ws = o; o += rpr_phi_workspace(D);
    double *f = o; o += S2;
    double *u2 = o; o += S2;
    double *u3 = o; o += S2;
    double *base = o; o += S2;
    double *d2 = o; o += S2;
    double *d3 = o; o += S2;
    double *ynew = o; o += S2;
    double *err = o; o += S2;
    double *proj = o; o += S2;
    double *xf = o; o += D;
    double *xv = o; o += D;
    double *x1 = o; o += D;
    double *x2 = o; o += D;
    double *x3 = o; o += D;
    double *chart_ws = o; o += rpr_chart_workspace(m);
    double *cp_ws = o; o += rpr_chart_project_workspace(m);
    double *acc_ws = o; o += rpr_accelerations_workspace(m);
    double *proj_ws = o;
    const rhs_ctx ctx = {m, iv, lam, acc_ws, &stats[RPR_STAT_EVALUATIONS]};
    double h_want = *h_io, tau = 0.0, sigma = 1.0, h_phi = 0.0, drv[9];
    int linearised = 0;
    i64 steps = 0;

    if (!rhs(&ctx, 0.0, y, f))
        return RPR_SINGULAR;
    while (tau < span) {
        if (steps >= opt->max_steps) {
            *h_io = h_want;
            return RPR_TOO_MANY_STEPS;
        }
        steps++;
        if (h_want < iv->h_min) {
            *h_io = h_want;
            return RPR_STEP_UNDERFLOW;
        }
        const double rest = span - tau;
        const double parts = rpr_max(1.0, ceil(rest / h_want - 1e-6));
        const double h = rest / parts;
        if (!linearised) {
            if (!rpr_chart_linearise(m, iv, tau, y, f, &c, &stats[RPR_STAT_EVALUATIONS],
                                     chart_ws)) {
                *h_io = h_want;
                return RPR_SINGULAR;
            }
            stats[RPR_STAT_JACOBIANS] += 1;
            sigma = balance(c.A, d);
            for (i64 i = 0; i < D; i++)
                for (i64 j = 0; j < D; j++) {
                    double a = c.A[i * D + j];
                    if (i < d && j >= d)
                        a *= sigma;
                    else if (i >= d && j < d)
                        a /= sigma;
                    As[i * D + j] = a;
                }
            tangent(&c, N, sigma, f, xf);
            tangent(&c, N, sigma, c.v, xv);
            linearised = 1;
            h_phi = 0.0;
        }
        if (h != h_phi) {
            if (!rpr_phi_prepare(As, D, h, &plan, phi_ws)) {
                stats[RPR_STAT_REJECTED] += 1;
                h_want = FAILED_FACTOR * h;
                continue;
            }
            stats[RPR_STAT_PHI] += 1;
            h_phi = h;
        }
        const double hh = 0.5 * h, h2 = h * h;
        /* U2, and base: the part of U3 and y+ common to both */
        affine(y, hh, f, 0.5 * hh * hh, c.v, S2, u2);
        affine(y, h, f, 0.5 * h2, c.v, S2, base);
        rpr_phi_apply(&plan, xf, 2, ph, phh, phi_ws);
        take(phh, 2, hh * hh, D, 0, x1);
        take(ph, 2, h2, D, 0, x2);
        rpr_phi_apply(&plan, xv, 3, ph, phh, phi_ws);
        take(phh, 3, hh * hh * hh, D, 1, x1);
        take(ph, 3, h2 * h, D, 1, x2);
        lift(&c, N, sigma, x1, u2);
        lift(&c, N, sigma, x2, base);
        int ok = stage_remainder(&ctx, &c, sigma, tau + hh, hh, u2, y, f, proj, x1, d2, cp_ws);
        if (ok) {
            /* U3 = base + h phi_1(hJ) D2; phi_1..phi_5 on D2 serve y+ and the estimate too */
            for (i64 i = 0; i < S2; i++)
                u3[i] = base[i] + h * d2[i];
            tangent(&c, N, sigma, d2, x2);
            rpr_phi_apply(&plan, x2, 5, p2, NULL, phi_ws);
            take(p2, 2, h2, D, 0, x1);
            lift(&c, N, sigma, x1, u3);
            ok = stage_remainder(&ctx, &c, sigma, tau + h, h, u3, y, f, proj, x1, d3, cp_ws);
        }
        double e_norm = INFINITY;
        if (ok) {
            /* with w3 = 16 D2 - 2 D3, w4 = -48 D2 + 12 D3:
             * err = h phi_4(hJ) w4, y+ = base + h phi_3(hJ) w3 + err */
            tangent(&c, N, sigma, d3, x3);
            rpr_phi_apply(&plan, x3, 5, ph, NULL, phi_ws);
            for (i64 i = 0; i < S2; i++) {
                err[i] = h / 24.0 * (-48.0 * d2[i] + 12.0 * d3[i]);
                ynew[i] = base[i] + h / 6.0 * (16.0 * d2[i] - 2.0 * d3[i]);
            }
            take(p2, 5, -48.0 * h2, D, 0, x1);
            take(ph, 5, 12.0 * h2, D, 1, x1);
            lift(&c, N, sigma, x1, err);
            take(p2, 4, 16.0 * h2, D, 0, x1);
            take(ph, 4, -2.0 * h2, D, 1, x1);
            lift(&c, N, sigma, x1, ynew);
            for (i64 i = 0; i < S2; i++)
                ynew[i] += err[i];
            e_norm = rms_error(err, y, ynew, S2, rtol, atol);
        }
        if (!ok || !isfinite(e_norm)) {
            stats[RPR_STAT_REJECTED] += 1;
            h_want = FAILED_FACTOR * h;
            continue;
        }
        if (e_norm > 1.0) {
            stats[RPR_STAT_REJECTED] += 1;
            h_want = h * rpr_max(MIN_FACTOR, SAFETY * pow(e_norm, ERROR_EXPONENT));
            continue;
        }
        const double factor = e_norm == 0.0
            ? MAX_FACTOR : rpr_min(MAX_FACTOR, SAFETY * pow(e_norm, ERROR_EXPONENT));
        tau = (span - tau - h <= 1e-12 * span) ? span : tau + h;
        memcpy(y, ynew, sizeof(double) * (size_t)S2);
        rpr_drive_eval(iv->dc, tau, drv);
        rpr_project(m, y, drv, opt->projection_iterations, proj_ws);
        if (!rhs(&ctx, tau, y, f)) {
            *h_io = h_want;
            return RPR_SINGULAR;
        }
        stats[RPR_STAT_ACCEPTED] += 1;
        linearised = 0;
        h_want = h * factor;
    }
    *h_io = h_want;
    return RPR_OK;
}

const rpr_integrator rpr_exprb = {
    .name = "exprb",
    .workspace = workspace,
    .interval = interval,
};
