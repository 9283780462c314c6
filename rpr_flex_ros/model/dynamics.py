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

The platform needs m_p > 0 and I_p > 0 (M is then positive definite). The kernels are plain
C (kernel.c, compiled by setuptools at install, loaded with ctypes; same operation order as
the formulas here); the functions below are thin checked wrappers of the same names.
Parameters travel as flat arrays built by `pack`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _clib as C
from .modes import modal_integrals
from . import params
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
    act = list(params.joint_indices(m, m.actuated)) if m.effort_mode else []
    ipar = np.array([m.n, m.r, m.driven_chain - 1, int(m.model.axial_velocity_term),
                     int(m.effort_mode), len(act), *(act + [0, 0, 0])[:3]], np.int64)
    fpar = np.array([l, mass, m.cylinder.inertia, m.platform.mass, m.platform.inertia,
                     m.platform.attachment_radius, ld.force[0], ld.force[1], ld.torque,
                     ld.harmonic_force[0], ld.harmonic_force[1], ld.harmonic_torque,
                     2.0 * math.pi * ld.harmonic_frequency, ld.harmonic_phase], np.float64)
    chains = np.array([[c.base_joint[0], c.base_joint[1], c.attachment_angle]
                       for c in m.chains], np.float64)
    modal = np.vstack([mi.mean, mi.moment, mi.tip, stiff,
                       2.0 * m.model.damping_ratio * mass * omega]).astype(np.float64)
    return Packed(ipar, fpar, chains, modal)


# ---------------------------------------------------------------- compiled kernels (kernel.c)

_F, _I, _FW, _D, _L = C.F64, C.I64, C.F64W, C.DBL, C.LONG
_PAR = (_I, _F, _F, _F)  # ipar, fpar, chains, modal
_drive_eval = C.declare("rpr_drive_eval", None, _F, _D, _FW)
_hermite = C.declare("rpr_hermite", None, _D, _F, _F, _FW)
_constraints = C.declare("rpr_constraints", _L, _F, _F, *_PAR, _FW, _FW)
_mass_and_forces = C.declare("rpr_mass_and_forces", C.INT, _F, _F, _D, _I, _F, _F, _FW, _FW)
_gamma = C.declare("rpr_gamma", None, _F, _F, _F, *_PAR, _FW)
_workspace_size = C.declare("rpr_workspace_size", _L, _I)
_accelerations = C.declare("rpr_accelerations", C.INT, _F, _D, _F, *_PAR, _FW, _FW, _FW)
_project = C.declare("rpr_project", _D, _FW, _F, *_PAR, _L)
_closure_residual = C.declare("rpr_closure_residual", _D, _F, _F, *_PAR)
_energy = C.declare("rpr_energy", _D, _F, _I, _F, _F)


def drive_eval(dc, tau, out):
    """Quintic drive polynomial rows dc (3, 6) in tau: out[0]=pos, out[1]=vel, out[2]=acc."""
    _drive_eval(C.arg_in(dc, "dc", shape=(3, 6)), float(tau), C.arg_out(out, "out", shape=(3, 3)))


def hermite(h, start, end, dc):
    """Quintic per drive coordinate on [0, h] matching pos, vel, acc (rows of start and end,
    each (3, 3)) at both ends, so the moving constraints are C2 across intervals: dc (3, 6)
    of ascending powers of tau."""
    _hermite(float(h), C.arg_in(start, "start", shape=(3, 3)), C.arg_in(end, "end", shape=(3, 3)),
             C.arg_out(dc, "dc", shape=(3, 6)))


def constraints(q, drv, ipar, fpar, chains, modal, phi, jac):
    """Phi(q, t) into phi (2n+3) and Phi_q into jac (2n+3, N); drv rows = drive pos, vel, acc
    of (rho_d, theta_d, phi_p) at t. Returns N."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    return int(_constraints(C.arg_in(q, "q", N), C.arg_in(drv, "drv", shape=(3, 3)), ipar, fpar,
                            chains, modal, C.arg_out(phi, "phi", mc),
                            C.arg_out(jac, "jac", shape=(mc, N))))


def mass_and_forces(q, qd, t, ipar, fpar, modal, mass, force):
    """Dense M(q) into mass (N, N) and Q(q, qd, t) into force (N)."""
    ipar, fpar, _, modal, n, r, N, mc = C.params(ipar, fpar, None, modal)
    if not _mass_and_forces(C.arg_in(q, "q", N), C.arg_in(qd, "qd", N), float(t), ipar, fpar,
                            modal, C.arg_out(mass, "mass", shape=(N, N)),
                            C.arg_out(force, "force", N)):
        raise MemoryError("mass_and_forces: out of memory")


def gamma(q, qd, drv, ipar, fpar, chains, modal, out):
    """Right side of Phi_q q'' = gamma: minus the velocity-quadratic part of Phi''."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    _gamma(C.arg_in(q, "q", N), C.arg_in(qd, "qd", N), C.arg_in(drv, "drv", shape=(3, 3)), ipar,
           fpar, chains, modal, C.arg_out(out, "out", mc))


def workspace_size(ipar):
    """Length of the scratch buffer `accelerations` needs (allocated once per run)."""
    return int(_workspace_size(C.arg_in(ipar, "ipar", shape=(9,), dtype=np.int64)))


def accelerations(y, t, drv, ipar, fpar, chains, modal, ydot, lam, ws):
    """Index-1 DAE: M q'' = Q + Phi_q^T lambda with Phi_q q'' = gamma, solved through the
    Schur complement S = Phi_q M^-1 Phi_q^T (2n+3 square): S lambda = gamma - Phi_q M^-1 Q,
    q'' = M^-1 (Q + Phi_q^T lambda). y = [q, qd]; fills ydot = [qd, q''] and lam (2n+3);
    ws is scratch of workspace_size(ipar). Returns False if S is singular."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    return bool(_accelerations(
        C.arg_in(y, "y", 2 * N), float(t), C.arg_in(drv, "drv", shape=(3, 3)), ipar, fpar, chains,
        modal, C.arg_out(ydot, "ydot", 2 * N), C.arg_out(lam, "lam", mc),
        C.arg_out(ws, "ws", int(_workspace_size(ipar)))))


def project(y, drv, ipar, fpar, chains, modal, iterations):
    """Drift control: least-norm projection of q onto Phi = 0 (Gauss-Newton) and of qd onto
    Phi_q qd = [0, drive velocity], in place on y = [q, qd]. Returns the closure residual
    max|Gamma| after it."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    res = _project(C.arg_out(y, "y", 2 * N), C.arg_in(drv, "drv", shape=(3, 3)), ipar, fpar,
                   chains, modal, int(iterations))
    if res < 0.0:
        raise MemoryError("project: out of memory")
    return res


def closure_residual(y, drv, ipar, fpar, chains, modal):
    """max |Gamma| over the closure equations (m) of state y."""
    ipar, fpar, chains, modal, n, r, N, mc = C.params(ipar, fpar, chains, modal)
    res = _closure_residual(C.arg_in(y, "y", N), C.arg_in(drv, "drv", shape=(3, 3)), ipar, fpar,
                            chains, modal)
    if res < 0.0:
        raise MemoryError("closure_residual: out of memory")
    return res


def energy(y, ipar, fpar, modal):
    """T (Eq 14, or with the axial term) + V (Eq 15) of state y, J."""
    ipar, fpar, _, modal, n, r, N, mc = C.params(ipar, fpar, None, modal)
    return _energy(C.arg_in(y, "y", 2 * N), ipar, fpar, modal)
