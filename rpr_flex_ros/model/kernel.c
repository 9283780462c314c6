/* Compiled kernels of rpr_flex_ros.model: the n-RPR DAE (dynamics.py), the adaptive DOP853
 * driver with projection (integrator.py) and the reference/IK loops (trajectory.py).
 *
 * Plain C99, no Python API: built by setuptools as rpr_flex_ros/model/_kernel*.so and loaded
 * with ctypes. The equations are documented in dynamics.py; every function here mirrors the
 * Python-facing function of the same name (prefix rpr_) line by line, in the same
 * floating-point operation order, so results agree with the earlier numba build to rounding.
 * Build without -ffast-math and with -ffp-contract=off (setup.py): no reassociation, no FMA.
 *
 * Arrays are C-contiguous float64 (int64 for ipar and stats); the Python wrappers check
 * dtype, contiguity and shape before calling.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* ipar layout */
enum { I_N, I_R, I_DRIVEN, I_KAPPA };
/* fpar layout */
enum { F_L, F_M, F_IC, F_MP, F_IP, F_RPC, F_FX, F_FY, F_TZ, F_HX, F_HY, F_HZ, F_HW, F_HPHASE };
/* modal rows */
enum { M_MEAN, M_MOMENT, M_TIP, M_STIFF, M_DAMP };
/* integrator status */
enum { OK, SINGULAR, STEP_UNDERFLOW, TOO_MANY_STEPS, STROKE, DRIFT };

#define S_STAGES 12

typedef int64_t i64;

/* x ** 3, ** 4, ** 5 as numba evaluates a constant integer power (square-and-multiply) */
/* max(a, b) and min(a, b) as Python (and numba) evaluate them: b only if b > a (b < a) */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

static double pow3(double h) { return h * (h * h); }
static double pow4(double h) { double h2 = h * h; return h2 * h2; }
static double pow5(double h) { double h2 = h * h; return h * (h2 * h2); }

static i64 n_coords(const i64 *ipar) { return 2 * ipar[I_N] + 3 + ipar[I_N] * ipar[I_R]; }
static i64 n_cons(const i64 *ipar) { return 2 * ipar[I_N] + 3; }

void rpr_size_of(const i64 *ipar, i64 *out)
{
    out[0] = n_coords(ipar);
    out[1] = n_cons(ipar);
}

void rpr_drive_eval(const double *dc, double tau, double *out)
{
    for (int k = 0; k < 3; k++) {
        const double *c = dc + 6 * k;
        out[0 * 3 + k] = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
        out[1 * 3 + k] = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])));
        out[2 * 3 + k] = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]));
    }
}

void rpr_hermite(double h, const double *start, const double *end, double *dc)
{
    for (int k = 0; k < 3; k++) {
        double p0 = start[k], v0 = start[3 + k], a0 = start[6 + k];
        double p1 = end[k], v1 = end[3 + k], a1 = end[6 + k];
        double *d = dc + 6 * k;
        d[0] = p0;
        d[1] = v0;
        d[2] = 0.5 * a0;
        d[3] = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h * h) / (2 * pow3(h));
        d[4] = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h * h) / (2 * pow4(h));
        d[5] = (12 * (p1 - p0) - 6 * (v1 + v0) * h - (a0 - a1) * h * h) / (2 * pow5(h));
    }
}

