"""Equations of motion of the flexible n-RPR manipulator: the Lagrange-multiplier DAE (20)-(21).

    M(X) X'' = Q(X, X', t) + Phi_X^T lambda,    Phi(X, t) = 0,

with T of Eq (14), V of Eq (15), closure Phi = Gamma of Eqs (18)-(19) and the moving
constraints rho_d - rho*(t), theta_d - theta*(t), phi_p - phi*(t) (Eqs 23-25). The index is
reduced to 1 by solving the constraints at acceleration level, Phi_X X'' = gamma, together
with the equations of motion (one linear KKT system per evaluation). The multipliers of the
three moving constraints are the actuator force on rho_d (N), the actuator torque on theta_d
(N m) and the torque that holds phi_p (N m).

Per chain (coordinates rho, theta, eta_1..r; kappa = 1 keeps the axial term -w theta_dot of
the link velocity that Eq (12) drops, kappa = 0 is the paper):
    M_rr = m,  M_rt = -kappa m a.eta,  M_tt = I_c + m (l^2/3 + l rho + rho^2) + kappa m eta.eta,
    M_te_j = m (l b_j + rho a_j),  M_ee = m I,
    Q_r = m (l/2 + rho) theta'^2 + (1 + kappa) m theta' a.eta',
    Q_t = -(1 - kappa) m rho' a.eta' - m (l + 2 rho) rho' theta' - 2 kappa m theta' eta.eta',
    Q_e_j = -(1 + kappa) m a_j rho' theta' + kappa m theta'^2 eta_j - k_j eta_j - c_j eta'_j,
where a_j, b_j are the modal integrals of psi_j and xi psi_j, k_j = EI alpha_j^4 / l^3 and
c_j = 2 zeta m omega_j (modal damping). With kappa = 0 these are the Appendix's
M_thetatheta, K_rhorho, K_thetarho, F_c_rho and F_c_theta. test/test_dynamics.py checks them
against Lagrange's equations derived symbolically from T and V.

The platform needs m_p > 0 and I_p > 0 (M is then positive definite). All kernels are
numba-compiled (cached on disk); parameters travel as flat arrays built by
`pack`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .modes import modal_integrals
from .params import Manipulator

# ipar layout
I_N, I_R, I_DRIVEN, I_KAPPA = range(4)
# fpar layout
F_L, F_M, F_IC, F_MP, F_IP, F_RPC, F_FX, F_FY, F_TZ, F_HX, F_HY, F_HZ, F_HW, F_HPHASE = range(14)
# modal rows
M_MEAN, M_MOMENT, M_TIP, M_STIFF, M_DAMP = range(5)


@dataclass(frozen=True)
class Packed:
    """A Manipulator as the flat arrays the compiled kernels take."""
    ipar: np.ndarray
    fpar: np.ndarray
    chains: np.ndarray
    modal: np.ndarray

    @property
    def args(self):
        return self.ipar, self.fpar, self.chains, self.modal


def pack(m: Manipulator) -> Packed:
    lk, mi = m.link, modal_integrals(m.r)
    mass, ei, l = lk.mass, lk.bending_stiffness, lk.length
    stiff = ei * mi.alpha ** 4 / l ** 3
    omega = np.sqrt(stiff / mass)
    ld = m.load
    ipar = np.array([m.n, m.r, m.driven_chain - 1, int(m.model.axial_velocity_term)], np.int64)
    fpar = np.array([l, mass, m.cylinder.inertia, m.platform.mass, m.platform.inertia,
                     m.platform.attachment_radius, ld.force[0], ld.force[1], ld.torque,
                     ld.harmonic_force[0], ld.harmonic_force[1], ld.harmonic_torque,
                     2.0 * math.pi * ld.harmonic_frequency, ld.harmonic_phase], np.float64)
    chains = np.array([[c.base_joint[0], c.base_joint[1], c.attachment_angle]
                       for c in m.chains], np.float64)
    modal = np.vstack([mi.mean, mi.moment, mi.tip, stiff,
                       2.0 * m.model.damping_ratio * mass * omega]).astype(np.float64)
    return Packed(ipar, fpar, chains, modal)


_jit = numba.njit(cache=True, fastmath=False, error_model="numpy")


@_jit
def size_of(ipar):
    n, r = ipar[I_N], ipar[I_R]
    return 2 * n + 3 + n * r, 2 * n + 3


@_jit
def drive_eval(dc, tau, out):
    """Quintic drive polynomial rows dc (3, 6) in tau: out[0]=pos, out[1]=vel, out[2]=acc."""
    for k in range(3):
        c = dc[k]
        out[0, k] = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
        out[1, k] = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])))
        out[2, k] = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]))


@_jit
def hermite(h, start, end, dc):
    """Quintic per drive coordinate on [0, h] matching pos, vel, acc (rows of start and end,
    each (3, 3)) at both ends, so the moving constraints are C2 across intervals: dc (3, 6)
    of ascending powers of tau."""
    for k in range(3):
        p0, v0, a0 = start[0, k], start[1, k], start[2, k]
        p1, v1, a1 = end[0, k], end[1, k], end[2, k]
        dc[k, 0], dc[k, 1], dc[k, 2] = p0, v0, 0.5 * a0
        dc[k, 3] = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h * h) / (2 * h ** 3)
        dc[k, 4] = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h * h) / (2 * h ** 4)
        dc[k, 5] = (12 * (p1 - p0) - 6 * (v1 + v0) * h - (a0 - a1) * h * h) / (2 * h ** 5)


@_jit
def constraints(q, drv, ipar, fpar, chains, modal, phi, jac):
    """Phi(q, t) into phi (2n+3) and Phi_q into jac (2n+3, N); drv rows = drive pos, vel, acc
    of (rho_d, theta_d, phi_p) at t."""
    n, r, d = ipar[I_N], ipar[I_R], ipar[I_DRIVEN]
    l, rpc = fpar[F_L], fpar[F_RPC]
    N = 2 * n + 3 + n * r
    ip = 2 * n
    jac[:, :] = 0.0
    php = q[ip + 2]
    for i in range(n):
        rho, th = q[i], q[n + i]
        e0 = 2 * n + 3 + i * r
        w = 0.0
        for j in range(r):
            w += modal[M_TIP, j] * q[e0 + j]
        c, s = math.cos(th), math.sin(th)
        ang = chains[i, 2] + php
        ca, sa = math.cos(ang), math.sin(ang)
        L = rho + l
        rx, ry = 2 * i, 2 * i + 1
        phi[rx] = chains[i, 0] + L * c - w * s - q[ip] - rpc * ca
        phi[ry] = chains[i, 1] + L * s + w * c - q[ip + 1] - rpc * sa
        jac[rx, i] = c
        jac[ry, i] = s
        jac[rx, n + i] = -L * s - w * c
        jac[ry, n + i] = L * c - w * s
        jac[rx, ip] = -1.0
        jac[ry, ip + 1] = -1.0
        jac[rx, ip + 2] = rpc * sa
        jac[ry, ip + 2] = -rpc * ca
        for j in range(r):
            jac[rx, e0 + j] = -s * modal[M_TIP, j]
            jac[ry, e0 + j] = c * modal[M_TIP, j]
    rows = 2 * n
    phi[rows] = q[d] - drv[0, 0]
    phi[rows + 1] = q[n + d] - drv[0, 1]
    phi[rows + 2] = q[ip + 2] - drv[0, 2]
    jac[rows, d] = 1.0
    jac[rows + 1, n + d] = 1.0
    jac[rows + 2, ip + 2] = 1.0
    return N


@_jit
def lu_solve(a, b):
    """Solve a x = b in place (b becomes x) by LU with partial pivoting; a is destroyed.

    Small dense systems (< 40 unknowns): faster here than a LAPACK call through numba, and
    it keeps scipy's LAPACK out of the start-up path."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big, p = abs(a[i, k]), i
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            b[k], b[p] = b[p], b[k]
        piv = a[k, k]
        for i in range(k + 1, n):
            f = a[i, k] / piv
            if f != 0.0:
                a[i, k] = f
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= a[k, j] * b[j]
        b[k] = acc / a[k, k]
    return True


