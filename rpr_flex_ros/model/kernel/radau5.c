/* Radau IIA (3 stages, order 5) for the n-RPR DAE in its index-1 form y' = f(t, y)
 * (f = [qd, q''] from the KKT/Schur solve, rpr_accelerations), with the same projection onto
 * the position and velocity constraints after each accepted step as the DOP853 driver.
 *
 * The scheme, step control and constants follow Hairer & Wanner's RADAU5 as transcribed in
 * scipy.integrate.Radau: simplified Newton on the transformed stage system (one real and one
 * complex LU of (mu/h) I - J), starting values from the last step's collocation polynomial,
 * the filtered embedded error estimate, the predictive (Gustafsson) step-size controller.
 * J is a forward-difference Jacobian of f, reused across steps (and output intervals) until
 * the Newton iteration converges slowly; the LU factors are reused while h is unchanged.
 * Inside each output interval the step is the interval's remaining span divided into equal
 * parts no longer than the controller's step, so a steady step size keeps its LU across the
 * 1 kHz grid.
 *
 * Everything carried from one interval (and call) to the next (J, both LUs, the collocation
 * polynomial, the controller's memory) lives in the method's memory (rpr_run_io.memory),
 * zeroed by its owner before the first call: a run stepped interval by interval and a batch
 * run over the same grid are then bit-identical. Complex arithmetic is written out in real
 * pairs (no <complex.h>, whose multiplication checks for infinities on every operation).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

/* Newton iterations per attempt, step factor limits, the factor band that keeps h */
#define NEWTON_MAXITER 6
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define KEEP_FACTOR 1.2
/* J is recomputed after a step whose Newton iteration needed more than 2 iterations and
 * contracted slower than this rate */
#define SLOW_RATE 1e-3
/* relative change of h below which the LU factors are kept (rounding of span / steps) */
#define SAME_H 1e-9

/* T and its inverse: the transformation of the stage system to the eigenbasis of the Radau
 * matrix (one real, one complex pair of eigenvalues), to 17 digits as in scipy */
static const double T[3][3] = {
    {0.09443876248897524, -0.14125529502095421, 0.03002919410514742},
    {0.25021312296533332, 0.20412935229379994, -0.38294211275726192},
    {1.0, 1.0, 0.0}};
static const double TI[3][3] = {
    {4.17871859155190428, 0.32768282076106237, 0.52337644549944951},
    {-4.17871859155190428, -0.32768282076106237, 0.47662355450055044},
    {0.50287263494578682, -2.57192694985560522, 0.59603920482822492}};

/* memory header */
enum { S_HAVE_POLY, S_H_OLD, S_ERR_OLD, S_CURRENT_JAC, S_HAVE_JAC, S_HAVE_LU, S_H_LU,
       S_HEADER };

/* nodes c, error weights e, collocation polynomial p, the eigenvalues mu of the inverse
 * Radau matrix (real, complex) */
typedef struct {
    double c[3], e[3], p[3][3], mu_re, mu_c_re, mu_c_im;
} radau_consts;

static radau_consts consts(void)
{
    const double s6 = sqrt(6.0);
    radau_consts k = {
        {(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0},
        {(-13.0 - 7.0 * s6) / 3.0, (-13.0 + 7.0 * s6) / 3.0, -1.0 / 3.0},
        {{13.0 / 3.0 + 7.0 * s6 / 3.0, -23.0 / 3.0 - 22.0 * s6 / 3.0, 10.0 / 3.0 + 5.0 * s6},
         {13.0 / 3.0 - 7.0 * s6 / 3.0, -23.0 / 3.0 + 22.0 * s6 / 3.0, 10.0 / 3.0 - 5.0 * s6},
         {1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0}},
        3.0 + cbrt(9.0) - cbrt(3.0),
        3.0 + 0.5 * (cbrt(3.0) - cbrt(9.0)),
        -0.5 * (pow(3.0, 5.0 / 6.0) + pow(3.0, 7.0 / 6.0))};
    return k;
}

/* header, J, real LU + pivots, complex LU (pairs) + pivots, y_old, polynomial Q (3 n) */
static i64 memory(const rpr_model *m)
{
    const i64 n = 2 * rpr_coords(m);
    return S_HEADER + n * n + n * n + n + 2 * n * n + n + n + 3 * n;
}

/* Z, F, W, dW (3 n each), scale, ynew, f, err, ycol, fcol, ys (n each), lam_fd (mc), then
 * the scratch of rpr_accelerations and rpr_project */
static i64 workspace(const rpr_model *m)
{
    const i64 n = 2 * rpr_coords(m);
    return 19 * n + rpr_cons(m) + rpr_accelerations_workspace(m) + rpr_project_workspace(m);
}

/* LU with partial pivoting in place (real, row-major; whole rows swapped, so P A = L U and
 * a solve permutes b first); piv as doubles. 0 if singular. */
static int lu_real(double *a, double *piv, i64 n)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = k;
        double big = fabs(a[k * n + k]);
        for (i64 i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > big) {
                big = fabs(a[i * n + k]);
                p = i;
            }
        if (big == 0.0)
            return 0;
        piv[k] = (double)p;
        if (p != k)
            for (i64 j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
        const double inv = 1.0 / a[k * n + k];
        for (i64 i = k + 1; i < n; i++) {
            double f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if (f != 0.0)
                for (i64 j = k + 1; j < n; j++)
                    a[i * n + j] -= f * a[k * n + j];
        }
    }
    return 1;
}