i64 rpr_constraints(const double *q, const double *drv, const i64 *ipar, const double *fpar,
                    const double *chains, const double *modal, double *phi, double *jac)
{
    const i64 n = ipar[I_N], r = ipar[I_R], d = ipar[I_DRIVEN];
    const double l = fpar[F_L], rpc = fpar[F_RPC];
    const i64 N = 2 * n + 3 + n * r;
    const i64 mc = 2 * n + 3;
    const i64 ip = 2 * n;
    const double *tip = modal + M_TIP * r;
    memset(jac, 0, sizeof(double) * (size_t)(mc * N));
    const double php = q[ip + 2];
    for (i64 i = 0; i < n; i++) {
        double rho = q[i], th = q[n + i];
        i64 e0 = 2 * n + 3 + i * r;
        double w = 0.0;
        for (i64 j = 0; j < r; j++)
            w += tip[j] * q[e0 + j];
        double c = cos(th), s = sin(th);
        double ang = chains[3 * i + 2] + php;
        double ca = cos(ang), sa = sin(ang);
        double L = rho + l;
        double *jx = jac + (2 * i) * N, *jy = jac + (2 * i + 1) * N;
        phi[2 * i] = chains[3 * i] + L * c - w * s - q[ip] - rpc * ca;
        phi[2 * i + 1] = chains[3 * i + 1] + L * s + w * c - q[ip + 1] - rpc * sa;
        jx[i] = c;
        jy[i] = s;
        jx[n + i] = -L * s - w * c;
        jy[n + i] = L * c - w * s;
        jx[ip] = -1.0;
        jy[ip + 1] = -1.0;
        jx[ip + 2] = rpc * sa;
        jy[ip + 2] = -rpc * ca;
        for (i64 j = 0; j < r; j++) {
            jx[e0 + j] = -s * tip[j];
            jy[e0 + j] = c * tip[j];
        }
    }
    const i64 rows = 2 * n;
    phi[rows] = q[d] - drv[0];
    phi[rows + 1] = q[n + d] - drv[1];
    phi[rows + 2] = q[ip + 2] - drv[2];
    jac[rows * N + d] = 1.0;
    jac[(rows + 1) * N + n + d] = 1.0;
    jac[(rows + 2) * N + ip + 2] = 1.0;
    return N;
}

int rpr_lu_solve(double *a, double *b, i64 n)
{
    for (i64 k = 0; k < n; k++) {
        i64 p = k;
        double big = fabs(a[k * n + k]);
        for (i64 i = k + 1; i < n; i++) {
            if (fabs(a[i * n + k]) > big) {
                big = fabs(a[i * n + k]);
                p = i;
            }
        }
        if (big == 0.0)
            return 0;
        if (p != k) {
            for (i64 j = 0; j < n; j++) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        double piv = a[k * n + k];
        for (i64 i = k + 1; i < n; i++) {
            double f = a[i * n + k] / piv;
            if (f != 0.0) {
                a[i * n + k] = f;
                for (i64 j = k + 1; j < n; j++)
                    a[i * n + j] -= f * a[k * n + j];
                b[i] -= f * b[k];
            }
        }
    }
    for (i64 k = n - 1; k >= 0; k--) {
        double acc = b[k];
        for (i64 j = k + 1; j < n; j++)
            acc -= a[k * n + j] * b[j];
        b[k] = acc / a[k * n + k];
    }
    return 1;
}

void rpr_chain_terms(const double *q, const double *qd, double t, const i64 *ipar,
                     const double *fpar, const double *modal, double *mu, double *mtt,
                     double *cpl, double *force)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    const double kap = (double)ipar[I_KAPPA];
    const double l = fpar[F_L], m = fpar[F_M];
    const double *mean = modal + M_MEAN * r, *moment = modal + M_MOMENT * r;
    const double *stiff = modal + M_STIFF * r, *damp = modal + M_DAMP * r;
    const i64 ip = 2 * n;
    for (i64 i = 0; i < n; i++) {
        double rho = q[i], th_d = qd[n + i], rho_d = qd[i];
        i64 e0 = 2 * n + 3 + i * r;
        double a_eta = 0.0, a_etad = 0.0, eta_eta = 0.0, eta_etad = 0.0;
        for (i64 j = 0; j < r; j++) {
            a_eta += mean[j] * q[e0 + j];
            a_etad += mean[j] * qd[e0 + j];
            eta_eta += q[e0 + j] * q[e0 + j];
            eta_etad += q[e0 + j] * qd[e0 + j];
        }
        mu[i] = -kap * m * a_eta;
        mtt[i] = fpar[F_IC] + m * (l * l / 3.0 + l * rho + rho * rho) + kap * m * eta_eta;
        force[i] = m * (0.5 * l + rho) * th_d * th_d + (1.0 + kap) * m * th_d * a_etad;
        force[n + i] = (-(1.0 - kap) * m * rho_d * a_etad - m * (l + 2.0 * rho) * rho_d * th_d
                        - 2.0 * kap * m * th_d * eta_etad);
        for (i64 j = 0; j < r; j++) {
            cpl[i * r + j] = m * (l * moment[j] + rho * mean[j]);
            force[e0 + j] = (-(1.0 + kap) * m * mean[j] * rho_d * th_d
                             + kap * m * th_d * th_d * q[e0 + j]
                             - stiff[j] * q[e0 + j] - damp[j] * qd[e0 + j]);
        }
    }
    double h = sin(fpar[F_HW] * t + fpar[F_HPHASE]);
    force[ip] = fpar[F_FX] + fpar[F_HX] * h;
    force[ip + 1] = fpar[F_FY] + fpar[F_HY] * h;
    force[ip + 2] = fpar[F_TZ] + fpar[F_HZ] * h;
}