@_jit
def chain_terms(q, qd, t, ipar, fpar, modal, mu, mtt, cpl, force):
    """The state-dependent entries of M (per chain: mu = M_rho_theta, mtt = M_theta_theta,
    cpl[i, j] = M_theta_eta_j; the rest of M is constant) and Q(q, qd, t) into force (N)."""
    n, r, kap = ipar[I_N], ipar[I_R], float(ipar[I_KAPPA])
    l, m = fpar[F_L], fpar[F_M]
    ip = 2 * n
    for i in range(n):
        rho, th_d, rho_d = q[i], qd[n + i], qd[i]
        e0 = 2 * n + 3 + i * r
        a_eta = 0.0
        a_etad = 0.0
        eta_eta = 0.0
        eta_etad = 0.0
        for j in range(r):
            a_eta += modal[M_MEAN, j] * q[e0 + j]
            a_etad += modal[M_MEAN, j] * qd[e0 + j]
            eta_eta += q[e0 + j] * q[e0 + j]
            eta_etad += q[e0 + j] * qd[e0 + j]
        mu[i] = -kap * m * a_eta
        mtt[i] = fpar[F_IC] + m * (l * l / 3.0 + l * rho + rho * rho) + kap * m * eta_eta
        force[i] = m * (0.5 * l + rho) * th_d * th_d + (1.0 + kap) * m * th_d * a_etad
        force[n + i] = (-(1.0 - kap) * m * rho_d * a_etad - m * (l + 2.0 * rho) * rho_d * th_d
                        - 2.0 * kap * m * th_d * eta_etad)
        for j in range(r):
            cpl[i, j] = m * (l * modal[M_MOMENT, j] + rho * modal[M_MEAN, j])
            force[e0 + j] = (-(1.0 + kap) * m * modal[M_MEAN, j] * rho_d * th_d
                             + kap * m * th_d * th_d * q[e0 + j]
                             - modal[M_STIFF, j] * q[e0 + j] - modal[M_DAMP, j] * qd[e0 + j])
    h = math.sin(fpar[F_HW] * t + fpar[F_HPHASE])
    force[ip] = fpar[F_FX] + fpar[F_HX] * h
    force[ip + 1] = fpar[F_FY] + fpar[F_HY] * h
    force[ip + 2] = fpar[F_TZ] + fpar[F_HZ] * h


