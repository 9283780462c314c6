"""What a controller tracks: the actuated joints' references through the rigid inverse
kinematics of the reference pose, and the rigid-model feedforward (inverse dynamics).

The rigid model is the same manipulator with model.modes = 0. Its inverse dynamics for an
actuated set B (the columns of the identity at the actuated coordinates): every coordinate
of the rigid robot follows from the reference pose by inverse kinematics, so
    M q'' - Q = Phi_q^T lambda + B u
is linear in the closure multipliers lambda (2n) and the efforts u; it is square for three
actuators (least-norm u beyond). For the default set [rho_d, theta_d, phi_p] u equals the
driving multipliers of a prescribed rigid run (test/test_controllers.py checks it).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..model import params
from ..model.dynamics import Packed, constraints, mass_and_forces
from ..model.params import Manipulator
from ..model.trajectory import chain_ik, reference


def rigid(m: Manipulator) -> Manipulator:
    """The rigid-link model of m (modes 0): what the baseline is tuned on."""
    return m.replace(model=dataclasses.replace(m.model, modes=0))


def rigid_coordinates(m: Manipulator, t):
    """Rigid-link coordinates [rho_1..n, theta_1..n, x_p, y_p, phi_p] of the reference at
    times t (K,): pos, vel, acc, each (K, 2n + 3)."""
    t = np.atleast_1d(np.asarray(t, float))
    pose = reference(m, t)
    ik = [chain_ik(m, i, pose) for i in range(m.n)]
    return tuple(np.column_stack([*(c[d][0] for c in ik), *(c[d][1] for c in ik), p])
                 for d, p in enumerate((pose.pos, pose.vel, pose.acc)))


def joint_reference(m: Manipulator, t):
    """References of the actuated joints (order m.actuated) at times t: pos, vel, acc (K, a)."""
    idx = list(params.joint_indices(m, m.actuated))
    return tuple(c[:, idx] for c in rigid_coordinates(m, t))


def feedforward(m: Manipulator, t) -> np.ndarray:
    """Rigid inverse dynamics: efforts (K, a) on the actuated joints that move the rigid
    model along the reference (external load included)."""
    p = Packed(rigid(m), "prescribed")  # its closure rows come first
    idx = list(params.joint_indices(m, m.actuated))
    t = np.atleast_1d(np.asarray(t, float))
    q, qd, qdd = rigid_coordinates(m, t)
    N, nc = q.shape[1], 2 * m.n
    mass, force = np.empty((N, N)), np.empty(N)
    phi, jac = np.empty(nc + 3), np.empty((nc + 3, N))
    basis = np.zeros((N, len(idx)))
    basis[idx, range(len(idx))] = 1.0
    out = np.empty((len(t), len(idx)))
    for k in range(len(t)):
        mass_and_forces(p, q[k], qd[k], t[k], mass, force)
        constraints(p, q[k], np.zeros((3, 3)), phi, jac)
        lhs = np.hstack([jac[:nc].T, basis])
        sol = np.linalg.lstsq(lhs, mass @ qdd[k] - force, rcond=None)[0]
        out[k] = sol[nc:]
    return out
