/* Equations of motion of the flexible n-RPR manipulator (documented in dynamics.py): M(q),
 * Q(q, qd, t), the closure constraints and their Jacobian, gamma, the index-1 accelerations
 * through the Schur complement, the projection onto the constraints, the closure residual
 * and the energy. The driving-constraint rows come from the model's actuation entry
 * (registry.c). Every formula keeps the operation order of dynamics.py's equations. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

const rpr_actuation *rpr_actuation_of(const rpr_model *m)
{
    if (m->actuation < 0 || m->actuation >= RPR_N_ACTUATIONS)
        return NULL;
    return rpr_actuations[m->actuation];
}

i64 rpr_cons(const rpr_model *m) { return rpr_closure_rows(m) + rpr_actuation_of(m)->rows; }

i64 rpr_constraints(const rpr_model *m, const double *q, const double *drv, double *phi,
                    double *jac)
{
    const i64 n = m->n, r = m->r;
    const double l = m->length, rpc = m->attachment_radius;
    const i64 N = rpr_coords(m);
    const i64 mc = rpr_cons(m);
    const i64 ip = rpr_platform(m);
    const double *tip = m->tip;
    memset(jac, 0, sizeof(double) * (size_t)(mc * N));
    const double php = q[ip + 2];
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i);
        double rho = q[i], th = q[ti];
        i64 e0 = rpr_eta(m, i);
        double w = 0.0;
        for (i64 j = 0; j < r; j++)
            w += tip[j] * q[e0 + j];
        double c = cos(th), s = sin(th);
        double ang = m->chains[3 * i + 2] + php;
        double ca = cos(ang), sa = sin(ang);
        double L = rho + l;
        double *jx = jac + (2 * i) * N, *jy = jac + (2 * i + 1) * N;
        phi[2 * i] = m->chains[3 * i] + L * c - w * s - q[ip] - rpc * ca;
        phi[2 * i + 1] = m->chains[3 * i + 1] + L * s + w * c - q[ip + 1] - rpc * sa;
        jx[i] = c;
        jy[i] = s;
        jx[ti] = -L * s - w * c;
        jy[ti] = L * c - w * s;
        jx[ip] = -1.0;
        jy[ip + 1] = -1.0;
        jx[ip + 2] = rpc * sa;
        jy[ip + 2] = -rpc * ca;
        for (i64 j = 0; j < r; j++) {
            jx[e0 + j] = -s * tip[j];
            jy[e0 + j] = c * tip[j];
        }
    }
    const i64 rows = rpr_closure_rows(m);
    rpr_actuation_of(m)->constraints(m, q, drv, phi + rows, jac + rows * N);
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

/* Per chain the nonzero blocks of M (mu = M_rt, mtt = M_tt, cpl = M_te rows of r) and all of
 * Q(q, qd, t) into force. */
static void chain_terms(const rpr_model *m, const double *q, const double *qd, double t,
                        double *mu, double *mtt, double *cpl, double *force)
{
    const i64 n = m->n, r = m->r;
    const double kap = (double)m->axial_term;
    const double l = m->length, ms = m->mass;
    const double *mean = m->mean, *moment = m->moment;
    const double *stiff = m->stiffness, *damp = m->damping;
    const i64 ip = rpr_platform(m);
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i);
        double rho = q[i], th_d = qd[ti], rho_d = qd[i];
        i64 e0 = rpr_eta(m, i);
        double a_eta = 0.0, a_etad = 0.0, eta_eta = 0.0, eta_etad = 0.0;
        for (i64 j = 0; j < r; j++) {
            a_eta += mean[j] * q[e0 + j];
            a_etad += mean[j] * qd[e0 + j];
            eta_eta += q[e0 + j] * q[e0 + j];
            eta_etad += q[e0 + j] * qd[e0 + j];
        }
        mu[i] = -kap * ms * a_eta;
        mtt[i] = m->cylinder_inertia + ms * (l * l / 3.0 + l * rho + rho * rho) + kap * ms * eta_eta;
        force[i] = ms * (0.5 * l + rho) * th_d * th_d + (1.0 + kap) * ms * th_d * a_etad;
        force[ti] = (-(1.0 - kap) * ms * rho_d * a_etad - ms * (l + 2.0 * rho) * rho_d * th_d
                        - 2.0 * kap * ms * th_d * eta_etad);
        for (i64 j = 0; j < r; j++) {
            cpl[i * r + j] = ms * (l * moment[j] + rho * mean[j]);
            force[e0 + j] = (-(1.0 + kap) * ms * mean[j] * rho_d * th_d
                             + kap * ms * th_d * th_d * q[e0 + j]
                             - stiff[j] * q[e0 + j] - damp[j] * qd[e0 + j]);
        }
    }
    double h = sin(m->harmonic_omega * t + m->harmonic_phase);
    force[ip] = m->load[0] + m->harmonic[0] * h;
    force[ip + 1] = m->load[1] + m->harmonic[1] * h;
    force[ip + 2] = m->load[2] + m->harmonic[2] * h;
}

