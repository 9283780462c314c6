/* Radau IIA (3 stages, order 5) for the n-RPR DAE in its index-1 form y' = f(t, y)
 * (f = [qd, q''] from the KKT/Schur solve, rpr_accelerations), with the same projection onto
 * the position and velocity constraints after each accepted step as the DOP853 driver.
 *
 * The scheme, step control and constants follow Hairer & Wanner's RADAU5 as transcribed in
 * scipy.integrate.Radau, and so does the split into functions: solve_collocation_system
 * (simplified Newton on the transformed stage system, one real and one complex LU of
 * (mu/h) I - J, from starting values of the last step's collocation polynomial),
 * estimate_error (the filtered embedded estimate) and predict_factor (the predictive,
 * Gustafsson step-size controller). J is a forward-difference Jacobian of f, reused across
 * steps (and output intervals) until the Newton iteration converges slowly; the LU factors
 * are reused while h is unchanged. Inside each output interval the step is the interval's
 * remaining span divided into equal parts no longer than the controller's step, so a steady
 * step size keeps its LU across the 1 kHz grid.
 *
 * Everything carried from one interval (and call) to the next (J, both LUs, the collocation
 * polynomial, the controller's memory) lives in the method's memory (rpr_run_io.memory),
 * zeroed by its owner before the first call: a run stepped interval by interval and a batch
 * run over the same grid are then bit-identical.
 */
#include <float.h>
#include <math.h>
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
/* the steps of what is left of an interval: ceil(rest / h - PARTS_SLACK), so a step a
 * rounding error short of the rest does not add a step */
#define PARTS_SLACK 1e-6
/* a step that ends within END_SNAP * span of the interval's end ends on it */
#define END_SNAP 1e-12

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

/* What the method keeps between steps, intervals and calls: the head of its memory. */
typedef struct {
    i64 have_poly;   /* 1: y_old and Q hold the last accepted step's collocation polynomial */
    i64 have_jac;    /* 1: J has been computed */
    i64 current_jac; /* 1: J was computed at the start of the current step */
    i64 have_lu;     /* 1: the LU factors are those of h_lu and the current J */
    double h_old;    /* the last accepted step, s */
    double err_old;  /* its error norm, - */
    double h_lu;     /* the step the LU factors were made for, s */
} radau_header;

#define WORDS(bytes) (((i64)(bytes) + 7) / 8)

/* The memory (8-byte words) cut into its parts: header, J, real LU and pivots, complex LU
 * (pairs) and pivots, y_old, collocation polynomial Q (3 n). */
typedef struct {
    radau_header *hdr;
    double *J, *lur, *luc, *y_old, *Q;
    i64 *pivr, *pivc;
} radau_memory;

static radau_memory carve(double *words, i64 n)
{
    radau_memory s;
    s.hdr = (radau_header *)words;
    s.J = words + WORDS(sizeof(radau_header));
    s.lur = s.J + n * n;
    s.pivr = (i64 *)(s.lur + n * n);
    s.luc = (double *)(s.pivr + n);
    s.pivc = (i64 *)(s.luc + 2 * n * n);
    s.y_old = (double *)(s.pivc + n);
    s.Q = s.y_old + n;
    return s;
}

static i64 memory(const rpr_model *m)
{
    const i64 n = 2 * rpr_coords(m);
    return WORDS(sizeof(radau_header)) + n * n + n * n + n + 2 * n * n + n + n + 3 * n;
}

/* Z, F, W, dW (3 n each), scale, ynew, f, err, ycol, fcol, ys (n each), lam_fd (mc), then
 * the scratch of rpr_accelerations and rpr_project */
