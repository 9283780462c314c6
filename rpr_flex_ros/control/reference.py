"""What a controller tracks: the actuated joints' references through the rigid inverse
kinematics of the reference pose, and the rigid-model feedforward (inverse dynamics).

The rigid model is the same manipulator with model.modes = 0. Its inverse dynamics for an
actuated set B (the columns of the identity at the actuated coordinates): every coordinate
of the rigid robot follows from the reference pose by inverse kinematics, so
    M q'' - Q = Phi_q^T lambda + B u
is linear in the closure multipliers lambda (2n) and the efforts u; it is square for three
actuators (least-norm u beyond). For the default set [rho_d, theta_d, phi_p] u equals the
driving multipliers of a prescribed rigid run (test/test_controllers.py checks it).

All of it depends on time only, so a law at a fixed sample rate takes it from a Table: the
terms of a block of samples computed at once (one vectorised IK for the block instead of a
dozen small calls per sample), the same numbers bit for bit as computed per sample.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..model.dynamics import Packed, systems
from ..model.kinematics import PoseDerivatives, chain_ik
from ..model.layout import Layout
from ..model.params import Manipulator
from ..model.trajectory import Plan

BLOCK = 250  # samples of a Table computed at once: 0.25 s at 1 kHz, ~10 ms of CPU


def rigid(m: Manipulator) -> Manipulator:
    """The rigid-link model of m (modes 0): what the baseline is tuned on."""
    return m.replace(model=dataclasses.replace(m.model, modes=0))


def _times(t) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, float))


def _rigid_coordinates(m: Manipulator, pose: PoseDerivatives):
    ik = [chain_ik(m, i, pose) for i in range(m.n)]
    return tuple(np.column_stack([*(c[d][0] for c in ik), *(c[d][1] for c in ik), p])
                 for d, p in enumerate((pose.pos, pose.vel, pose.acc)))


def rigid_coordinates(m: Manipulator, t):
    """Rigid-link coordinates [rho_1..n, theta_1..n, x_p, y_p, phi_p] of the reference at
    times t (K,): pos, vel, acc, each (K, 2n + 3)."""
    return _rigid_coordinates(m, Plan(m).reference(_times(t)))


def joint_reference(m: Manipulator, t):
    """References of the actuated joints (order m.actuated) at times t: pos, vel, acc (K, a)."""
    idx = list(m.actuated_coordinates)
    return tuple(c[:, idx] for c in rigid_coordinates(m, t))


class _InverseDynamics:
    """The rigid model's inverse dynamics for m's actuated set, its struct built once."""

    def __init__(self, m: Manipulator) -> None:
        self.packed = Packed(rigid(m), "prescribed")  # its closure rows come first
        self.idx = list(m.actuated_coordinates)
        self.nc, N = 2 * m.n, self.packed.layout.size
        self.basis = np.zeros((N, len(self.idx)))
        self.basis[self.idx, range(len(self.idx))] = 1.0

    def __call__(self, t: np.ndarray, q, qd, qdd) -> np.ndarray:
        """Efforts (K, a) along rigid coordinates q, qd, qdd (K, N) at times t (K,): the K
        systems assembled, then solved at once when square (three actuators), else each by
        least squares (least-norm u)."""
        nc = self.nc
        mass, force, jac = systems(self.packed, q, qd, t)
        lhs = np.concatenate([np.swapaxes(jac[:, :nc], 1, 2),
                              np.broadcast_to(self.basis, (len(t), *self.basis.shape))], 2)
        rhs = (mass @ qdd[:, :, None])[:, :, 0] - force
        if lhs.shape[1] == lhs.shape[2]:
            sol = np.linalg.solve(lhs, rhs[:, :, None])[:, :, 0]
        else:
            sol = np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(lhs, rhs)])
        return sol[:, nc:]


def feedforward(m: Manipulator, t) -> np.ndarray:
    """Rigid inverse dynamics: efforts (K, a) on the actuated joints that move the rigid
    model along the reference (external load included)."""
    t = _times(t)
    return _InverseDynamics(m)(t, *rigid_coordinates(m, t))


def rigid_jacobian(m: Manipulator, pose: np.ndarray, names) -> np.ndarray:
    """J (K, a, 3) with q_a' = J p' for the rigid inverse kinematics at platform poses
    (K, 3), rows of J in the order of the joints `names`."""
    pose = np.reshape(pose, (-1, 3))
    order = Layout(m.n, m.r).joint_names
    slot = [order.index(name) for name in names]
    zero, cols = np.zeros_like(pose), []
    for k in range(3):
        rates = np.zeros_like(pose)
        rates[:, k] = 1.0
        ik = [chain_ik(m, i, PoseDerivatives(pose, rates, zero))[1] for i in range(m.n)]
        cols.append(np.column_stack([*(c[0] for c in ik), *(c[1] for c in ik), rates[:, 2]]))
    return np.stack(cols, 2)[:, slot]  # (K, 2n+1, 3) -> the named rows


@dataclass(frozen=True)
class Terms:
    """The reference terms of a law at K times: actuated joints' pos, vel and feedforward
    (K, a); with the platform (law tip) also the pose, its rate (K, 3) and J (K, a, 3)."""
    pos: np.ndarray
    vel: np.ndarray
    feedforward: np.ndarray
    pose: np.ndarray | None = None
    rate: np.ndarray | None = None
    jacobian: np.ndarray | None = None


class Table:
    """The reference terms of m's actuated joints at the sample times t_k = k / rate (rate
    None: no grid, every time on its own), computed BLOCK samples at a time and kept for the
    current block, along `plan` (default m's own reference). Assigning `plan` (a live change)
    drops what was computed along the old one."""

    def __init__(self, m: Manipulator, rate: float | None = None, platform: bool = False,
                 plan: Plan | None = None) -> None:
        self.m, self.rate, self.platform = m, rate, platform
        self.idx = list(m.actuated_coordinates)
        self.dynamics = _InverseDynamics(m)
        self.plan = plan

    @property
    def plan(self) -> Plan:
        """The plan the table's terms come from."""
        return self._plan

    @plan.setter
    def plan(self, plan: Plan | None) -> None:
        self._plan = plan or Plan(self.m)
        self._block, self._terms = None, None

    def compute(self, t) -> Terms:
        """The terms at times t (K,), vectorised."""
        t = _times(t)
        pose = self._plan.reference(t)
        q, qd, qdd = _rigid_coordinates(self.m, pose)
        terms = Terms(q[:, self.idx], qd[:, self.idx], self.dynamics(t, q, qd, qdd))
        if not self.platform:
            return terms
        return dataclasses.replace(terms, pose=pose.pos, rate=pose.vel,
                                   jacobian=rigid_jacobian(self.m, pose.pos, self.m.actuated))

    def at(self, t: float) -> tuple[Terms, int]:
        """(terms, row) of time t: from the block of t when t is a sample time k / rate."""
        if self.rate is not None:
            k = round(t * self.rate)
            if k / self.rate == t:
                block, row = divmod(k, BLOCK)
                if block != self._block:
                    first = block * BLOCK
                    self._terms = self.compute(np.arange(first, first + BLOCK) / self.rate)
                    self._block = block
                return self._terms, row
        return self.compute(t), 0