/* mass_and_forces with caller-provided scratch of 2n + n r doubles */
static void mass_and_forces_ws(const double *q, const double *qd, double t, const i64 *ipar,
                               const double *fpar, const double *modal, double *mass,
                               double *force, double *scratch)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    const i64 N = n_coords(ipar);
    const double m = fpar[F_M];
    double *mu = scratch, *mtt = scratch + n, *cpl = scratch + 2 * n;
    rpr_chain_terms(q, qd, t, ipar, fpar, modal, mu, mtt, cpl, force);
    memset(mass, 0, sizeof(double) * (size_t)(N * N));
    for (i64 i = 0; i < n; i++) {
        i64 e0 = 2 * n + 3 + i * r;
        mass[i * N + i] = m;
        mass[i * N + n + i] = mu[i];
        mass[(n + i) * N + i] = mu[i];
        mass[(n + i) * N + n + i] = mtt[i];
        for (i64 j = 0; j < r; j++) {
            mass[(n + i) * N + e0 + j] = cpl[i * r + j];
            mass[(e0 + j) * N + n + i] = cpl[i * r + j];
            mass[(e0 + j) * N + e0 + j] = m;
        }
    }
    const i64 ip = 2 * n;
    mass[ip * N + ip] = fpar[F_MP];
    mass[(ip + 1) * N + ip + 1] = fpar[F_MP];
    mass[(ip + 2) * N + ip + 2] = fpar[F_IP];
}

int rpr_mass_and_forces(const double *q, const double *qd, double t, const i64 *ipar,
                        const double *fpar, const double *modal, double *mass, double *force)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    double *scratch = malloc(sizeof(double) * (size_t)(2 * n + n * r + 1));
    if (!scratch)
        return 0;
    mass_and_forces_ws(q, qd, t, ipar, fpar, modal, mass, force, scratch);
    free(scratch);
    return 1;
}

void rpr_mass_solve(const double *x, double *out, const i64 *ipar, const double *fpar,
                    const double *mu, const double *mtt, const double *cpl)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    const double m = fpar[F_M];
    for (i64 i = 0; i < n; i++) {
        i64 e0 = 2 * n + 3 + i * r;
        const double *ci = cpl + i * r;
        double num = x[n + i] - mu[i] * x[i] / m;
        double den = mtt[i] - mu[i] * mu[i] / m;
        for (i64 j = 0; j < r; j++) {
            num -= ci[j] * x[e0 + j] / m;
            den -= ci[j] * ci[j] / m;
        }
        double th = num / den;
        out[n + i] = th;
        out[i] = (x[i] - mu[i] * th) / m;
        for (i64 j = 0; j < r; j++)
            out[e0 + j] = (x[e0 + j] - ci[j] * th) / m;
    }
    const i64 ip = 2 * n;
    out[ip] = x[ip] / fpar[F_MP];
    out[ip + 1] = x[ip + 1] / fpar[F_MP];
    out[ip + 2] = x[ip + 2] / fpar[F_IP];
}

void rpr_gamma(const double *q, const double *qd, const double *drv, const i64 *ipar,
               const double *fpar, const double *chains, const double *modal, double *out)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    const double l = fpar[F_L], rpc = fpar[F_RPC];
    const double *tip = modal + M_TIP * r;
    const i64 ip = 2 * n;
    const double php = q[ip + 2], phpd = qd[ip + 2];
    for (i64 i = 0; i < n; i++) {
        double rho = q[i], th = q[n + i], rhod = qd[i], thd = qd[n + i];
        i64 e0 = 2 * n + 3 + i * r;
        double w = 0.0, wd = 0.0;
        for (i64 j = 0; j < r; j++) {
            w += tip[j] * q[e0 + j];
            wd += tip[j] * qd[e0 + j];
        }
        double c = cos(th), s = sin(th);
        double ang = chains[3 * i + 2] + php;
        double L = rho + l;
        double along = -L * thd * thd - 2.0 * wd * thd;
        double normal = 2.0 * rhod * thd - w * thd * thd;
        double qx = along * c - normal * s + rpc * phpd * phpd * cos(ang);
        double qy = along * s + normal * c + rpc * phpd * phpd * sin(ang);
        out[2 * i] = -qx;
        out[2 * i + 1] = -qy;
    }
    out[2 * n] = drv[6];
    out[2 * n + 1] = drv[7];
    out[2 * n + 2] = drv[8];
}

