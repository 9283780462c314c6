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

i64 rpr_check_model(const rpr_model *m)
{
    if (!m || !rpr_actuation_of(m) || m->n < 1 || m->n > RPR_MAX_CHAINS || m->r < 0
        || m->driven < 0 || m->driven >= m->n || m->n_actuated < 0 || m->n_actuated > 3)
        return RPR_BAD_OPTION;
    for (i64 j = 0; j < m->n_actuated; j++)
        if (m->actuated[j] < 0 || m->actuated[j] >= rpr_coords(m))
            return RPR_BAD_OPTION;
    return RPR_OK;
}

i64 rpr_layout(const rpr_model *m, i64 *out)
{
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
    out[RPR_LAYOUT_COORDINATES] = rpr_coords(m);
    out[RPR_LAYOUT_RHO] = rpr_rho(m, 0);
    out[RPR_LAYOUT_THETA] = rpr_theta(m, 0);
    out[RPR_LAYOUT_PLATFORM] = rpr_platform(m);
    out[RPR_LAYOUT_ETA] = rpr_eta(m, 0);
    out[RPR_LAYOUT_CONSTRAINTS] = rpr_cons(m);
    out[RPR_LAYOUT_CLOSURE_ROWS] = 0;
    out[RPR_LAYOUT_DRIVING_ROWS] = rpr_closure_rows(m);
    out[RPR_LAYOUT_DRIVING] = rpr_actuation_of(m)->rows;
    return RPR_OK;
}

i64 rpr_cons(const rpr_model *m) { return rpr_closure_rows(m) + rpr_actuation_of(m)->rows; }

/* The grouped layout of the right-hand side and the projection: X reordered chain by chain,
 * [rho_i, theta_i, eta_i1..eta_ir] (block i, 2 + r wide) for i = 0..n-1, then the platform
 * [x_p, y_p, phi_p] (group n). M is block diagonal in it and a constraint row touches few
 * groups (a closure row its chain's and the platform's), so every product below runs over
 * the groups a row touches (its mask) instead of all N columns. */
static i64 block(const rpr_model *m) { return 2 + m->r; }

/* column of (group g, entry k): in the grouped layout, or in X when !grouped */
static i64 column(const rpr_model *m, i64 g, i64 k, int grouped)
{
    if (grouped)
        return g * block(m) + k;
    if (g == m->n)
        return rpr_platform(m) + k;
    return k == 0 ? g : k == 1 ? rpr_theta(m, g) : rpr_eta(m, g) + k - 2;
}

/* offset and width of group g in the grouped layout */
static i64 group_width(const rpr_model *m, i64 g) { return g == m->n ? 3 : block(m); }

/* x (N, X order) into out (grouped), or back when to_x */
static void regroup(const rpr_model *m, const double *x, double *out, int to_x)
{
    const i64 n = m->n, r = m->r, bs = block(m), ip = rpr_platform(m);
    for (i64 i = 0; i < n; i++) {
        const i64 e0 = rpr_eta(m, i);
        if (to_x) {
            out[i] = x[i * bs];
            out[n + i] = x[i * bs + 1];
            memcpy(out + e0, x + i * bs + 2, sizeof(double) * (size_t)r);
        } else {
            out[i * bs] = x[i];
            out[i * bs + 1] = x[n + i];
            memcpy(out + i * bs + 2, x + e0, sizeof(double) * (size_t)r);
        }
    }
    if (to_x)
        memcpy(out + ip, x + n * bs, 3 * sizeof(double));
    else
        memcpy(out + n * bs, x + ip, 3 * sizeof(double));
}

/* the groups of a mask, lowest first: for (bits = mask; bits; bits &= bits - 1) with
 * g = next_group(bits) (__builtin_ctzll: the one compiler extension here, GCC and Clang) */
static inline i64 next_group(i64 bits) { return (i64)__builtin_ctzll((unsigned long long)bits); }

/* The 2n closure rows (Eqs 18-19) with one cos/sin per angle: Phi into phi, Phi_q into the
 * rows of jac (zeroed here; columns grouped or in X order) and, when qd is given, gamma into
 * gam. NULL outputs are skipped. */