static i64 workspace(const rpr_model *m)
{
    const i64 n = 2 * rpr_coords(m);
    return 19 * n + rpr_cons(m) + rpr_accelerations_workspace(m) + rpr_project_workspace(m);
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

/* One interval's working set: the method's memory, the scratch, the counters. */
typedef struct {
    const rpr_model *m;
    const rpr_run_options *opt;
    const rpr_interval *iv;
    radau_consts K;
    i64 n;            /* 2N, the state's size */
    i64 *stats;
    rhs_ctx ctx;
    radau_memory mem;
    double *Z, *F, *W, *dW, *scale, *ynew, *f, *err, *ycol, *fcol, *ys, *proj;
    double drv[9];
} radau;

/* forward-difference J = df/dy at (tau, y) with f0 = f(tau, y) into the memory; the upper
 * half [0 I] is exact. The multipliers of f0 are kept. Invalidates the LU factors. */
static int jacobian(radau *R, double tau, const double *y, const double *f0)
{
    rhs_ctx fd = R->ctx;
    fd.lam = R->ctx.lam_fd;
    const i64 n = R->n, half = n / 2;
    double *J = R->mem.J, *ycol = R->ycol, *fcol = R->fcol;
    const double eps = sqrt(DBL_EPSILON);
    memset(J, 0, sizeof(double) * (size_t)(n * n));
    for (i64 i = 0; i < half; i++)
        J[i * n + half + i] = 1.0;
    memcpy(ycol, y, sizeof(double) * (size_t)n);
    for (i64 j = 0; j < n; j++) {
        const double d = eps * rpr_max(fabs(y[j]), 1e-3);
        ycol[j] = y[j] + d;
        const double step = ycol[j] - y[j];
        if (!rhs(&fd, tau, ycol, fcol))
            return 0;
        ycol[j] = y[j];
        for (i64 i = half; i < n; i++)
            J[i * n + j] = (fcol[i] - f0[i]) / step;
    }
    R->stats[RPR_STAT_JACOBIANS] += 1;
    R->mem.hdr->have_jac = 1;
    R->mem.hdr->current_jac = 1;
    R->mem.hdr->have_lu = 0;
    return 1;
}

/* (mu_re/h) I - J and (mu_c/h) I - J factorised into the memory, unless those of h are
 * there already */
static int factorise(radau *R, double h)
{
    radau_header *hdr = R->mem.hdr;
    if (hdr->have_lu && fabs(h / hdr->h_lu - 1.0) <= SAME_H)
        return 1;
    const i64 n = R->n;
    const double *J = R->mem.J;
    double *lur = R->mem.lur, *luc = R->mem.luc;
    const double ar = R->K.mu_re / h, cr = R->K.mu_c_re / h, ci = R->K.mu_c_im / h;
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
    if (!(rpr_lu(lur, R->mem.pivr, n) && rpr_lu_complex(luc, R->mem.pivc, n)))
        return 0;
    R->stats[RPR_STAT_FACTORISATIONS] += 1;
    hdr->have_lu = 1;
    hdr->h_lu = h;
    return 1;
}

/* Z (3 n): the stage increments of a step h from y, started from the last step's
 * collocation polynomial (else zero) and iterated by simplified Newton with the current
 * factors (scipy's solve_collocation_system). Returns 1 if converged; n_iter and rate are
 * the iterations used and the last contraction rate. */
static int solve_collocation_system(radau *R, double tau, const double *y, double h,
                                    int *n_iter, double *rate)
{
    const radau_consts *K = &R->K;
    const radau_memory *mem = &R->mem;
    const i64 n = R->n;
    double *Z = R->Z, *F = R->F, *W = R->W, *dW = R->dW, *ys = R->ys;
    for (int s = 0; s < 3; s++)
        for (i64 i = 0; i < n; i++) {
            double z = 0.0;
            if (mem->hdr->have_poly) {
                const double x = 1.0 + h * K->c[s] / mem->hdr->h_old;
                const double *Q = mem->Q;
                z = mem->y_old[i] - y[i] + x * (Q[i] + x * (Q[n + i] + x * Q[2 * n + i]));
            }
            Z[s * n + i] = z;
        }
    for (int s = 0; s < 3; s++)
        for (i64 i = 0; i < n; i++)
            W[s * n + i] = TI[s][0] * Z[i] + TI[s][1] * Z[n + i] + TI[s][2] * Z[2 * n + i];
    const double mr = K->mu_re / h, mcr = K->mu_c_re / h, mci = K->mu_c_im / h;
    const double newton_tol = rpr_max(10.0 * DBL_EPSILON / R->opt->rtol,
                                      rpr_min(0.03, sqrt(R->opt->rtol)));
    double dw_old = -1.0;
    int finite = 1, converged = 0;
    *rate = -1.0;
    for (*n_iter = 1; *n_iter <= NEWTON_MAXITER; (*n_iter)++) {
        for (int s = 0; s < 3; s++) {
            for (i64 i = 0; i < n; i++)
                ys[i] = y[i] + Z[s * n + i];
            finite &= rhs(&R->ctx, tau + K->c[s] * h, ys, F + s * n);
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
            dcr[i] = TI[1][0] * f0 + TI[1][1] * f1 + TI[1][2] * f2 - (mcr * w1 - mci * w2);
            dci[i] = TI[2][0] * f0 + TI[2][1] * f1 + TI[2][2] * f2 - (mcr * w2 + mci * w1);
        }
        rpr_lu_solve(mem->lur, mem->pivr, n, dr);
        rpr_lu_complex_solve(mem->luc, mem->pivc, n, dcr, dci);
        double s2 = 0.0;
        for (int s = 0; s < 3; s++)
            for (i64 i = 0; i < n; i++) {
                const double a = dW[s * n + i] / R->scale[i];
                s2 += a * a;
            }
        const double dw = sqrt(s2 / (double)(3 * n));
        if (dw_old >= 0.0)
            *rate = dw / dw_old;
        if (*rate >= 0.0 && (*rate >= 1.0 || pow(*rate, NEWTON_MAXITER - *n_iter + 1)
                                                  / (1.0 - *rate) * dw > newton_tol))
            break;
        for (i64 i = 0; i < 3 * n; i++)
            W[i] += dW[i];
        for (int s = 0; s < 3; s++)
            for (i64 i = 0; i < n; i++)
                Z[s * n + i] = T[s][0] * W[i] + T[s][1] * W[n + i] + T[s][2] * W[2 * n + i];
        if (dw == 0.0 || (*rate >= 0.0 && *rate / (1.0 - *rate) * dw < newton_tol)) {
            converged = 1;
            break;
        }
        dw_old = dw;
    }
    if (*n_iter > NEWTON_MAXITER)
        *n_iter = NEWTON_MAXITER;
    return converged;
}

/* The collocation system of step h, with a fresh Jacobian once if the iteration does not
 * converge on an old one (scipy's loop around solve_collocation_system). *converged says
 * whether it did; returns RPR_OK or RPR_SINGULAR. */
static i64 newton(radau *R, double tau, const double *y, double h, int *converged,
                  int *n_iter, double *rate)
{
    for (;;) {
        if (!factorise(R, h))
            return RPR_SINGULAR;
        *converged = solve_collocation_system(R, tau, y, h, n_iter, rate);
        if (*converged || R->mem.hdr->current_jac)
            return RPR_OK;
        if (!jacobian(R, tau, y, R->f))
            return RPR_SINGULAR;
    }
}

/* The embedded error estimate of the step h to ynew, filtered by the real LU, as an rms norm
 * in the step's scale (into *norm); after a rejection, an estimate above 1 is refined by
 * one more filtered evaluation (RADAU5). Returns RPR_OK or RPR_SINGULAR. */
static i64 estimate_error(radau *R, double tau, const double *y, double h, int rejected,
                          double *norm)
{
    const radau_consts *K = &R->K;
    const i64 n = R->n;
    const double rtol = R->opt->rtol, atol = R->opt->atol;
    const double *Z = R->Z;
    double *err = R->err, *ze = R->fcol, *scale = R->scale;
    for (i64 i = 0; i < n; i++) {
        ze[i] = (K->e[0] * Z[i] + K->e[1] * Z[n + i] + K->e[2] * Z[2 * n + i]) / h;
        err[i] = R->f[i] + ze[i];
        scale[i] = atol + rpr_max(fabs(y[i]), fabs(R->ynew[i])) * rtol;
    }
    rpr_lu_solve(R->mem.lur, R->mem.pivr, n, err);
    *norm = rms(err, scale, n);
    if (rejected && *norm > 1.0) {
        for (i64 i = 0; i < n; i++)
            R->ys[i] = y[i] + err[i];
        if (!rhs(&R->ctx, tau, R->ys, err))
            return RPR_SINGULAR;
        for (i64 i = 0; i < n; i++)
            err[i] += ze[i];
        rpr_lu_solve(R->mem.lur, R->mem.pivr, n, err);
        *norm = rms(err, scale, n);
    }
    return RPR_OK;
}

/* The factor on h that the error norm err (> 0) of step h asks for, with the predictive
 * controller's correction from the last accepted step (scipy's predict_factor). */
static double predict_factor(const radau_header *hdr, double h, double err)
{
    double multiplier = 1.0;
    if (hdr->have_poly && hdr->err_old > 0.0)
        multiplier = h / hdr->h_old * pow(hdr->err_old / err, 0.25);
    return rpr_min(1.0, multiplier) * pow(err, -0.25);
}

/* An accepted step h from y (to ynew, error norm err): the next step size, the collocation
 * polynomial for the next starting values, the move to tau + h with projection and f there,
 * and the Jacobian policy (scipy.integrate.Radau). Returns RPR_OK or RPR_SINGULAR. */
static i64 accept(radau *R, double *tau, double *y, double h, double err, int n_iter,
                  double rate, double safety, double *h_want)
{
    const radau_consts *K = &R->K;
    const i64 n = R->n;
    radau_header *hdr = R->mem.hdr;
    const int recompute_jac = n_iter > 2 && rate > SLOW_RATE;
    double factor = err > 0.0 ? predict_factor(hdr, h, err) : MAX_FACTOR;
    factor = rpr_min(MAX_FACTOR, safety * factor);
    if (!recompute_jac && factor < KEEP_FACTOR)
        factor = 1.0;
    const double *Z = R->Z;
    for (i64 i = 0; i < n; i++) {
        R->mem.y_old[i] = y[i];
        for (int d = 0; d < 3; d++)
            R->mem.Q[d * n + i] = Z[i] * K->p[0][d] + Z[n + i] * K->p[1][d]
                                  + Z[2 * n + i] * K->p[2][d];
    }
    hdr->have_poly = 1;
    hdr->h_old = h;
    hdr->err_old = err;
    *h_want = h * factor;
    const double span = R->iv->span;
    *tau = (span - *tau - h <= END_SNAP * span) ? span : *tau + h;
    memcpy(y, R->ynew, sizeof(double) * (size_t)n);
    rpr_drive_eval(R->iv->dc, *tau, R->drv);
    rpr_project(R->m, y, R->drv, R->opt->projection_iterations, R->proj);
    if (!rhs(&R->ctx, *tau, y, R->f))
        return RPR_SINGULAR;
    R->stats[RPR_STAT_ACCEPTED] += 1;
    if (recompute_jac)
        return jacobian(R, *tau, y, R->f) ? RPR_OK : RPR_SINGULAR;
    hdr->current_jac = 0;
    return RPR_OK;
}

/* Attempts of one step from (tau, y) until one is accepted: each of at most the
 * controller's h_want, equal parts of what is left of the interval. */
static i64 step(radau *R, double *tau, double *y, double *h_want, i64 *attempts)
{
    const i64 n = R->n;
    const double rtol = R->opt->rtol, atol = R->opt->atol;
    int rejected = 0;
    for (;;) {
        if (*attempts >= R->opt->max_steps)
            return RPR_TOO_MANY_STEPS;
        *attempts += 1;
        if (*h_want < R->iv->h_min)
            return RPR_STEP_UNDERFLOW;
        const double rest = R->iv->span - *tau;
        double parts = ceil(rest / *h_want - PARTS_SLACK);
        if (parts < 1.0)
            parts = 1.0;
        const double h = rest / parts;
        for (i64 i = 0; i < n; i++)
            R->scale[i] = atol + fabs(y[i]) * rtol;
        int converged, n_iter;
        double rate, err;
        i64 status = newton(R, *tau, y, h, &converged, &n_iter, &rate);
        if (status != RPR_OK)
            return status;
        if (!converged) {
            R->stats[RPR_STAT_REJECTED] += 1;
            *h_want = 0.5 * h;
            continue;
        }
        for (i64 i = 0; i < n; i++)
            R->ynew[i] = y[i] + R->Z[2 * n + i];
        status = estimate_error(R, *tau, y, h, rejected, &err);
        if (status != RPR_OK)
            return status;
        const double safety = 0.9 * (2 * NEWTON_MAXITER + 1)
                              / (double)(2 * NEWTON_MAXITER + n_iter);
        if (isfinite(err) && err <= 1.0)
            return accept(R, tau, y, h, err, n_iter, rate, safety, h_want);
        const double factor = isfinite(err) ? predict_factor(R->mem.hdr, h, err) : MIN_FACTOR;
        *h_want = h * rpr_max(MIN_FACTOR, safety * factor);
        R->stats[RPR_STAT_REJECTED] += 1;
        rejected = 1;
    }
}

/* One output interval (kernel.h's contract). */
static i64 interval(const rpr_model *m, const rpr_run_options *opt, const rpr_interval *iv,
                    double *y, double *lam, double *h_io, i64 *stats, double *wsp)
{
    radau R;
    const i64 n = 2 * rpr_coords(m);
    R.m = m;
    R.opt = opt;
    R.iv = iv;
    R.K = consts();
    R.n = n;
    R.stats = stats;
    R.mem = carve(iv->memory, n);
    R.Z = wsp;
    R.F = R.Z + 3 * n;
    R.W = R.F + 3 * n;
    R.dW = R.W + 3 * n;
    R.scale = R.dW + 3 * n;
    R.ynew = R.scale + n;
    R.f = R.ynew + n;
    R.err = R.f + n;
    R.ycol = R.err + n;
    R.fcol = R.ycol + n;
    R.ys = R.fcol + n;
    double *lam_fd = R.ys + n, *acc_ws = lam_fd + rpr_cons(m);
    R.proj = acc_ws + rpr_accelerations_workspace(m);
    R.ctx = (rhs_ctx){m, iv, R.drv, lam, lam_fd, acc_ws, &stats[RPR_STAT_EVALUATIONS]};

    double tau = 0.0;
    i64 attempts = 0, status = RPR_OK;
    if (!rhs(&R.ctx, 0.0, y, R.f))
        status = RPR_SINGULAR;
    else if (!R.mem.hdr->have_jac && !jacobian(&R, 0.0, y, R.f))
        status = RPR_SINGULAR;
    while (status == RPR_OK && tau < iv->span)
        status = step(&R, &tau, y, h_io, &attempts);
    return status;
}

const rpr_integrator rpr_radau = {
    .name = "radau",
    .workspace = workspace,
    .memory = memory,
    .interval = interval,
};