@_jit
def mass_and_forces(q, qd, t, ipar, fpar, modal, mass, force):
    """Dense M(q) into mass (N, N) and Q(q, qd, t) into force (N)."""
    n, r = ipar[I_N], ipar[I_R]
    m = fpar[F_M]
    mu, mtt, cpl = np.empty(n), np.empty(n), np.empty((n, r))
    chain_terms(q, qd, t, ipar, fpar, modal, mu, mtt, cpl, force)
    mass[:, :] = 0.0
    for i in range(n):
        e0 = 2 * n + 3 + i * r
        mass[i, i] = m
        mass[i, n + i] = mu[i]
        mass[n + i, i] = mu[i]
        mass[n + i, n + i] = mtt[i]
        for j in range(r):
            mass[n + i, e0 + j] = cpl[i, j]
            mass[e0 + j, n + i] = cpl[i, j]
            mass[e0 + j, e0 + j] = m
    ip = 2 * n
    mass[ip, ip] = fpar[F_MP]
    mass[ip + 1, ip + 1] = fpar[F_MP]
    mass[ip + 2, ip + 2] = fpar[F_IP]


@_jit
def _mass_solve(x, out, ipar, fpar, mu, mtt, cpl):
    """out = M^-1 x in O(N): each chain block [rho, theta, eta] is an arrow matrix (only theta
    couples), eliminated in closed form through its theta Schur complement; the platform
    block is diagonal."""
    n, r = ipar[I_N], ipar[I_R]
    m = fpar[F_M]
    for i in range(n):
        e0 = 2 * n + 3 + i * r
        num = x[n + i] - mu[i] * x[i] / m
        den = mtt[i] - mu[i] * mu[i] / m
        for j in range(r):
            num -= cpl[i, j] * x[e0 + j] / m
            den -= cpl[i, j] * cpl[i, j] / m
        th = num / den
        out[n + i] = th
        out[i] = (x[i] - mu[i] * th) / m
        for j in range(r):
            out[e0 + j] = (x[e0 + j] - cpl[i, j] * th) / m
    ip = 2 * n
    out[ip] = x[ip] / fpar[F_MP]
    out[ip + 1] = x[ip + 1] / fpar[F_MP]
    out[ip + 2] = x[ip + 2] / fpar[F_IP]