static void closure(const rpr_model *m, const double *q, const double *qd, double *phi,
                    double *jac, double *gam, int grouped)
{
    const i64 n = m->n, r = m->r, N = rpr_coords(m), ip = rpr_platform(m);
    const double l = m->length, rpc = m->attachment_radius, *tip = m->tip;
    const double php = q[ip + 2];
    if (jac)
        memset(jac, 0, sizeof(double) * (size_t)(2 * n * N));
    for (i64 i = 0; i < n; i++) {
        const i64 ti = rpr_theta(m, i), e0 = rpr_eta(m, i);
        const double rho = q[i], th = q[ti];
        double w = 0.0;
        for (i64 j = 0; j < r; j++)
            w += tip[j] * q[e0 + j];
        const double c = cos(th), s = sin(th);
        const double ang = m->chains[3 * i + 2] + php;
        const double ca = cos(ang), sa = sin(ang);
        const double L = rho + l;
        if (phi) {
            phi[2 * i] = m->chains[3 * i] + L * c - w * s - q[ip] - rpc * ca;
            phi[2 * i + 1] = m->chains[3 * i + 1] + L * s + w * c - q[ip + 1] - rpc * sa;
        }
        if (jac) {
            double *jx = jac + (2 * i) * N, *jy = jac + (2 * i + 1) * N;
            jx[column(m, i, 0, grouped)] = c;
            jy[column(m, i, 0, grouped)] = s;
            jx[column(m, i, 1, grouped)] = -L * s - w * c;
            jy[column(m, i, 1, grouped)] = L * c - w * s;
            for (i64 j = 0; j < r; j++) {
                jx[column(m, i, 2 + j, grouped)] = -s * tip[j];
                jy[column(m, i, 2 + j, grouped)] = c * tip[j];
            }
            jx[column(m, n, 0, grouped)] = -1.0;
            jy[column(m, n, 1, grouped)] = -1.0;
            jx[column(m, n, 2, grouped)] = rpc * sa;
            jy[column(m, n, 2, grouped)] = -rpc * ca;
        }
        if (qd && gam) {
            const double rhod = qd[i], thd = qd[ti], phpd = qd[ip + 2];
            double wd = 0.0;
            for (i64 j = 0; j < r; j++)
                wd += tip[j] * qd[e0 + j];
            const double along = -L * thd * thd - 2.0 * wd * thd;
            const double normal = 2.0 * rhod * thd - w * thd * thd;
            const double qx = along * c - normal * s + rpc * phpd * phpd * ca;
            const double qy = along * s + normal * c + rpc * phpd * phpd * sa;
            gam[2 * i] = -qx;
            gam[2 * i + 1] = -qy;
        }
    }
}

i64 rpr_constraints(const rpr_model *m, const double *q, const double *drv, double *phi,
                    double *jac)
{
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
    const i64 N = rpr_coords(m), rows = rpr_closure_rows(m);
    closure(m, q, NULL, phi, jac, NULL, 0);
    const rpr_actuation *act = rpr_actuation_of(m);
    memset(jac + rows * N, 0, sizeof(double) * (size_t)(act->rows * N));
    act->constraints(m, q, drv, phi + rows, jac + rows * N);
    return RPR_OK;
}

/* All constraint rows in the grouped layout: phi (may be NULL), jac (mc, N grouped), the
 * group mask of each row (bit g: the row touches group g), gamma into gam when qd is given;
 * drv_rows: scratch of the actuation's rows x N. */
static void constraints_grouped(const rpr_model *m, const double *q, const double *qd,
                                const double *drv, double *phi, double *jac, double *gam,
                                i64 *mask, double *drv_rows)
{
    const i64 n = m->n, N = rpr_coords(m), rows = rpr_closure_rows(m);
    const rpr_actuation *act = rpr_actuation_of(m);
    double phi_drv[act->rows > 0 ? act->rows : 1];
    closure(m, q, qd, phi, jac, gam, 1);
    for (i64 a = 0; a < rows; a++)
        mask[a] = ((i64)1 << (a / 2)) | ((i64)1 << n);
    if (act->rows == 0)
        return;
    memset(drv_rows, 0, sizeof(double) * (size_t)(act->rows * N));
    act->constraints(m, q, drv, phi ? phi + rows : phi_drv, drv_rows);
    if (qd && gam)
        act->gamma(m, q, qd, drv, gam + rows);
    for (i64 a = 0; a < act->rows; a++) {
        double *row = jac + (rows + a) * N;
        regroup(m, drv_rows + a * N, row, 0);
        mask[rows + a] = 0;
        for (i64 g = 0; g <= n; g++)
            for (i64 k = 0; k < group_width(m, g); k++)
                if (row[column(m, g, k, 1)] != 0.0)
                    mask[rows + a] |= (i64)1 << g;
    }
}