i64 rpr_workspace_size(const i64 *ipar)
{
    const i64 n = ipar[I_N], r = ipar[I_R];
    const i64 N = 2 * n + 3 + n * r, mc = 2 * n + 3;
    return 2 * n + n * r + 2 * N + 2 * mc * N + 2 * mc + mc * mc;
}

int rpr_accelerations(const double *y, double t, const double *drv, const i64 *ipar,
                      const double *fpar, const double *chains, const double *modal,
                      double *ydot, double *lam, double *ws)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    const i64 n = ipar[I_N], r = ipar[I_R];
    const double *q = y, *qd = y + N;
    double *o = ws;
    double *mu = o; o += n;
    double *mtt = o; o += n;
    double *cpl = o; o += n * r;
    double *force = o; o += N;
    double *acc = o; o += N;
    double *jac = o; o += mc * N;
    double *jminv = o; o += mc * N;
    double *phi = o; o += mc;
    double *rhs = o; o += mc;
    double *s = o;
    rpr_chain_terms(q, qd, t, ipar, fpar, modal, mu, mtt, cpl, force);
    rpr_constraints(q, drv, ipar, fpar, chains, modal, phi, jac);
    rpr_gamma(q, qd, drv, ipar, fpar, chains, modal, rhs);
    for (i64 a = 0; a < mc; a++)
        rpr_mass_solve(jac + a * N, jminv + a * N, ipar, fpar, mu, mtt, cpl);
    rpr_mass_solve(force, acc, ipar, fpar, mu, mtt, cpl);
    for (i64 a = 0; a < mc; a++) {
        double v = rhs[a];
        for (i64 k = 0; k < N; k++)
            v -= jac[a * N + k] * acc[k];
        rhs[a] = v;
        for (i64 b = a; b < mc; b++) {
            v = 0.0;
            for (i64 k = 0; k < N; k++)
                v += jminv[a * N + k] * jac[b * N + k];
            s[a * mc + b] = v;
            s[b * mc + a] = v;
        }
    }
    int ok = rpr_lu_solve(s, rhs, mc);
    for (i64 a = 0; a < mc; a++)
        for (i64 k = 0; k < N; k++)
            acc[k] += jminv[a * N + k] * rhs[a];
    memcpy(ydot, qd, sizeof(double) * (size_t)N);
    memcpy(ydot + N, acc, sizeof(double) * (size_t)N);
    memcpy(lam, rhs, sizeof(double) * (size_t)mc);
    return ok;
}

void rpr_gram(const double *jac, i64 mc, i64 N, double *g)
{
    for (i64 a = 0; a < mc; a++)
        for (i64 b = a; b < mc; b++) {
            double acc = 0.0;
            for (i64 k = 0; k < N; k++)
                acc += jac[a * N + k] * jac[b * N + k];
            g[a * mc + b] = acc;
            g[b * mc + a] = acc;
        }
}

void rpr_matvec(const double *a, i64 rows, i64 cols, const double *x, double *out, int transpose)
{
    memset(out, 0, sizeof(double) * (size_t)(transpose ? cols : rows));
    for (i64 i = 0; i < rows; i++)
        for (i64 k = 0; k < cols; k++) {
            if (transpose)
                out[k] += a[i * cols + k] * x[i];
            else
                out[i] += a[i * cols + k] * x[k];
        }
}

/* Scratch of project_ws: jac (mc N), phi (mc), dq (N), gram (mc mc), v (mc). */
i64 rpr_project_scratch_size(const i64 *ipar)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    return mc * N + mc + N + mc * mc + mc;
}