@_jit
def gamma(q, qd, drv, ipar, fpar, chains, modal, out):
    """Right side of Phi_q q'' = gamma: minus the velocity-quadratic part of Phi''."""
    n, r = ipar[I_N], ipar[I_R]
    l, rpc = fpar[F_L], fpar[F_RPC]
    ip = 2 * n
    php, phpd = q[ip + 2], qd[ip + 2]
    for i in range(n):
        rho, th, rhod, thd = q[i], q[n + i], qd[i], qd[n + i]
        e0 = 2 * n + 3 + i * r
        w = 0.0
        wd = 0.0
        for j in range(r):
            w += modal[M_TIP, j] * q[e0 + j]
            wd += modal[M_TIP, j] * qd[e0 + j]
        c, s = math.cos(th), math.sin(th)
        ang = chains[i, 2] + php
        L = rho + l
        # quadratic terms: 2 rho' th' n - L th'^2 e - 2 w' th' e - w th'^2 n + r_pc phi'^2 e_ang
        along = -L * thd * thd - 2.0 * wd * thd
        normal = 2.0 * rhod * thd - w * thd * thd
        qx = along * c - normal * s + rpc * phpd * phpd * math.cos(ang)
        qy = along * s + normal * c + rpc * phpd * phpd * math.sin(ang)
        out[2 * i] = -qx
        out[2 * i + 1] = -qy
    out[2 * n] = drv[2, 0]
    out[2 * n + 1] = drv[2, 1]
    out[2 * n + 2] = drv[2, 2]


@_jit
def workspace_size(ipar):
    """Length of the scratch buffer `accelerations` needs (allocated once per run)."""
    n, r = ipar[I_N], ipar[I_R]
    N, mc = 2 * n + 3 + n * r, 2 * n + 3
    return 2 * n + n * r + 2 * N + 2 * mc * N + 2 * mc + mc * mc


@_jit
def accelerations(y, t, drv, ipar, fpar, chains, modal, ydot, lam, ws):
    """Index-1 DAE: M q'' = Q + Phi_q^T lambda with Phi_q q'' = gamma, solved through the
    Schur complement S = Phi_q M^-1 Phi_q^T (2n+3 square): S lambda = gamma - Phi_q M^-1 Q,
    q'' = M^-1 (Q + Phi_q^T lambda). y = [q, qd]; fills ydot = [qd, q''] and lam (2n+3);
    ws is scratch of workspace_size(ipar). Returns False if S is singular."""
    N, mc = size_of(ipar)
    n, r = ipar[I_N], ipar[I_R]
    q, qd = y[:N], y[N:]
    o = 0
    mu = ws[o:o + n]
    o += n
    mtt = ws[o:o + n]
    o += n
    cpl = ws[o:o + n * r].reshape((n, r))
    o += n * r
    force = ws[o:o + N]
    o += N
    acc = ws[o:o + N]
    o += N
    jac = ws[o:o + mc * N].reshape((mc, N))
    o += mc * N
    jminv = ws[o:o + mc * N].reshape((mc, N))
    o += mc * N
    phi = ws[o:o + mc]
    o += mc
    rhs = ws[o:o + mc]
    o += mc
    s = ws[o:o + mc * mc].reshape((mc, mc))
    chain_terms(q, qd, t, ipar, fpar, modal, mu, mtt, cpl, force)
    constraints(q, drv, ipar, fpar, chains, modal, phi, jac)
    gamma(q, qd, drv, ipar, fpar, chains, modal, rhs)
    for a in range(mc):
        _mass_solve(jac[a], jminv[a], ipar, fpar, mu, mtt, cpl)
    _mass_solve(force, acc, ipar, fpar, mu, mtt, cpl)
    for a in range(mc):
        v = rhs[a]
        for k in range(N):
            v -= jac[a, k] * acc[k]
        rhs[a] = v
        for b in range(a, mc):
            v = 0.0
            for k in range(N):
                v += jminv[a, k] * jac[b, k]
            s[a, b] = v
            s[b, a] = v
    ok = lu_solve(s, rhs)
    for a in range(mc):
        for k in range(N):
            acc[k] += jminv[a, k] * rhs[a]
    ydot[:N] = qd
    ydot[N:] = acc
    lam[:] = rhs
    return ok