/* sum of a[k] b[k] over the groups of mask (grouped layout) */
static double masked_dot(const rpr_model *m, i64 mask, const double *a, const double *b)
{
    const i64 bs = block(m);
    double acc = 0.0;
    for (i64 bits = mask; bits; bits &= bits - 1) {
        const i64 g = next_group(bits), o = g * bs, w = group_width(m, g);
        for (i64 k = 0; k < w; k++)
            acc += a[o + k] * b[o + k];
    }
    return acc;
}

/* In-place Cholesky factor (lower triangle) of a symmetric positive definite a (n x n);
 * 0 if a pivot is not positive (singular or indefinite). S = J M^-1 J^T and the Gram
 * J J^T are SPD whenever J has full rank. */
int rpr_cholesky(double *a, i64 n)
{
    for (i64 j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (i64 k = 0; k < j; k++)
            d -= a[j * n + k] * a[j * n + k];
        if (!(d > 0.0))
            return 0;
        d = sqrt(d);
        a[j * n + j] = d;
        const double inv = 1.0 / d;
        for (i64 i = j + 1; i < n; i++) {
            double v = a[i * n + j];
            for (i64 k = 0; k < j; k++)
                v -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = v * inv;
        }
    }
    return 1;
}

/* b = (L L^T)^-1 b with the factor of rpr_cholesky */
void rpr_cholesky_solve(const double *a, double *b, i64 n)
{
    for (i64 i = 0; i < n; i++) {
        double v = b[i];
        for (i64 k = 0; k < i; k++)
            v -= a[i * n + k] * b[k];
        b[i] = v / a[i * n + i];
    }
    for (i64 i = n - 1; i >= 0; i--) {
        double v = b[i];
        for (i64 k = i + 1; k < n; k++)
            v -= a[k * n + i] * b[k];
        b[i] = v / a[i * n + i];
    }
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
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
    double *scratch = malloc(sizeof(double) * (size_t)(chain_scratch(m) + 1));
    if (!scratch)
        return RPR_NO_MEMORY;
    mass_and_forces_ws(m, q, qd, t, mass, force, scratch);
    free(scratch);
    return RPR_OK;
}

/* 1 / (m_s M_tt - M_rt^2 - sum_j M_te,j^2) per chain: the arrow block's pivot, scaled */
static void mass_pivots(const rpr_model *m, const double *mu, const double *mtt,
                        const double *cpl, double *inv)
{
    const i64 r = m->r;
    for (i64 i = 0; i < m->n; i++) {
        double d = m->mass * mtt[i] - mu[i] * mu[i];
        for (i64 j = 0; j < r; j++)
            d -= cpl[i * r + j] * cpl[i * r + j];
        inv[i] = 1.0 / d;
    }
}

/* out = M^-1 x over the groups of mask (grouped layout; other groups of out untouched):
 * each chain's block is an arrow matrix around theta_i, the platform's diagonal */
static void mass_solve(const rpr_model *m, i64 mask, const double *x, double *out,
                       const double *mu, const double *cpl, const double *inv)
{
    const i64 n = m->n, r = m->r, bs = block(m);
    const double ms = m->mass, inv_ms = 1.0 / ms;
    for (i64 i = 0; i < n; i++) {
        if (!(mask >> i & 1))
            continue;
        const double *xi = x + i * bs, *ci = cpl + i * r;
        double *oi = out + i * bs;
        double num = ms * xi[1] - mu[i] * xi[0];
        for (i64 j = 0; j < r; j++)
            num -= ci[j] * xi[2 + j];
        const double th = num * inv[i];
        oi[1] = th;
        oi[0] = (xi[0] - mu[i] * th) * inv_ms;
        for (i64 j = 0; j < r; j++)
            oi[2 + j] = (xi[2 + j] - ci[j] * th) * inv_ms;
    }
    if (mask >> n & 1) {
        const i64 o = n * bs;
        out[o] = x[o] / m->platform_mass;
        out[o + 1] = x[o + 1] / m->platform_mass;
        out[o + 2] = x[o + 2] / m->platform_inertia;
    }
}