static void lu_real_solve(const double *a, const double *piv, i64 n, double *b)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = (i64)piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
    }
    for (i64 k = 0; k < n; k++)
        for (i64 i = k + 1; i < n; i++)
            b[i] -= a[i * n + k] * b[k];
    for (i64 k = n - 1; k >= 0; k--) {
        double acc = b[k];
        for (i64 j = k + 1; j < n; j++)
            acc -= a[k * n + j] * b[j];
        b[k] = acc / a[k * n + k];
    }
}

/* the same for a complex matrix stored as (re, im) pairs */
static int lu_complex(double *a, double *piv, i64 n)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = k;
        double big = fabs(a[2 * (k * n + k)]) + fabs(a[2 * (k * n + k) + 1]);
        for (i64 i = k + 1; i < n; i++) {
            double v = fabs(a[2 * (i * n + k)]) + fabs(a[2 * (i * n + k) + 1]);
            if (v > big) {
                big = v;
                p = i;
            }
        }
        if (big == 0.0)
            return 0;
        piv[k] = (double)p;
        if (p != k)
            for (i64 j = 0; j < 2 * n; j++) {
                double t = a[2 * k * n + j];
                a[2 * k * n + j] = a[2 * p * n + j];
                a[2 * p * n + j] = t;
            }
        const double pr = a[2 * (k * n + k)], pi = a[2 * (k * n + k) + 1];
        const double d = pr * pr + pi * pi, ir = pr / d, ii = -pi / d;
        for (i64 i = k + 1; i < n; i++) {
            double *f = a + 2 * (i * n + k);
            const double fr = f[0] * ir - f[1] * ii, fi = f[0] * ii + f[1] * ir;
            f[0] = fr;
            f[1] = fi;
            if (fr != 0.0 || fi != 0.0)
                for (i64 j = k + 1; j < n; j++) {
                    double *x = a + 2 * (i * n + j);
                    const double *u = a + 2 * (k * n + j);
                    x[0] -= fr * u[0] - fi * u[1];
                    x[1] -= fr * u[1] + fi * u[0];
                }
        }
    }
    return 1;
}

static void lu_complex_solve(const double *a, const double *piv, i64 n, double *br, double *bi)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = (i64)piv[k];
        if (p != k) {
            double t = br[k];
            br[k] = br[p];
            br[p] = t;
            t = bi[k];
            bi[k] = bi[p];
            bi[p] = t;
        }
    }
    for (i64 k = 0; k < n; k++) {
        for (i64 i = k + 1; i < n; i++) {
            const double *f = a + 2 * (i * n + k);
            br[i] -= f[0] * br[k] - f[1] * bi[k];
            bi[i] -= f[0] * bi[k] + f[1] * br[k];
        }
    }
    for (i64 k = n - 1; k >= 0; k--) {
        double ar = br[k], ai = bi[k];
        for (i64 j = k + 1; j < n; j++) {
            const double *u = a + 2 * (k * n + j);
            ar -= u[0] * br[j] - u[1] * bi[j];
            ai -= u[0] * bi[j] + u[1] * br[j];
        }
        const double *d = a + 2 * (k * n + k);
        const double dd = d[0] * d[0] + d[1] * d[1];
        br[k] = (ar * d[0] + ai * d[1]) / dd;
        bi[k] = (ai * d[0] - ar * d[1]) / dd;
    }
}

static double rms(const double *v, const double *scale, i64 n)
{
    double s = 0.0;
    for (i64 i = 0; i < n; i++) {
        double a = v[i] / scale[i];
        s += a * a;
    }
    return sqrt(s / (double)n);
}

