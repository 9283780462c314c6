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
C (kernel/model.c, compiled by setuptools at install, loaded with ctypes; same operation
order as the formulas here); the functions below are thin checked wrappers of the same
names. Parameters travel as one rpr_model struct (kernel.h) built by `Packed`.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from . import _clib as C
from .layout import Layout
from .modes import modal_integrals
from .params import Manipulator


def layout_of(m: Manipulator, actuation: str | None = None) -> Layout:
    """Where every coordinate and constraint row of m sits in the kernel's vectors (driving
    rows in prescribed mode only), without building the kernel's model."""
    return Layout(m.n, m.r, C.ACTUATION_ROWS[actuation or m.actuation.mode])


class Packed:
    """A Manipulator as the kernel's rpr_model struct (`struct`, at `address`) and the arrays
    its pointers refer to, kept alive here: chains (n, 3) and the modal rows (r each) mean
    a_j, moment b_j, tip psi_j(1), stiffness k_j (N/m), damping c_j (N s/m)."""

    def __init__(self, m: Manipulator, actuation: str | None = None):
        actuation = actuation or m.actuation.mode  # effort: closure rows only, Q_q += u_q
        act = list(m.actuated_coordinates) if actuation == "effort" else []
        lk, mi = m.link, modal_integrals(m.r)
        mass, ei, l = lk.mass, lk.bending_stiffness, lk.length
        stiff = ei * mi.alpha ** 4 / l ** 3
        omega = np.sqrt(stiff / mass)
        ld = m.load
        self.layout = layout_of(m, actuation)
        self.chains = np.array([[c.base_joint[0], c.base_joint[1], c.attachment_angle]
                                for c in m.chains], np.float64)
        self.mean, self.moment, self.tip = (np.ascontiguousarray(a, np.float64)
                                            for a in (mi.mean, mi.moment, mi.tip))
        self.stiffness = np.ascontiguousarray(stiff, np.float64)
        self.damping = np.ascontiguousarray(2.0 * m.model.damping_ratio * mass * omega,
                                            np.float64)
        self.struct = C.Model(
            n=m.n, r=m.r, driven=m.driven_chain - 1, axial_term=int(m.model.axial_velocity_term),
            actuation=C.ACTUATIONS[actuation], length=l, mass=mass,
            cylinder_inertia=m.cylinder.inertia, platform_mass=m.platform.mass,
            platform_inertia=m.platform.inertia,
            attachment_radius=m.platform.attachment_radius,
            load=(C.DBL * 3)(ld.force[0], ld.force[1], ld.torque),
            harmonic=(C.DBL * 3)(ld.harmonic_force[0], ld.harmonic_force[1],
                                 ld.harmonic_torque),
            harmonic_omega=2.0 * math.pi * ld.harmonic_frequency,
            harmonic_phase=ld.harmonic_phase,
            **{k: getattr(self, k).ctypes.data
               for k in ("chains", "mean", "moment", "tip", "stiffness", "damping")},
            n_actuated=len(act), actuated=(C.LONG * 3)(*(act + [0, 0, 0])[:3]))
        self.address = ctypes.addressof(self.struct)


# ---------------------------------------------------------------- compiled kernels (model.c)

_F, _FW, _D, _L, _P = C.F64, C.F64W, C.DBL, C.LONG, C.VOIDP
_constraints = C.declare("rpr_constraints", _L, _P, _F, _F, _FW, _FW)
_mass_and_forces = C.declare("rpr_mass_and_forces", _L, _P, _F, _F, _D, _FW, _FW)
_gamma = C.declare("rpr_gamma", _L, _P, _F, _F, _F, _FW)
_workspace_size = C.declare("rpr_accelerations_workspace", _L, _P)
_accelerations = C.declare("rpr_accelerations", C.INT, _P, _F, _D, _F, _FW, _FW, _FW)
_closure_residual = C.declare("rpr_closure_residual", _L, _P, _F, _F, C.DBLP)
_energy = C.declare("rpr_energy", _L, _P, _F, C.DBLP)


def _by_address(name: str, *argtypes):
    """A second function object of a kernel entry point taking addresses (C.addr): the
    checked wrappers' argtypes stay as they are."""
    fn = C.lib[name]
    fn.restype, fn.argtypes = _L, list(argtypes)
    return fn


_constraints_at = _by_address("rpr_constraints", _P, _P, _P, _P, _P)
_mass_and_forces_at = _by_address("rpr_mass_and_forces", _P, _P, _P, _D, _P, _P)