i64 rpr_gamma(const rpr_model *m, const double *q, const double *qd, const double *drv,
              double *out)
{
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
    closure(m, q, qd, NULL, NULL, out, 0);
    rpr_actuation_of(m)->gamma(m, q, qd, drv, out + rpr_closure_rows(m));
    return RPR_OK;
}

/* doubles of the actuation's driving rows in X order (constraints_grouped's scratch) */
static i64 driving_scratch(const rpr_model *m)
{
    return rpr_actuation_of(m)->rows * rpr_coords(m);
}

i64 rpr_accelerations_workspace(const rpr_model *m)
{
    if (rpr_check_model(m) != RPR_OK)
        return -1;
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return chain_scratch(m) + m->n + 3 * N + 2 * mc * N + mc + mc * mc + driving_scratch(m);
}

/* acc (grouped) += sum_a rows_a lam_a over each row's groups */
static void add_rows(const rpr_model *m, const double *rows, const i64 *mask, const double *lam,
                     i64 count, double *acc)
{
    const i64 N = rpr_coords(m), bs = block(m);
    for (i64 a = 0; a < count; a++)
        for (i64 bits = mask[a]; bits; bits &= bits - 1) {
            const i64 g = next_group(bits), o = g * bs, w = group_width(m, g);
            const double *row = rows + a * N;
            for (i64 k = 0; k < w; k++)
                acc[o + k] += row[o + k] * lam[a];
        }
}

int rpr_accelerations(const rpr_model *m, const double *y, double t, const double *drv,
                      double *ydot, double *lam, double *ws)
{
    if (rpr_check_model(m) != RPR_OK)
        return 0;
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    const i64 n = m->n, r = m->r;
    const rpr_actuation *act = rpr_actuation_of(m);
    const double *q = y, *qd = y + N;
    double *o = ws;
    double *mu = o; o += n;
    double *mtt = o; o += n;
    double *cpl = o; o += n * r;
    double *inv = o; o += n;
    double *force = o; o += N;
    double *fg = o; o += N;
    double *acc = o; o += N;
    double *jac = o; o += mc * N;
    double *jminv = o; o += mc * N;
    double *rhs = o; o += mc;
    double *s = o; o += mc * mc;
    double *drv_rows = o;
    i64 mask[mc];
    chain_terms(m, q, qd, t, mu, mtt, cpl, force);
    if (act->forces)
        act->forces(m, q, qd, drv, force);
    mass_pivots(m, mu, mtt, cpl, inv);
    constraints_grouped(m, q, qd, drv, NULL, jac, rhs, mask, drv_rows);
    regroup(m, force, fg, 0);
    mass_solve(m, ((i64)1 << (n + 1)) - 1, fg, acc, mu, cpl, inv);
    for (i64 a = 0; a < mc; a++)
        mass_solve(m, mask[a], jac + a * N, jminv + a * N, mu, cpl, inv);
    for (i64 a = 0; a < mc; a++) {
        rhs[a] -= masked_dot(m, mask[a], jac + a * N, acc);
        for (i64 b = a; b < mc; b++) {
            const i64 both = mask[a] & mask[b];
            const double v = both ? masked_dot(m, both, jminv + a * N, jac + b * N) : 0.0;
            s[a * mc + b] = v;
            s[b * mc + a] = v;
        }
    }
    const int ok = rpr_cholesky(s, mc);
    if (ok) {
        rpr_cholesky_solve(s, rhs, mc);
        add_rows(m, jminv, mask, rhs, mc, acc);
    }
    memcpy(ydot, qd, sizeof(double) * (size_t)N);
    regroup(m, acc, ydot + N, 1);
    memcpy(lam, rhs, sizeof(double) * (size_t)mc);
    return ok;
}

/* jac (mc N), phi (mc), dq (2 N), gram (mc mc), v (mc), qd grouped (N), driving rows */
i64 rpr_project_workspace(const rpr_model *m)
{
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    return mc * N + mc + 2 * N + mc * mc + mc + N + driving_scratch(m);
}