typedef struct {
    const rpr_model *m;
    const rpr_interval *iv;
    double *drv, *lam, *lam_fd, *ws;
    i64 *evaluations;
} rhs_ctx;

/* f at local time tau of the interval (multipliers into lam) */
static int rhs(const rhs_ctx *c, double tau, const double *y, double *out)
{
    rpr_drive_eval(c->iv->dc, tau, c->drv);
    *c->evaluations += 1;
    return rpr_accelerations(c->m, y, c->iv->t0 + tau, c->drv, out, c->lam, c->ws);
}

/* forward-difference J = df/dy at (tau, y) with f0 = f(tau, y); the upper half [0 I] is
 * exact. ycol and fcol are scratch of n doubles; the multipliers of f0 are kept. */
static int jacobian(const rhs_ctx *ctx, double tau, const double *y, const double *f0, i64 n,
                    double *J, double *ycol, double *fcol)
{
    rhs_ctx fd = *ctx, *c = &fd;
    fd.lam = ctx->lam_fd;
    const i64 half = n / 2;
    const double eps = sqrt(2.220446049250313e-16);
    memset(J, 0, sizeof(double) * (size_t)(n * n));
    for (i64 i = 0; i < half; i++)
        J[i * n + half + i] = 1.0;
    memcpy(ycol, y, sizeof(double) * (size_t)n);
    for (i64 j = 0; j < n; j++) {
        const double d = eps * rpr_max(fabs(y[j]), 1e-3);
        ycol[j] = y[j] + d;
        const double step = ycol[j] - y[j];
        if (!rhs(c, tau, ycol, fcol))
            return 0;
        ycol[j] = y[j];
        for (i64 i = half; i < n; i++)
            J[i * n + j] = (fcol[i] - f0[i]) / step;
    }
    return 1;
}

/* (mu_re/h) I - J and (mu_c/h) I - J factorised into the state buffer */
static int factorise(const radau_consts *k, const double *J, double h, i64 n, double *lur,
                     double *pivr, double *luc, double *pivc)
{
    const double ar = k->mu_re / h, cr = k->mu_c_re / h, ci = k->mu_c_im / h;
    for (i64 i = 0; i < n * n; i++) {
        lur[i] = -J[i];
        luc[2 * i] = -J[i];
        luc[2 * i + 1] = 0.0;
    }
    for (i64 i = 0; i < n; i++) {
        lur[i * n + i] += ar;
        luc[2 * (i * n + i)] += cr;
        luc[2 * (i * n + i) + 1] += ci;
    }
    return lu_real(lur, pivr, n) && lu_complex(luc, pivc, n);
}

/* One output interval (kernel.h's contract): steps of at most the controller's size, equal
 * within what is left of the interval; stats[4], stats[5] count LU factorisations (a real
 * and a complex one) and Jacobians. */