/* scratch of chain_terms' mu, mtt, cpl */
static i64 chain_scratch(const rpr_model *m) { return 2 * m->n + m->n * m->r; }

/* dense M and Q with scratch of chain_scratch doubles */
static void mass_and_forces_ws(const rpr_model *m, const double *q, const double *qd, double t,
                               double *mass, double *force, double *scratch)
{
    const i64 n = m->n, r = m->r;
    const i64 N = rpr_coords(m);
    const double ms = m->mass;
    double *mu = scratch, *mtt = scratch + n, *cpl = scratch + 2 * n;
    chain_terms(m, q, qd, t, mu, mtt, cpl, force);
    memset(mass, 0, sizeof(double) * (size_t)(N * N));
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i);
        i64 e0 = rpr_eta(m, i);
        mass[i * N + i] = ms;
        mass[i * N + ti] = mu[i];
        mass[ti * N + i] = mu[i];
        mass[ti * N + ti] = mtt[i];
        for (i64 j = 0; j < r; j++) {
            mass[ti * N + e0 + j] = cpl[i * r + j];
            mass[(e0 + j) * N + ti] = cpl[i * r + j];
            mass[(e0 + j) * N + e0 + j] = ms;
        }
    }
    const i64 ip = rpr_platform(m);
    mass[ip * N + ip] = m->platform_mass;
    mass[(ip + 1) * N + ip + 1] = m->platform_mass;
    mass[(ip + 2) * N + ip + 2] = m->platform_inertia;
}

i64 rpr_mass_and_forces(const rpr_model *m, const double *q, const double *qd, double t,
                        double *mass, double *force)
{
    double *scratch = malloc(sizeof(double) * (size_t)(chain_scratch(m) + 1));
    if (!scratch)
        return RPR_NO_MEMORY;
    mass_and_forces_ws(m, q, qd, t, mass, force, scratch);
    free(scratch);
    return RPR_OK;
}

/* out = M^-1 x in O(N): each chain's block is an arrow matrix around theta_i */
static void mass_solve(const rpr_model *m, const double *x, double *out, const double *mu,
                       const double *mtt, const double *cpl)
{
    const i64 n = m->n, r = m->r;
    const double ms = m->mass;
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i);
        i64 e0 = rpr_eta(m, i);
        const double *ci = cpl + i * r;
        double num = x[ti] - mu[i] * x[i] / ms;
        double den = mtt[i] - mu[i] * mu[i] / ms;
        for (i64 j = 0; j < r; j++) {
            num -= ci[j] * x[e0 + j] / ms;
            den -= ci[j] * ci[j] / ms;
        }
        double th = num / den;
        out[ti] = th;
        out[i] = (x[i] - mu[i] * th) / ms;
        for (i64 j = 0; j < r; j++)
            out[e0 + j] = (x[e0 + j] - ci[j] * th) / ms;
    }
    const i64 ip = rpr_platform(m);
    out[ip] = x[ip] / m->platform_mass;
    out[ip + 1] = x[ip + 1] / m->platform_mass;
    out[ip + 2] = x[ip + 2] / m->platform_inertia;
}

void rpr_gamma(const rpr_model *m, const double *q, const double *qd, const double *drv,
               double *out)
{
    const i64 n = m->n, r = m->r;
    const double l = m->length, rpc = m->attachment_radius;
    const double *tip = m->tip;
    const i64 ip = rpr_platform(m);
    const double php = q[ip + 2], phpd = qd[ip + 2];
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i);
        double rho = q[i], th = q[ti], rhod = qd[i], thd = qd[ti];
        i64 e0 = rpr_eta(m, i);
        double w = 0.0, wd = 0.0;
        for (i64 j = 0; j < r; j++) {
            w += tip[j] * q[e0 + j];
            wd += tip[j] * qd[e0 + j];
        }
        double c = cos(th), s = sin(th);
        double ang = m->chains[3 * i + 2] + php;
        double L = rho + l;
        double along = -L * thd * thd - 2.0 * wd * thd;
        double normal = 2.0 * rhod * thd - w * thd * thd;
        double qx = along * c - normal * s + rpc * phpd * phpd * cos(ang);
        double qy = along * s + normal * c + rpc * phpd * phpd * sin(ang);
        out[2 * i] = -qx;
        out[2 * i + 1] = -qy;
    }
    rpr_actuation_of(m)->gamma(m, q, qd, drv, out + rpr_closure_rows(m));
}