def _drv(drv) -> np.ndarray:
    return C.arg_in(drv, "drv", shape=(3, 3))


def constraints(p: Packed, q, drv, phi, jac):
    """Phi(q, t) into phi (2n+3) and Phi_q into jac (2n+3, N); drv rows = drive pos, vel, acc
    of (rho_d, theta_d, phi_p) at t. Returns N."""
    N, mc = p.layout.size, p.layout.constraints
    C.check_status(_constraints(p.address, C.arg_in(q, "q", N), _drv(drv),
                                C.arg_out(phi, "phi", mc), C.arg_out(jac, "jac", shape=(mc, N))),
                   "constraints")
    return N


def mass_and_forces(p: Packed, q, qd, t, mass, force):
    """Dense M(q) into mass (N, N) and Q(q, qd, t) into force (N)."""
    N = p.layout.size
    C.check_status(_mass_and_forces(p.address, C.arg_in(q, "q", N), C.arg_in(qd, "qd", N),
                                    float(t), C.arg_out(mass, "mass", shape=(N, N)),
                                    C.arg_out(force, "force", N)), "mass_and_forces")


def systems(p: Packed, q, qd, t):
    """M (K, N, N), Q (K, N) and Phi_q (K, 2n+3, N) at K states (rows of q, qd at times t,
    drive rows at zero): mass_and_forces and constraints over many states with the arrays
    checked once (~1 us a call instead of ~20; control.reference's inverse dynamics)."""
    N, mc = p.layout.size, p.layout.constraints
    t = C.arg_in(t, "t")
    q, qd = (C.arg_in(a, name, shape=(len(t), N)) for a, name in ((q, "q"), (qd, "qd")))
    mass, force = np.empty((len(t), N, N)), np.empty((len(t), N))
    phi, jac, drv = np.empty(mc), np.empty((len(t), mc, N)), np.zeros((3, 3))
    rows = [C.addr(a) for a in (q, qd, mass, force, jac)]
    steps = [a.strides[0] for a in (q, qd, mass, force, jac)]
    for k in range(len(t)):
        aq, aqd, am, af, aj = (a + k * s for a, s in zip(rows, steps))
        C.check_status(_mass_and_forces_at(p.address, aq, aqd, float(t[k]), am, af),
                       "mass_and_forces")
        C.check_status(_constraints_at(p.address, aq, C.addr(drv), C.addr(phi), aj),
                       "constraints")
    return mass, force, jac


def gamma(p: Packed, q, qd, drv, out):
    """Right side of Phi_q q'' = gamma: minus the velocity-quadratic part of Phi''."""
    N = p.layout.size
    C.check_status(_gamma(p.address, C.arg_in(q, "q", N), C.arg_in(qd, "qd", N), _drv(drv),
                          C.arg_out(out, "out", p.layout.constraints)), "gamma")


def workspace_size(p: Packed) -> int:
    """Length of the scratch buffer `accelerations` needs."""
    return int(_workspace_size(p.address))


def accelerations(p: Packed, y, t, drv, ydot, lam, ws) -> bool:
    """Index-1 DAE: M q'' = Q + Phi_q^T lambda with Phi_q q'' = gamma, solved through the
    Schur complement S = Phi_q M^-1 Phi_q^T (2n+3 square): S lambda = gamma - Phi_q M^-1 Q,
    q'' = M^-1 (Q + Phi_q^T lambda). y = [q, qd]; fills ydot = [qd, q''] and lam (2n+3);
    ws is scratch of workspace_size(p). Returns False if S is singular."""
    N = p.layout.size
    return bool(_accelerations(
        p.address, C.arg_in(y, "y", 2 * N), float(t), _drv(drv),
        C.arg_out(ydot, "ydot", 2 * N), C.arg_out(lam, "lam", p.layout.constraints),
        C.arg_out(ws, "ws", workspace_size(p))))


def closure_residual(p: Packed, y, drv) -> float:
    """max |Gamma| over the closure equations (m) of state y."""
    out = C.DBL()
    C.check_status(_closure_residual(p.address, C.arg_in(y, "y", p.layout.size), _drv(drv),
                                     ctypes.byref(out)), "closure_residual")
    return out.value


def energy(p: Packed, y) -> float:
    """T (Eq 14, or with the axial term) + V (Eq 15) of state y, J."""
    out = C.DBL()
    C.check_status(_energy(p.address, C.arg_in(y, "y", 2 * p.layout.size), ctypes.byref(out)),
                   "energy")
    return out.value