/* max |Gamma| over the closure rows of phi */
static double closure_max(const rpr_model *m, const double *phi)
{
    double out = 0.0;
    for (i64 k = 0; k < rpr_closure_rows(m); k++)
        out = rpr_max(out, fabs(phi[k]));
    return out;
}

/* max |Phi| over all rows */
static double constraint_max(const double *phi, i64 mc)
{
    double out = 0.0;
    for (i64 k = 0; k < mc; k++)
        out = rpr_max(out, fabs(phi[k]));
    return out;
}

/* x (X order) -= J^T v, with J grouped */
static void subtract_transpose(const rpr_model *m, const double *jac, const i64 *mask,
                               const double *v, double *dq, double *x)
{
    const i64 N = rpr_coords(m);
    memset(dq, 0, sizeof(double) * (size_t)N);
    add_rows(m, jac, mask, v, rpr_cons(m), dq);
    regroup(m, dq, dq + N, 1);
    for (i64 k = 0; k < N; k++)
        x[k] -= dq[N + k];
}

/* Gauss-Newton (chord) iterations on Phi(q) = 0 with the Gram matrix J J^T of the state as
 * it comes, factorised once (one step's drift is O(tol), so J hardly moves and the
 * iteration contracts by that much per step); they stop once max |Phi| is at rounding
 * level (PROJECTION_CONVERGED). Then qd is projected onto the velocity constraints with the
 * same factor and J at the projected q. */
double rpr_project(const rpr_model *m, double *y, const double *drv, i64 iterations,
                   double *ws)
{
    static const double PROJECTION_CONVERGED = 1e-14; /* m (rad for angle rows) */
    const i64 N = rpr_coords(m), mc = rpr_cons(m);
    double *q = y, *qd = y + N;
    double *jac = ws, *phi = jac + mc * N, *dq = phi + mc, *g = dq + 2 * N, *v = g + mc * mc;
    double *qdg = v + mc, *drv_rows = qdg + N;
    i64 mask[mc];
    constraints_grouped(m, q, NULL, drv, phi, jac, NULL, mask, drv_rows);
    for (i64 a = 0; a < mc; a++)
        for (i64 b = a; b < mc; b++) {
            const i64 both = mask[a] & mask[b];
            const double x = both ? masked_dot(m, both, jac + a * N, jac + b * N) : 0.0;
            g[a * mc + b] = x;
            g[b * mc + a] = x;
        }
    if (!rpr_cholesky(g, mc))
        return closure_max(m, phi); /* rank-deficient J: the next right-hand side fails */
    for (i64 it = 0; it < iterations && constraint_max(phi, mc) > PROJECTION_CONVERGED; it++) {
        memcpy(v, phi, sizeof(double) * (size_t)mc);
        rpr_cholesky_solve(g, v, mc);
        subtract_transpose(m, jac, mask, v, dq, q);
        constraints_grouped(m, q, NULL, drv, phi, jac, NULL, mask, drv_rows);
    }
    const double residual = closure_max(m, phi);
    regroup(m, qd, qdg, 0);
    for (i64 a = 0; a < mc; a++)
        v[a] = masked_dot(m, mask[a], jac + a * N, qdg);
    rpr_actuation_of(m)->velocity(m, drv, v + rpr_closure_rows(m));
    rpr_cholesky_solve(g, v, mc);
    subtract_transpose(m, jac, mask, v, dq, qd);
    return residual;
}

double rpr_closure_residual_ws(const rpr_model *m, const double *y, const double *drv,
                               double *ws)
{
    (void)drv; /* the closure rows do not depend on the drive */
    double *phi = ws;
    closure(m, y, NULL, phi, NULL, NULL, 0);
    return closure_max(m, phi);
}

i64 rpr_closure_residual(const rpr_model *m, const double *y, const double *drv, double *out)
{
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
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
    if (rpr_check_model(m) != RPR_OK)
        return RPR_BAD_OPTION;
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
    for (i64 i = 0; i < N; i++) {
        mv[i] = 0.0;
        for (i64 k = 0; k < N; k++)
            mv[i] += mass[i * N + k] * qd[k];
    }
    double t = 0.0;
    for (i64 k = 0; k < N; k++)
        t += 0.5 * qd[k] * mv[k];
    free(mass);
    *out = t + v;
    return RPR_OK;
}
