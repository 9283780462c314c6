"""Solve the flexible n-RPR DAE: batch `simulate` and the stepping `Simulation`.

Both run the same compiled kernel (integrator.Grid.run) on the same grid of output times, so a
batch run and a run stepped interval by interval (the simulator node) are bit-identical.
The moving constraints come from the built-in reference (trajectory.driving) or from the
caller (the node's /rpr/actuator_command preview) as (pos, vel, acc) at each grid time.
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import IntegrationError
from ..metrics import deviation
from . import integrator
from .dynamics import Packed, closure_residual, constraints, energy
from .kinematics import Layout, check_trajectory, coordinates_from_modes, tip_deflections
from .params import Manipulator
from .trajectory import driving, reference_struct

MAX_STEPS_PER_INTERVAL = 200_000
DriveSample = tuple  # (pos (3,), vel (3,), acc (3,)) of (rho_d, theta_d, phi_p)


def consistent_state(m: Manipulator, drive: DriveSample, eta=None, eta_dot=None) -> np.ndarray:
    """[X, X'] satisfying closure and the moving constraints at position and velocity level
    (Eqs 18, 19, 22), for given modal displacements and rates (default zero, the paper)."""
    lay = Layout(m.n, m.r)
    eta = np.zeros((m.n, m.r)) if eta is None else np.asarray(eta, float).reshape(m.n, m.r)
    eta_dot = (np.zeros((m.n, m.r)) if eta_dot is None
               else np.asarray(eta_dot, float).reshape(m.n, m.r))
    x = coordinates_from_modes(m, drive[0], eta)
    mc = lay.constraints
    phi, jac = np.empty(mc), np.empty((mc, lay.size))
    constraints(Packed(m), x, np.array(drive, float), phi, jac)
    rhs = np.zeros(mc)
    rhs[lay.driving_rows] = drive[1]
    flex = eta_dot.ravel()
    rhs -= jac[:, lay.flexible] @ flex
    xd = np.concatenate([np.linalg.solve(jac[:, lay.rigid], rhs), flex])
    return np.concatenate([x, xd])


@dataclass
class Result:
    """Time series of a run; arrays have one row per output time."""
    manipulator: Manipulator
    t: np.ndarray
    x: np.ndarray            # coordinates X
    xd: np.ndarray           # rates
    multipliers: np.ndarray  # lambda: 2n closure, then force rho_d (N), torque theta_d, phi_p (N m)
    residual: np.ndarray     # max |Gamma| (m)
    drive: np.ndarray        # (rho_d, theta_d, phi_p) prescribed
    stats: dict = field(default_factory=dict)

    @property
    def layout(self) -> Layout:
        return Layout(self.manipulator.n, self.manipulator.r)

    @property
    def tip_deflection(self) -> np.ndarray:
        """w_i(l) per link (m)."""
        return tip_deflections(self.manipulator, self.x)

    @property
    def tip_rate(self) -> np.ndarray:
        return tip_deflections(self.manipulator, self.xd)

    @property
    def pose(self) -> np.ndarray:
        """(x_p, y_p, phi_p) actual."""
        return self.x[:, self.layout.platform]

    @property
    def reference(self) -> np.ndarray:
        """Desired pose: rigid forward kinematics of the driven chain's prescribed coordinates
        (equal to the Eq 22 reference for the built-in drive)."""
        m = self.manipulator
        ch = m.chains[m.driven_chain - 1]
        rho, th, php = self.drive.T
        l, r = m.link.length, m.platform.attachment_radius
        px = ch.base_joint[0] + (rho + l) * np.cos(th) - r * np.cos(ch.attachment_angle + php)
        py = ch.base_joint[1] + (rho + l) * np.sin(th) - r * np.sin(ch.attachment_angle + php)
        return np.stack([px, py, php], -1)

    @property
    def deviation(self) -> np.ndarray:
        """|P_actual - P_desired| (m), time-synchronous."""
        return deviation(self.pose, self.reference)

    @property
    def actuator(self) -> np.ndarray:
        """Force on rho_d (N), torque on theta_d (N m), torque holding phi_p (N m)."""
        return self.multipliers[:, self.layout.driving_rows]

    def energy(self) -> np.ndarray:
        p = Packed(self.manipulator)
        return np.array([energy(p, np.concatenate([a, b])) for a, b in zip(self.x, self.xd)])

    def window(self, t_end: float) -> "Result":
        keep = self.t <= t_end + 1e-12
        return Result(self.manipulator, self.t[keep], self.x[keep], self.xd[keep],
                      self.multipliers[keep], self.residual[keep], self.drive[keep], self.stats)


class Simulation:
    """Stepping API: advance the DAE interval by interval (reproducible, no wall time).

    drive0 / each advance's drive are (pos, vel, acc) of (rho_d, theta_d, phi_p); omitted,
    they come from the manipulator's built-in reference."""

    def __init__(self, m: Manipulator, *, eta0=None, eta_dot0=None,
                 drive0: DriveSample | None = None, t0: float = 0.0):
        self.m = m
        self.packed = Packed(m)
        self.options = integrator.options(m.solver.rtol, m.solver.atol,
                                          m.solver.max_constraint_residual,
                                          MAX_STEPS_PER_INTERVAL)
        self.t = float(t0)
        self.drive = np.array(drive0 if drive0 is not None else self._builtin(self.t), float)
        self.y = consistent_state(m, self.drive, eta0, eta_dot0)
        self.h = 1e-5
        self.stats = {"accepted": 0, "rejected": 0, "evaluations": 0}
        self.multipliers = np.empty(self.packed.layout.constraints)
        integrator.state_derivative(self.packed, self.y, self.t, self.drive, self.multipliers)
        self.stepper = integrator.Grid(self.packed, self.options, 2)  # the stepping API's
        self._reference = reference_struct(m)  # advance's built-in drive, computed in C

    def _builtin(self, t: float) -> DriveSample:
        pos, vel, acc = driving(self.m, t)
        return pos, vel, acc

    def current(self) -> Result:
        """The current state (at self.t) as a one-row Result, like `advance` returns."""
        half = len(self.y) // 2
        residual = closure_residual(self.packed, self.y, self.drive)
        return Result(self.m, np.array([self.t]), self.y[None, :half].copy(),
                      self.y[None, half:].copy(), self.multipliers[None].copy(),
                      np.array([residual]), self.drive[0][None].copy(), self.stats)

    def advance(self, t_next: float, drive: DriveSample | None = None) -> Result:
        """Integrate to t_next; returns a one-row Result at t_next.

        The simulator node's per-millisecond call: one kernel call on buffers made once
        (the built-in drive is computed inside it), then copies of the new row."""
        st = self.stepper
        st.y[:] = self.y
        st.t[0], st.t[1] = self.t, t_next
        st.drives[0] = self.drive
        if drive is None:
            st.io.reference = ctypes.addressof(self._reference)
        else:
            st.io.reference = None
            st.drives[1] = drive
        self._finish(st.run(self.h), st, st.y.copy())
        self.drive = st.drives[1].copy()
        row, half = st.out_y[1:].copy(), len(self.y) // 2  # the Result's own copy
        return Result(self.m, st.t[1:].copy(), row[:, :half], row[:, half:],
                      st.out_lam[1:].copy(), st.out_res[1:].copy(), self.drive[0][None],
                      self.stats)

    def run_grid(self, t: np.ndarray, pos, vel, acc) -> Result:
        """Batch over a grid whose first time is the current time (same kernel, one call)."""
        y0, lam0 = self.y.copy(), self.multipliers.copy()
        drives = np.ascontiguousarray(np.stack([pos, vel, acc], 1), dtype=float)
        drives[0] = self.drive
        grid = integrator.Grid(self.packed, self.options, len(t))
        grid.t[:], grid.drives[:], grid.y[:] = t, drives, self.y
        self._finish(grid.run(self.h), grid, grid.y)
        half = len(y0) // 2
        ys, yds, lams, res = grid.out_y[:, :half], grid.out_y[:, half:], grid.out_lam, grid.out_res
        ys[0], yds[0], lams[0], res[0] = y0[:half], y0[half:], lam0, 0.0
        self.drive = drives[-1]
        return Result(self.m, t, ys, yds, lams, res, drives[:, 0], self.stats)

    def _finish(self, status, grid: integrator.Grid, y) -> None:
        """Book a kernel call: statistics, failure -> IntegrationError, else y (never a
        buffer reused by the next call) is the new state."""
        io = grid.io
        stats, counts = self.stats, io.stats
        stats["accepted"] += counts[0]
        stats["rejected"] += counts[1]
        stats["evaluations"] += counts[2]
        if status != integrator.OK:
            k = io.k
            raise IntegrationError(self._failure(status, grid.t[k], grid.out_y[k + 1],
                                                 counts, grid.out_res[k + 1]))
        self.y, self.h, self.t = y, io.h, float(grid.t[-1])
        self.multipliers = grid.out_lam[-1].copy()

    def _failure(self, status, t, y, stats, residual) -> str:
        text = integrator.STATUS_TEXT[status]
        if status == integrator.STROKE:
            i = int(stats[3])
            rho = y[i]
            limit = "0 m" if rho < 0 else f"l = {self.m.link.length:g} m"
            return (f"integration stopped after t = {t:.6g} s: chain {i + 1} left its stroke, "
                    f"rho_{i + 1} = {rho:.6g} m beyond the limit {limit}")
        if status == integrator.DRIFT:
            return (f"integration stopped after t = {t:.6g} s: closure residual {residual:.3g} m "
                    f"exceeds solver.max_constraint_residual = "
                    f"{self.m.solver.max_constraint_residual:g} m")
        return f"integration failed after t = {t:.6g} s: {text}"

    def energy(self) -> float:
        return float(energy(self.packed, self.y))


def time_grid(duration: float, rate: float) -> np.ndarray:
    """t_k = k / rate for k = 0..round(duration * rate) (exact multiples, as the node uses)."""
    count = int(round(duration * rate))
    if count < 1:
        raise IntegrationError(f"duration {duration:g} s holds no sample at {rate:g} Hz")
    return np.arange(count + 1) / rate


def simulate(m: Manipulator, duration: float, rate: float = 10_000.0, *, eta0=None,
             eta_dot0=None, check_workspace: bool = True) -> Result:
    """Batch run of the built-in reference from t = 0, sampled at t_k = k / rate."""
    if not math.isfinite(duration) or duration <= 0:
        raise IntegrationError(f"duration = {duration} s must be > 0")
    if check_workspace:
        check_trajectory(m, duration)
    t = time_grid(duration, rate)
    pos, vel, acc = driving(m, t)
    sim = Simulation(m, eta0=eta0, eta_dot0=eta_dot0)
    return sim.run_grid(t, pos, vel, acc)