double rpr_project_ws(double *y, const double *drv, const i64 *ipar, const double *fpar,
                         const double *chains, const double *modal, i64 iterations,
                         double *scratch)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    const i64 n = ipar[I_N];
    double *q = y, *qd = y + N;
    double *jac = scratch, *phi = jac + mc * N, *dq = phi + mc, *g = dq + N, *v = g + mc * mc;
    for (i64 it = 0; it < iterations; it++) {
        rpr_constraints(q, drv, ipar, fpar, chains, modal, phi, jac);
        rpr_gram(jac, mc, N, g);
        rpr_lu_solve(g, phi, mc);
        rpr_matvec(jac, mc, N, phi, dq, 1);
        for (i64 k = 0; k < N; k++)
            q[k] -= dq[k];
    }
    rpr_constraints(q, drv, ipar, fpar, chains, modal, phi, jac);
    double residual = 0.0;
    for (i64 k = 0; k < 2 * n; k++)
        residual = py_max(residual, fabs(phi[k]));
    rpr_matvec(jac, mc, N, qd, v, 0);
    v[2 * n] -= drv[3];
    v[2 * n + 1] -= drv[4];
    v[2 * n + 2] -= drv[5];
    rpr_gram(jac, mc, N, g);
    rpr_lu_solve(g, v, mc);
    rpr_matvec(jac, mc, N, v, dq, 1);
    for (i64 k = 0; k < N; k++)
        qd[k] -= dq[k];
    return residual;
}

/* Returns the residual, or -1 when out of memory. */
double rpr_project(double *y, const double *drv, const i64 *ipar, const double *fpar,
                   const double *chains, const double *modal, i64 iterations)
{
    double *scratch = malloc(sizeof(double) * (size_t)rpr_project_scratch_size(ipar));
    if (!scratch)
        return -1.0;
    double res = rpr_project_ws(y, drv, ipar, fpar, chains, modal, iterations, scratch);
    free(scratch);
    return res;
}

/* closure residual with scratch jac (mc N) and phi (mc) */
double rpr_closure_residual_ws(const double *y, const double *drv, const i64 *ipar,
                                  const double *fpar, const double *chains, const double *modal,
                                  double *scratch)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    double *jac = scratch, *phi = scratch + mc * N;
    rpr_constraints(y, drv, ipar, fpar, chains, modal, phi, jac);
    double out = 0.0;
    for (i64 k = 0; k < 2 * ipar[I_N]; k++)
        out = py_max(out, fabs(phi[k]));
    return out;
}

double rpr_closure_residual(const double *y, const double *drv, const i64 *ipar,
                            const double *fpar, const double *chains, const double *modal)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    double *scratch = malloc(sizeof(double) * (size_t)(mc * N + mc));
    if (!scratch)
        return -1.0;
    double out = rpr_closure_residual_ws(y, drv, ipar, fpar, chains, modal, scratch);
    free(scratch);
    return out;
}

/* T + V of state y; NaN when out of memory. */
double rpr_energy(const double *y, const i64 *ipar, const double *fpar, const double *modal)
{
    const i64 N = n_coords(ipar);
    const i64 n = ipar[I_N], r = ipar[I_R];
    const double *q = y, *qd = y + N;
    const double *stiff = modal + M_STIFF * r;
    double *mass = malloc(sizeof(double) * (size_t)(N * N + 2 * N + 2 * n + n * r));
    if (!mass)
        return NAN;
    double *force = mass + N * N, *mv = force + N, *scratch = mv + N;
    mass_and_forces_ws(q, qd, 0.0, ipar, fpar, modal, mass, force, scratch);
    double v = 0.0;
    for (i64 i = 0; i < n; i++)
        for (i64 j = 0; j < r; j++) {
            double e = q[2 * n + 3 + i * r + j];
            v += 0.5 * stiff[j] * (e * e);
        }
    rpr_matvec(mass, N, N, qd, mv, 0);
    double t = 0.0;
    for (i64 k = 0; k < N; k++)
        t += 0.5 * qd[k] * mv[k];
    free(mass);
    return t + v;
}

/* ------------------------------------------------------------------ integrator */