@_jit
def _gram(jac):
    """jac jac^T (explicit loops: numba's matmul would load scipy's BLAS)."""
    mc, N = jac.shape
    g = np.zeros((mc, mc))
    for a in range(mc):
        for b in range(a, mc):
            acc = 0.0
            for k in range(N):
                acc += jac[a, k] * jac[b, k]
            g[a, b] = acc
            g[b, a] = acc
    return g


@_jit
def _matvec(a, x, out, transpose):
    """out = a x, or a^T x when transpose."""
    rows, cols = a.shape
    out[:] = 0.0
    for i in range(rows):
        for k in range(cols):
            if transpose:
                out[k] += a[i, k] * x[i]
            else:
                out[i] += a[i, k] * x[k]


@_jit
def project(y, drv, ipar, fpar, chains, modal, iterations):
    """Drift control: least-norm projection of q onto Phi = 0 (Gauss-Newton) and of qd onto
    Phi_q qd = [0, drive velocity]. Returns the closure residual max|Gamma| after it."""
    N, mc = size_of(ipar)
    n = ipar[I_N]
    q, qd = y[:N], y[N:]
    jac = np.empty((mc, N))
    phi = np.empty(mc)
    dq = np.empty(N)
    for _ in range(iterations):
        constraints(q, drv, ipar, fpar, chains, modal, phi, jac)
        lu_solve(_gram(jac), phi)
        _matvec(jac, phi, dq, True)
        q -= dq
    constraints(q, drv, ipar, fpar, chains, modal, phi, jac)
    residual = 0.0
    for k in range(2 * n):
        residual = max(residual, abs(phi[k]))
    v = np.empty(mc)
    _matvec(jac, qd, v, False)
    v[2 * n] -= drv[1, 0]
    v[2 * n + 1] -= drv[1, 1]
    v[2 * n + 2] -= drv[1, 2]
    lu_solve(_gram(jac), v)
    _matvec(jac, v, dq, True)
    qd -= dq
    return residual


@_jit
def closure_residual(y, drv, ipar, fpar, chains, modal):
    """max |Gamma| over the closure equations (m) of state y."""
    N, mc = size_of(ipar)
    jac = np.empty((mc, N))
    phi = np.empty(mc)
    constraints(y[:N], drv, ipar, fpar, chains, modal, phi, jac)
    out = 0.0
    for k in range(2 * ipar[I_N]):
        out = max(out, abs(phi[k]))
    return out


@_jit
def energy(y, ipar, fpar, modal):
    """T (Eq 14, or with the axial term) + V (Eq 15) of state y, J."""
    N, _ = size_of(ipar)
    q, qd = y[:N], y[N:]
    mass = np.zeros((N, N))
    force = np.empty(N)
    mass_and_forces(q, qd, 0.0, ipar, fpar, modal, mass, force)
    n, r = ipar[I_N], ipar[I_R]
    v = 0.0
    for i in range(n):
        for j in range(r):
            v += 0.5 * modal[M_STIFF, j] * q[2 * n + 3 + i * r + j] ** 2
    mv = np.empty(N)
    _matvec(mass, qd, mv, False)
    t = 0.0
    for k in range(N):
        t += 0.5 * qd[k] * mv[k]
    return t + v