static i64 interval(const rpr_model *m, const rpr_run_options *opt, const rpr_interval *iv,
                    double *y, double *lam, double *h_io, i64 *stats, double *wsp)
{
    const radau_consts K = consts();
    const i64 n = 2 * rpr_coords(m);
    const double rtol = opt->rtol, atol = opt->atol, span = iv->span;
    double h_want = *h_io;
    double *Z = wsp, *F = Z + 3 * n, *W = F + 3 * n, *dW = W + 3 * n;
    double *scale = dW + 3 * n, *ynew = scale + n, *f = ynew + n, *err = f + n;
    double *ycol = err + n, *fcol = ycol + n, *ys = fcol + n;
    double *lam_fd = ys + n, *ws = lam_fd + rpr_cons(m);
    double *proj = ws + rpr_accelerations_workspace(m);
    double *hdr = iv->memory, *J = hdr + S_HEADER, *lur = J + n * n, *pivr = lur + n * n;
    double *luc = pivr + n, *pivc = luc + 2 * n * n, *y_old = pivc + n, *Q = y_old + n;
    double drv[9];
    const double newton_tol = rpr_max(10.0 * 2.220446049250313e-16 / rtol,
                                      rpr_min(0.03, sqrt(rtol)));
    const rhs_ctx ctx = {m, iv, drv, lam, lam_fd, ws, &stats[2]};
    double tau = 0.0;
    i64 steps = 0;

    if (!rhs(&ctx, 0.0, y, f))
        return RPR_SINGULAR;
    if (hdr[S_HAVE_JAC] == 0.0) {
        if (!jacobian(&ctx, 0.0, y, f, n, J, ycol, fcol))
            return RPR_SINGULAR;
        stats[5] += 1;
        hdr[S_HAVE_JAC] = 1.0;
        hdr[S_CURRENT_JAC] = 1.0;
        hdr[S_HAVE_LU] = 0.0;
    }
    while (tau < span) {
        int rejected = 0, accepted = 0, n_iter = 0;
        double rate = 0.0, err_norm = 0.0, h = 0.0, safety = 0.9;
        while (!accepted) {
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
            double parts = ceil(rest / h_want - 1e-6);
            if (parts < 1.0)
                parts = 1.0;
            h = rest / parts;
            for (i64 i = 0; i < n; i++)
                scale[i] = atol + fabs(y[i]) * rtol;
            int converged = 0;
            for (;;) {
                if (hdr[S_HAVE_LU] == 0.0 || fabs(h / hdr[S_H_LU] - 1.0) > SAME_H) {
                    if (!factorise(&K, J, h, n, lur, pivr, luc, pivc))
                        goto singular;
                    stats[4] += 1;
                    hdr[S_HAVE_LU] = 1.0;
                    hdr[S_H_LU] = h;
                }
                /* starting values: the last step's collocation polynomial, else zero */
                for (int s = 0; s < 3; s++)
                    for (i64 i = 0; i < n; i++) {
                        double z = 0.0;
                        if (hdr[S_HAVE_POLY] != 0.0) {
                            const double x = 1.0 + h * K.c[s] / hdr[S_H_OLD];
                            z = y_old[i] - y[i]
                                + x * (Q[i] + x * (Q[n + i] + x * Q[2 * n + i]));
                        }
                        Z[s * n + i] = z;
                    }
                for (int s = 0; s < 3; s++)
                    for (i64 i = 0; i < n; i++)
                        W[s * n + i] = TI[s][0] * Z[i] + TI[s][1] * Z[n + i]
                                       + TI[s][2] * Z[2 * n + i];
                /* simplified Newton on the transformed system */
                const double mr = K.mu_re / h, mcr = K.mu_c_re / h, mci = K.mu_c_im / h;
                double dw_old = -1.0;
                int finite = 1;
                rate = -1.0;
                converged = 0;
                for (n_iter = 1; n_iter <= NEWTON_MAXITER; n_iter++) {
                    for (int s = 0; s < 3; s++) {
                        for (i64 i = 0; i < n; i++)
                            ys[i] = y[i] + Z[s * n + i];
                        finite &= rhs(&ctx, tau + K.c[s] * h, ys, F + s * n);
                    }
                    for (i64 i = 0; i < 3 * n; i++)
                        finite &= isfinite(F[i]);
                    if (!finite)
                        break;
                    double *dr = dW, *dcr = dW + n, *dci = dW + 2 * n;
                    for (i64 i = 0; i < n; i++) {
                        const double f0 = F[i], f1 = F[n + i], f2 = F[2 * n + i];
                        const double w1 = W[n + i], w2 = W[2 * n + i];
                        dr[i] = TI[0][0] * f0 + TI[0][1] * f1 + TI[0][2] * f2 - mr * W[i];
                        dcr[i] = TI[1][0] * f0 + TI[1][1] * f1 + TI[1][2] * f2
                                 - (mcr * w1 - mci * w2);
                        dci[i] = TI[2][0] * f0 + TI[2][1] * f1 + TI[2][2] * f2
                                 - (mcr * w2 + mci * w1);
                    }
                    lu_real_solve(lur, pivr, n, dr);
                    lu_complex_solve(luc, pivc, n, dcr, dci);
                    double s2 = 0.0;
                    for (int s = 0; s < 3; s++)
                        for (i64 i = 0; i < n; i++) {
                            const double a = dW[s * n + i] / scale[i];
                            s2 += a * a;
                        }
                    const double dw = sqrt(s2 / (double)(3 * n));
                    if (dw_old >= 0.0)
                        rate = dw / dw_old;
                    if (rate >= 0.0 && (rate >= 1.0 || pow(rate, NEWTON_MAXITER - n_iter + 1)
                                                           / (1.0 - rate) * dw > newton_tol))
                        break;
                    for (i64 i = 0; i < 3 * n; i++)
                        W[i] += dW[i];
                    for (int s = 0; s < 3; s++)
                        for (i64 i = 0; i < n; i++)
                            Z[s * n + i] = T[s][0] * W[i] + T[s][1] * W[n + i]
                                           + T[s][2] * W[2 * n + i];
                    if (dw == 0.0 || (rate >= 0.0 && rate / (1.0 - rate) * dw < newton_tol)) {
                        converged = 1;
                        break;
                    }
                    dw_old = dw;
                }
                if (n_iter > NEWTON_MAXITER)
                    n_iter = NEWTON_MAXITER;
                if (converged || hdr[S_CURRENT_JAC] != 0.0)
                    break;
                if (!jacobian(&ctx, tau, y, f, n, J, ycol, fcol))
                    goto singular;
                stats[5] += 1;
                hdr[S_CURRENT_JAC] = 1.0;
                hdr[S_HAVE_LU] = 0.0;
            }
            if (!converged) {
                stats[1] += 1;
                h_want = 0.5 * h;
                continue;
            }
            for (i64 i = 0; i < n; i++)
                ynew[i] = y[i] + Z[2 * n + i];
            /* embedded error estimate, filtered by the real LU */
            for (i64 i = 0; i < n; i++) {
                const double ze = (K.e[0] * Z[i] + K.e[1] * Z[n + i] + K.e[2] * Z[2 * n + i]) / h;
                fcol[i] = ze;
                err[i] = f[i] + ze;
                scale[i] = atol + rpr_max(fabs(y[i]), fabs(ynew[i])) * rtol;
            }
            lu_real_solve(lur, pivr, n, err);
            err_norm = rms(err, scale, n);
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (double)(2 * NEWTON_MAXITER + n_iter);
            if (rejected && err_norm > 1.0) {
                for (i64 i = 0; i < n; i++)
                    ys[i] = y[i] + err[i];
                if (!rhs(&ctx, tau, ys, err))
                    goto singular;
                for (i64 i = 0; i < n; i++)
                    err[i] += fcol[i];
                lu_real_solve(lur, pivr, n, err);
                err_norm = rms(err, scale, n);
            }
            if (!isfinite(err_norm) || err_norm > 1.0) {
                double factor = 0.2;
                if (isfinite(err_norm)) {
                    factor = pow(err_norm, -0.25);
                    if (hdr[S_HAVE_POLY] != 0.0 && hdr[S_ERR_OLD] > 0.0)
                        factor *= rpr_min(1.0, h / hdr[S_H_OLD]
                                                  * pow(hdr[S_ERR_OLD] / err_norm, 0.25));
                }
                h_want = h * rpr_max(MIN_FACTOR, safety * factor);
                stats[1] += 1;
                rejected = 1;
            } else {
                accepted = 1;
            }
        }
        /* accepted: step-size prediction, Jacobian policy (scipy.integrate.Radau) */
        const int recompute_jac = n_iter > 2 && rate > SLOW_RATE;
        double factor = 1.0;
        if (err_norm > 0.0) {
            double mult = 1.0;
            if (hdr[S_HAVE_POLY] != 0.0 && hdr[S_ERR_OLD] > 0.0)
                mult = h / hdr[S_H_OLD] * pow(hdr[S_ERR_OLD] / err_norm, 0.25);
            factor = rpr_min(1.0, mult) * pow(err_norm, -0.25);
        } else {
            factor = MAX_FACTOR;
        }
        factor = rpr_min(MAX_FACTOR, safety * factor);
        if (!recompute_jac && factor < KEEP_FACTOR)
            factor = 1.0;
        /* collocation polynomial of this step (for the next starting values) */
        for (i64 i = 0; i < n; i++) {
            y_old[i] = y[i];
            for (int d = 0; d < 3; d++)
                Q[d * n + i] = Z[i] * K.p[0][d] + Z[n + i] * K.p[1][d] + Z[2 * n + i] * K.p[2][d];
        }
        hdr[S_HAVE_POLY] = 1.0;
        hdr[S_H_OLD] = h;
        hdr[S_ERR_OLD] = err_norm;
        h_want = h * factor;
        tau = (span - tau - h <= 1e-12 * span) ? span : tau + h;
        memcpy(y, ynew, sizeof(double) * (size_t)n);
        rpr_drive_eval(iv->dc, tau, drv);
        rpr_project(m, y, drv, opt->projection_iterations, proj);
        if (!rhs(&ctx, tau, y, f))
            goto singular;
        stats[0] += 1;
        if (recompute_jac) {
            if (!jacobian(&ctx, tau, y, f, n, J, ycol, fcol))
                goto singular;
            stats[5] += 1;
            hdr[S_CURRENT_JAC] = 1.0;
            hdr[S_HAVE_LU] = 0.0;
        } else {
            hdr[S_CURRENT_JAC] = 0.0;
        }
    }
    *h_io = h_want;
    return RPR_OK;
singular:
    *h_io = h_want;
    return RPR_SINGULAR;
}

const rpr_integrator rpr_radau = {
    .name = "radau",
    .workspace = workspace,
    .memory = memory,
    .interval = interval,
};