static int all_finite(const double *v, i64 n)
{
    for (i64 i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

void rpr_combine(double *out, const double *base, i64 size, double h, const double *weights,
                 const double *K, i64 count)
{
    if (out != base)
        memcpy(out, base, sizeof(double) * (size_t)size);
    for (i64 j = 0; j < count; j++) {
        double w = h * weights[j];
        if (w != 0.0) {
            const double *row = K + j * size;
            for (i64 i = 0; i < size; i++)
                out[i] += w * row[i];
        }
    }
}

/* Adaptive DOP853 over t_grid (see integrator.run). tab_a (S, S), tab_b (S), tab_c (S),
 * tab_e3 (S+1), tab_e5 (S+1) with S = 12; projection_iterations Gauss-Newton steps of the
 * projection after each accepted step. *h is the initial step on entry and the step to
 * continue with on return; *k_out the last completed grid index. Returns the status. */
i64 rpr_run(double *y, double *h_io, const double *t_grid, i64 n_grid, const double *drives,
            const i64 *ipar, const double *fpar, const double *chains, const double *modal,
            double rtol, double atol, double max_residual, i64 max_steps,
            i64 projection_iterations,
            double *out_y, double *out_lam, double *out_res, i64 *stats,
            const double *tab_a, const double *tab_b, const double *tab_c,
            const double *tab_e3, const double *tab_e5, i64 *k_out)
{
    const i64 N = n_coords(ipar), mc = n_cons(ipar);
    const i64 n = ipar[0];
    const i64 S2 = 2 * N;
    const double l = fpar[0];
    const i64 ws_size = rpr_workspace_size(ipar);
    const i64 proj_size = rpr_project_scratch_size(ipar);
    const size_t total = (size_t)((S_STAGES + 1) * S2 + S2 + mc + 5 * S2 + ws_size + proj_size);
    double *mem = malloc(sizeof(double) * total);
    double h = *h_io;
    i64 status = OK, k = 0;
    if (!mem) {
        *k_out = 0;
        return SINGULAR;
    }
    double *K = mem;
    double *ydot = K + (S_STAGES + 1) * S2;
    double *lam = ydot + S2;
    double *ystage = lam + mc;
    double *ynew = ystage + S2;
    double *err5 = ynew + S2;
    double *err3 = err5 + S2;
    double *zero = err3 + S2;
    double *ws = zero + S2;
    double *proj = ws + ws_size;
    double drv[9], dc[18];
    memset(zero, 0, sizeof(double) * (size_t)S2);
    const double h_min = 1e-14 * py_max(1.0, fabs(t_grid[n_grid - 1]));

    for (k = 0; k < n_grid - 1; k++) {
        const double t0 = t_grid[k], t1 = t_grid[k + 1];
        rpr_hermite(t1 - t0, drives + 9 * k, drives + 9 * (k + 1), dc);
        double tau = 0.0;
        const double span = t1 - t0;
        rpr_drive_eval(dc, 0.0, drv);
        if (!rpr_accelerations(y, t0, drv, ipar, fpar, chains, modal, ydot, lam, ws)) {
            status = SINGULAR;
            goto done;
        }
        memcpy(K, ydot, sizeof(double) * (size_t)S2);
        i64 steps = 0;
        while (tau < span) {
            if (steps >= max_steps) {
                status = TOO_MANY_STEPS;
                goto done;
            }
            steps++;
            const double h_free = h;
            if (tau + h >= span || span - (tau + h) < 1e-3 * h)
                h = span - tau;
            const int clamped = h < h_free;
            int ok = 1;
            for (int s = 1; s < S_STAGES; s++) {
                rpr_combine(ystage, y, S2, h, tab_a + s * S_STAGES, K, s);
                rpr_drive_eval(dc, tau + tab_c[s] * h, drv);
                ok &= rpr_accelerations(ystage, t0 + tau + tab_c[s] * h, drv, ipar, fpar,
                                        chains, modal, K + s * S2, lam, ws);
            }
            rpr_combine(ynew, y, S2, h, tab_b, K, S_STAGES);
            rpr_drive_eval(dc, tau + h, drv);
            ok &= rpr_accelerations(ynew, t0 + tau + h, drv, ipar, fpar, chains, modal,
                                    K + S_STAGES * S2, lam, ws);
            stats[2] += S_STAGES;
            rpr_combine(err5, zero, S2, 1.0, tab_e5, K, S_STAGES + 1);
            rpr_combine(err3, zero, S2, 1.0, tab_e3, K, S_STAGES + 1);
            double e5 = 0.0, e3 = 0.0;
            for (i64 i = 0; i < S2; i++) {
                double sc = atol + rtol * py_max(fabs(y[i]), fabs(ynew[i]));
                double a5 = err5[i] / sc, a3 = err3[i] / sc;
                e5 += a5 * a5;
                e3 += a3 * a3;
            }
            double err;
            if (e5 == 0.0 && e3 == 0.0)
                err = 0.0;
            else
                err = h * e5 / sqrt((e5 + 0.01 * e3) * (double)S2);
            if (!ok || !isfinite(err)) {
                stats[1] += 1;
                h = 0.2 * h;
                if (h < h_min) {
                    status = SINGULAR;
                    goto done;
                }
                continue;
            }
            if (err < 1.0) {
                const double factor = err == 0.0 ? 10.0 : py_min(10.0, 0.9 * pow(err, -1.0 / 8.0));
                tau = (clamped || tau + h >= span) ? span : tau + h;
                memcpy(y, ynew, sizeof(double) * (size_t)S2);
                rpr_drive_eval(dc, tau, drv);
                rpr_project_ws(y, drv, ipar, fpar, chains, modal, projection_iterations, proj);
                if (!rpr_accelerations(y, t0 + tau, drv, ipar, fpar, chains, modal, ydot, lam,
                                       ws)) {
                    status = SINGULAR;
                    goto done;
                }
                memcpy(K, ydot, sizeof(double) * (size_t)S2);
                stats[0] += 1;
                stats[2] += 1;
                h = clamped ? h_free : h * factor;
            } else {
                stats[1] += 1;
                h = h * py_max(0.2, 0.9 * pow(err, -1.0 / 8.0));
                if (h < h_min) {
                    status = STEP_UNDERFLOW;
                    goto done;
                }
            }
        }
        /* interval done: y is at t1, ydot/lam evaluated there */
        rpr_drive_eval(dc, span, drv);
        double res = rpr_closure_residual_ws(y, drv, ipar, fpar, chains, modal, proj);
        memcpy(out_y + (k + 1) * S2, y, sizeof(double) * (size_t)S2);
        memcpy(out_lam + (k + 1) * mc, lam, sizeof(double) * (size_t)mc);
        out_res[k + 1] = res;
        if (!all_finite(y, S2) || !all_finite(lam, mc)) {
            status = SINGULAR;
            goto done;
        }
        if (res > max_residual) {
            status = DRIFT;
            goto done;
        }
        for (i64 i = 0; i < n; i++) {
            if (y[i] < 0.0 || y[i] > l) {
                stats[3] = i;
                status = STROKE;
                goto done;
            }
        }
    }
    k = n_grid - 1;
done:
    free(mem);
    *h_io = h;
    *k_out = k;
    return status;
}

/* ------------------------------------------------------------------ trajectory */

void rpr_circle(const double *t, i64 count, double cx, double cy, double radius, double omega,
                double phi, double *out)
{
    for (i64 k = 0; k < count; k++) {
        double c = cos(omega * t[k]), s = sin(omega * t[k]);
        double *o = out + 9 * k;
        o[0] = cx + radius * c;
        o[1] = cy + radius * s;
        o[2] = phi;
        o[3] = -radius * omega * s;
        o[4] = radius * omega * c;
        o[5] = 0.0;
        o[6] = -radius * omega * omega * c;
        o[7] = -radius * omega * omega * s;
        o[8] = 0.0;
    }
}

void rpr_chain_ik(const double *pose, i64 count, double ax, double ay, double phi_i, double r_pc,
                  double length, double *out)
{
    for (i64 k = 0; k < count; k++) {
        const double *p = pose + 9 * k;
        double *o = out + 6 * k;
        double phi = phi_i + p[2];
        double dphi = p[5], ddphi = p[8];
        double ex = cos(phi), ey = sin(phi);
        double nx = -ey, ny = ex;
        double dx = p[0] + r_pc * ex - ax;
        double dy = p[1] + r_pc * ey - ay;
        double vx = p[3] + r_pc * dphi * nx;
        double vy = p[4] + r_pc * dphi * ny;
        double wx = p[6] + r_pc * ddphi * nx - r_pc * dphi * dphi * ex;
        double wy = p[7] + r_pc * ddphi * ny - r_pc * dphi * dphi * ey;
        double d2 = dx * dx + dy * dy;
        double d = sqrt(d2);
        double dot = dx * vx + dy * vy;
        double cross = dx * vy - dy * vx;
        o[0] = d - length;
        o[1] = atan2(dy, dx);
        o[2] = dot / d;
        o[3] = cross / d2;
        o[4] = (vx * vx + vy * vy + dx * wx + dy * wy) / d - dot * dot / (d2 * d);
        o[5] = (dx * wy - dy * wx) / d2 - 2.0 * cross * dot / (d2 * d2);
    }
}