i64 rpr_accelerations_workspace(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return chain_scratch(m) + 2 * N + 2 * mc * N + 2 * mc + mc * mc;
}

int rpr_accelerations(const rpr_model *m, const double *y, double t, const double *drv,
                      double *ydot, double *lam, double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    const i64 n = m->n, r = m->r;
    const rpr_actuation *act = rpr_actuation_of(m);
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
    chain_terms(m, q, qd, t, mu, mtt, cpl, force);
    if (act->forces)
        act->forces(m, q, qd, drv, force);
    rpr_constraints(m, q, drv, phi, jac);
    rpr_gamma(m, q, qd, drv, rhs);
    for (i64 a = 0; a < mc; a++)
        mass_solve(m, jac + a * N, jminv + a * N, mu, mtt, cpl);
    mass_solve(m, force, acc, mu, mtt, cpl);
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

/* g = jac jac^T (mc square) */
static void gram(const double *jac, i64 mc, i64 N, double *g)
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

/* out = a x, or a^T x with transpose; a (rows, cols) */
static void matvec(const double *a, i64 rows, i64 cols, const double *x, double *out,
                   int transpose)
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

/* jac (mc N), phi (mc), dq (N), gram (mc mc), v (mc) */
i64 rpr_project_workspace(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return mc * N + mc + N + mc * mc + mc;
}

/* max |Gamma| over the closure rows of phi */
static double closure_max(const rpr_model *m, const double *phi)
{
    double out = 0.0;
    for (i64 k = 0; k < rpr_closure_rows(m); k++)
        out = rpr_max(out, fabs(phi[k]));
    return out;
}

double rpr_project(const rpr_model *m, double *y, const double *drv, i64 iterations,
                   double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    double *q = y, *qd = y + N;
    double *jac = ws, *phi = jac + mc * N, *dq = phi + mc, *g = dq + N, *v = g + mc * mc;
    for (i64 it = 0; it < iterations; it++) {
        rpr_constraints(m, q, drv, phi, jac);
        gram(jac, mc, N, g);
        rpr_lu_solve(g, phi, mc);
        matvec(jac, mc, N, phi, dq, 1);
        for (i64 k = 0; k < N; k++)
            q[k] -= dq[k];
    }
    rpr_constraints(m, q, drv, phi, jac);
    double residual = closure_max(m, phi);
    matvec(jac, mc, N, qd, v, 0);
    rpr_actuation_of(m)->velocity(m, drv, v + rpr_closure_rows(m));
    gram(jac, mc, N, g);
    rpr_lu_solve(g, v, mc);
    matvec(jac, mc, N, v, dq, 1);
    for (i64 k = 0; k < N; k++)
        qd[k] -= dq[k];
    return residual;
}

double rpr_closure_residual_ws(const rpr_model *m, const double *y, const double *drv,
                               double *ws)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    double *jac = ws, *phi = ws + mc * N;
    rpr_constraints(m, y, drv, phi, jac);
    return closure_max(m, phi);
}

i64 rpr_closure_residual(const rpr_model *m, const double *y, const double *drv, double *out)
{
    double *scratch = malloc(sizeof(double) * (size_t)rpr_project_workspace(m));
    if (!scratch)
        return RPR_NO_MEMORY;
    *out = rpr_closure_residual_ws(m, y, drv, scratch);
    free(scratch);
    return RPR_OK;
}

/* T + V of state y (J) into *out */
i64 rpr_energy(const rpr_model *m, const double *y, double *out)
{
    const i64 N = rpr_coords(m);
    const i64 n = m->n, r = m->r;
    const double *q = y, *qd = y + N;
    double *mass = malloc(sizeof(double) * (size_t)(N * N + 2 * N + chain_scratch(m)));
    if (!mass)
        return RPR_NO_MEMORY;
    double *force = mass + N * N, *mv = force + N, *scratch = mv + N;
    mass_and_forces_ws(m, q, qd, 0.0, mass, force, scratch);
    double v = 0.0;
    for (i64 i = 0; i < n; i++)
        for (i64 j = 0; j < r; j++) {
            double e = q[rpr_eta(m, i) + j];
            v += 0.5 * m->stiffness[j] * (e * e);
        }
    matvec(mass, N, N, qd, mv, 0);
    double t = 0.0;
    for (i64 k = 0; k < N; k++)
        t += 0.5 * qd[k] * mv[k];
    free(mass);
    *out = t + v;
    return RPR_OK;
}
