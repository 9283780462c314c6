"""Minimal-coordinate formulation: the independent check of the DAE solver, and the
linearised modal analysis.

With rho_d, theta_d, phi_p prescribed, every rigid coordinate u is a closed-form function
of (t, eta) (kinematics.coordinates_from_modes), so the motion is an ODE in eta alone:
    u' = Phi_u^-1 (v_drive - Phi_eta eta'),  X' = G eta' + [u'_drive; 0] form below,
    (G^T M G) eta'' = G^T (Q - M c),  G = [-Phi_u^-1 Phi_eta; I],  c = [Phi_u^-1 gamma; 0].
Nothing of the DAE path is reused but M, Q, Phi_q and gamma: no multipliers, no projection,
no drive polynomial (the analytic reference is used), and scipy's own DOP853.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import WorkspaceError
from .dynamics import Packed, constraints, gamma, mass_and_forces
from .kinematics import coordinates_from_modes, rigid_ik
from .params import Manipulator
from .trajectory import driving, reference


def _partition(x: np.ndarray, drv: np.ndarray, packed: Packed):
    """Phi_u (square, rigid coordinates) and Phi_eta at x."""
    lay = packed.layout
    phi, jac = np.empty(lay.constraints), np.empty((lay.constraints, lay.size))
    constraints(packed, x, drv, phi, jac)
    return jac[:, lay.rigid], jac[:, lay.flexible]


def reduced_matrices(x: np.ndarray, xd: np.ndarray, t: float, drv, packed: Packed):
    """(G, M, Q, c) of the reduced equations at state (x, xd); drv rows = drive pos/vel/acc."""
    lay = packed.layout
    phi_u, phi_e = _partition(x, drv, packed)
    nr = lay.size - lay.constraints
    g = np.vstack([-np.linalg.solve(phi_u, phi_e), np.eye(nr)])
    gam = np.empty(lay.constraints)
    gamma(packed, x, xd, drv, gam)
    c = np.concatenate([np.linalg.solve(phi_u, gam), np.zeros(nr)])
    mass, force = np.zeros((lay.size, lay.size)), np.empty(lay.size)
    mass_and_forces(packed, x, xd, t, mass, force)
    return g, mass, force, c


def rigid_rates(x: np.ndarray, eta_dot: np.ndarray, drv, packed: Packed):
    """u' from Phi_u u' = [0; drive velocity] - Phi_eta eta'."""
    lay = packed.layout
    phi_u, phi_e = _partition(x, drv, packed)
    b = np.zeros(lay.constraints)
    b[lay.driving_rows] = drv[1]
    return np.linalg.solve(phi_u, b - phi_e @ eta_dot)


def simulate_minimal(m: Manipulator, t_eval: np.ndarray, rtol: float = 1e-10,
                     atol: float = 1e-12):
    """Integrate the eta-ODE from the paper's start (eta = eta' = 0); returns (t, X) with X
    rebuilt in closed form at each output time."""
    from scipy.integrate import solve_ivp
    packed = Packed(m)
    nr = m.n * m.r

    def rhs(t, z):
        eta, eta_dot = z[:nr], z[nr:]
        drv = np.array(driving(m, t))
        x = coordinates_from_modes(m, drv[0], eta)
        xd = np.concatenate([rigid_rates(x, eta_dot, drv, packed), eta_dot])
        g, mass, force, c = reduced_matrices(x, xd, t, drv, packed)
        eta_dd = np.linalg.solve(g.T @ mass @ g, g.T @ (force - mass @ c))
        return np.concatenate([eta_dot, eta_dd])

    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), np.zeros(2 * nr), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    xs = np.array([coordinates_from_modes(m, driving(m, t)[0], sol.y[:nr, k])
                   for k, t in enumerate(sol.t)])
    return sol.t, xs


def natural_frequencies(m: Manipulator, pose=None) -> np.ndarray:
    """Natural frequencies (Hz, ascending) of the model linearised about rest at a platform
    pose (x_p, y_p, phi_p) with the driven coordinates locked (default: the trajectory's
    start). Rayleigh-Ritz: each is an upper bound that falls as r grows."""
    return modal_analysis(m, pose)[0]


def modal_analysis(m: Manipulator, pose=None) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies Hz, mode vectors in eta: columns, mass-normalised) at a pose."""
    from scipy.linalg import eigh
    pose = np.asarray(pose if pose is not None else start_pose(m), float)
    rho, theta = rigid_ik(m, pose)
    bad = np.flatnonzero((rho < 0) | (rho > m.link.length))
    if bad.size:
        i = bad[0]
        raise WorkspaceError(f"pose {tuple(float(v) for v in pose)} is outside the workspace: "
                             f"chain {i + 1} needs "
                             f"rho_{i + 1} = {rho[i]:.6g} m, stroke 0..{m.link.length:g} m")
    d = m.driven_chain - 1
    drive = np.array([rho[d], theta[d], pose[2]])
    packed = Packed(m)
    drv = np.array([drive, np.zeros(3), np.zeros(3)])
    x = coordinates_from_modes(m, drive, np.zeros((m.n, m.r)))
    g, mass, _, _ = reduced_matrices(x, np.zeros_like(x), 0.0, drv, packed)
    stiffness = np.diag(np.tile(packed.stiffness, m.n))
    omega2, vectors = eigh(stiffness, g.T @ mass @ g)
    return np.sqrt(np.maximum(omega2, 0.0)) / (2.0 * math.pi), vectors


def start_pose(m: Manipulator) -> np.ndarray:
    """(x_p, y_p, phi_p) of the trajectory at t = 0: the default pose of the modal analysis."""
    return reference(m, 0.0).pos
