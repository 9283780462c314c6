"""Solve the flexible n-RPR DAE: batch `simulate` and the stepping `Simulation`.

Both run the same compiled kernel (integrator.Grid.run) on the same grid of output times, so a
batch run and a run stepped interval by interval (the simulator node) are bit-identical.
The moving constraints come from the built-in reference (trajectory.driving) or from the
caller (the node's /rpr/actuator_command preview) as (pos, vel, acc) at each grid time.
"""
from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import IntegrationError, ParameterError, StrokeError
from . import integrator
from .dynamics import Packed, closure_residual, constraints, energy, layout_of
from .kinematics import (coordinates_from_modes, deviation, driven_pose, tip_deflections)
from .layout import Layout
from .params import Manipulator
from .trajectory import check_trajectory, driving, reference_struct

MAX_STEPS_PER_INTERVAL = 200_000
MAX_SAMPLES = 1_000_000  # output times of one batch run held in memory (~0.6 GB for the 3-RPR)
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
    constraints(Packed(m, "prescribed"), x, np.array(drive, float), phi, jac)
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
    multipliers: np.ndarray  # lambda: 2n closure, then (prescribed mode only) force rho_d (N),
    #                          torque theta_d, phi_p (N m)
    residual: np.ndarray     # max |Gamma| (m)
    drive: np.ndarray        # (rho_d, theta_d, phi_p) prescribed, or of the reference (effort)
    stats: dict = field(default_factory=dict)
    effort: np.ndarray | None = None     # effort mode: applied (saturated) efforts, m.actuated
    saturated: np.ndarray | None = None  # effort mode: which of them hit their limit

    @property
    def layout(self) -> Layout:
        """Where every coordinate and constraint row of the run sits."""
        return layout_of(self.manipulator)

    @property
    def tip_deflection(self) -> np.ndarray:
        """w_i(l) per link (m)."""
        return tip_deflections(self.manipulator, self.x)

    @property
    def tip_rate(self) -> np.ndarray:
        """Rates of the link tip deflections w_i(l), m/s."""
        return tip_deflections(self.manipulator, self.xd)

    @property
    def pose(self) -> np.ndarray:
        """(x_p, y_p, phi_p) actual."""
        return self.x[:, self.layout.platform]

    @property
    def reference(self) -> np.ndarray:
        """Desired pose: rigid forward kinematics of the driven chain's prescribed coordinates
        (equal to the Eq 22 reference for the built-in drive)."""
        return driven_pose(self.manipulator, self.drive)

    @property
    def deviation(self) -> np.ndarray:
        """|P_actual - P_desired| (m), time-synchronous."""
        return deviation(self.pose, self.reference)

    @property
    def actuator(self) -> np.ndarray:
        """Prescribed: force on rho_d (N), torque on theta_d (N m), torque holding phi_p
        (N m). Effort mode: the applied efforts of m.actuated."""
        return (self.effort if self.effort is not None
                else self.multipliers[:, self.layout.driving_rows])

    def energy(self) -> np.ndarray:
        """Energy T + V (Eqs 14, 15), J, at every output time."""
        p = Packed(self.manipulator)
        return np.array([energy(p, np.concatenate([a, b])) for a, b in zip(self.x, self.xd)])

    def window(self, t_end: float) -> "Result":
        """The run up to t_end (its first rows: same grid, same start)."""
        keep = self.t <= t_end + 1e-12
        cut = lambda a: None if a is None else a[keep]
        return Result(self.manipulator, self.t[keep], self.x[keep], self.xd[keep],
                      self.multipliers[keep], self.residual[keep], self.drive[keep], self.stats,
                      cut(self.effort), cut(self.saturated))


def concatenate(rows: list[Result]) -> Result:
    """One Result from consecutive ones (e.g. the rows of a stepped run)."""
    cat = lambda name: (None if getattr(rows[0], name) is None
                        else np.concatenate([getattr(r, name) for r in rows]))
    return Result(rows[0].manipulator, cat("t"), cat("x"), cat("xd"), cat("multipliers"),
                  cat("residual"), cat("drive"), rows[-1].stats, cat("effort"),
                  cat("saturated"))


class Simulation:
    """Stepping API: advance the DAE interval by interval (reproducible, no wall time).

    drive0 / each advance's drive are (pos, vel, acc) of (rho_d, theta_d, phi_p); omitted,
    they come from the manipulator's built-in reference (in effort mode with
    actuation.initial_state = rest: its pose, zero rates). In effort mode (m.effort_mode)
    drive0 only places the initial state (as in prescribed mode) and each advance takes the
    efforts of m.actuated, held over the interval (zero-order hold), saturated to
    actuation.limits; the kernel's drive rows then carry the efforts (at most 3)."""

    def __init__(self, m: Manipulator, *, eta0=None, eta_dot0=None,
                 drive0: DriveSample | None = None, t0: float = 0.0):
        self.m = m
        self.packed = Packed(m)
        method, rtol, atol = m.solver.settings(m.model.damping_ratio)
        self.options = integrator.options(rtol, atol, m.solver.max_constraint_residual,
                                          MAX_STEPS_PER_INTERVAL, method)
        # the method's memory between calls, shared by advance and run_grid
        self.memory = integrator.new_memory(self.packed, self.options)
        self.t = float(t0)
        start = np.array(drive0 if drive0 is not None else self._builtin(self.t), float)
        if drive0 is None and m.effort_mode and m.actuation.initial_state == "rest":
            start[1:] = 0.0  # the start pose, zero rates (params.Actuation.initial_state)
        self.y = consistent_state(m, start, eta0, eta_dot0)
        self.drive = np.zeros((3, 3)) if m.effort_mode else start
        if m.effort_mode:
            count = len(m.actuated)
            if count > 3:
                raise ParameterError(f"actuation.joints: {count} joints, at most 3 (the "
                                     f"platform's degrees of freedom) can be actuated")
            self.limits = (np.array(m.actuation.limits) if m.actuation.limits
                           else np.full(count, np.inf))
        self.h = 1e-5
        self.stats = dict.fromkeys(integrator.STATS, 0)  # summed over every kernel call
        # the last kernel call's own counters and CPU time (s, its thread's): one advance,
        # one call, so the cost of a control sample (what the simulator can put on
        # /diagnostics)
        self.last_call = {**self.stats, "cpu_s": 0.0}
        self.multipliers = np.empty(self.packed.layout.constraints)
        integrator.state_derivative(self.packed, self.y, self.t, self.drive, self.multipliers)
        self.stepper = integrator.Grid(self.packed, self.options, 2,
                                       self.memory)  # the stepping API's
        self._reference = reference_struct(m)  # advance's built-in drive, computed in C
        self._reference_address = ctypes.addressof(self._reference)

    def _builtin(self, t: float) -> DriveSample:
        pos, vel, acc = driving(self.m, t)
        return pos, vel, acc

    def current(self) -> Result:
        """The current state (at self.t) as a one-row Result, like `advance` returns."""
        half = len(self.y) // 2
        residual = closure_residual(self.packed, self.y, self.drive)
        effort = self._effort_rows(self.drive[0][:len(self.m.actuated)][None]) \
            if self.m.effort_mode else {}
        return Result(self.m, np.array([self.t]), self.y[None, :half].copy(),
                      self.y[None, half:].copy(), self.multipliers[None].copy(),
                      np.array([residual]), self._reference_drive(self.t), self.stats, **effort)

    def _reference_drive(self, t) -> np.ndarray:
        """Rows of the drive in the Result: prescribed, or the reference's (effort mode)."""
        return self.drive[0][None].copy() if not self.m.effort_mode else \
            np.atleast_2d(driving(self.m, t)[0])

    def _effort_rows(self, u, saturated=None) -> dict:
        return {"effort": u.copy(),
                "saturated": np.zeros(u.shape, bool) if saturated is None else saturated}

    def saturate(self, effort) -> tuple[np.ndarray, np.ndarray]:
        """(applied, saturated) of a requested effort vector (order m.actuated); a wrong
        length or a non-finite value is a ParameterError naming it, before any integration."""
        u = np.asarray(effort, float).ravel()
        names = self.m.actuated
        if u.shape != (len(names),):
            raise ParameterError(f"effort: expected {len(names)} efforts ({', '.join(names)}), "
                                 f"got {u.size}")
        bad = np.flatnonzero(~np.isfinite(u))
        if bad.size:
            raise ParameterError(f"effort {names[bad[0]]} = {u[bad[0]]}: must be finite")
        applied = np.clip(u, -self.limits, self.limits)
        return applied, applied != u

    def advance(self, t_next: float, drive: DriveSample | None = None,
                effort=None) -> Result:
        """Integrate to t_next; returns a one-row Result at t_next. Effort mode: `effort`
        (order m.actuated, N / N m) is held over [t, t_next].

        The simulator node's per-millisecond call: one kernel call on buffers made once
        (the built-in drive is computed inside it), then copies of the new row."""
        st, extra = self.stepper, {}
        if self.m.effort_mode:
            if effort is None:
                raise ParameterError("effort mode: advance needs the efforts of "
                                     + ", ".join(self.m.actuated))
            u, sat = self.saturate(effort)
            drive = np.zeros((3, 3))
            drive[0, :len(u)] = u
            extra = self._effort_rows(u[None], sat[None])
            self.drive = drive  # held: the same rows at both ends
        st.y[:] = self.y
        st.t[0], st.t[1] = self.t, t_next
        st.drives[0] = self.drive
        if drive is None and self.m.trajectory.stop_time is not None:
            drive = np.array(self._builtin(t_next))  # the kernel's own drive knows no stop
        if drive is None:
            st.io.reference = self._reference_address
        else:
            st.io.reference = None
            st.drives[1] = drive
        self._finish(*self._timed(st), st, st.y.copy())
        self.drive = st.drives[1].copy()
        row, half = st.out_y[1:].copy(), len(self.y) // 2  # the Result's own copy
        return Result(self.m, st.t[1:].copy(), row[:, :half], row[:, half:],
                      st.out_lam[1:].copy(), st.out_res[1:].copy(), self._reference_drive(self.t),
                      self.stats, **extra)

    def run_efforts(self, t: np.ndarray, u, du, ddu) -> Result:
        """Effort mode, batch over a grid whose first time is the current time: efforts u
        (K, a) with their rates du and second derivatives ddu at the grid times, each
        interval's effort the quintic matching them at both ends (C2; ZOH is `advance`).
        Samples beyond a limit are clipped (their rates then zero)."""
        u, du, ddu = (np.array(a, float).reshape(len(t), -1) for a in (u, du, ddu))
        applied = np.empty_like(u)
        sat = np.empty(u.shape, bool)
        for k in range(len(t)):
            applied[k], sat[k] = self.saturate(u[k])
        for a in (du, ddu):
            if not np.all(np.isfinite(a)):
                raise ParameterError("effort rates: must be finite")
            a[sat] = 0.0
        rows = np.zeros((len(t), 3, 3))
        count = u.shape[1]
        rows[:, 0, :count], rows[:, 1, :count], rows[:, 2, :count] = applied, du, ddu
        self.drive = rows[0]
        res = self.run_grid(t, rows[:, 0], rows[:, 1], rows[:, 2])
        res.drive, res.effort, res.saturated = driving(self.m, t)[0], applied, sat
        return res

    def run_grid(self, t: np.ndarray, pos, vel, acc) -> Result:
        """Batch over a grid whose first time is the current time (same kernel, one call)."""
        y0, lam0 = self.y.copy(), self.multipliers.copy()
        drives = np.ascontiguousarray(np.stack([pos, vel, acc], 1), dtype=float)
        drives[0] = self.drive
        grid = integrator.Grid(self.packed, self.options, len(t), self.memory)
        grid.t[:], grid.drives[:], grid.y[:] = t, drives, self.y
        self._finish(*self._timed(grid), grid, grid.y)
        half = len(y0) // 2
        ys, yds, lams, res = grid.out_y[:, :half], grid.out_y[:, half:], grid.out_lam, grid.out_res
        ys[0], yds[0], lams[0], res[0] = y0[:half], y0[half:], lam0, 0.0
        self.drive = drives[-1]
        return Result(self.m, t, ys, yds, lams, res, drives[:, 0], self.stats)

    def _timed(self, grid: integrator.Grid) -> tuple[int, float]:
        """(status, CPU time s) of the kernel call grid.run from the current step size."""
        c0 = time.thread_time()
        status = grid.run(self.h)
        return status, time.thread_time() - c0

    def _finish(self, status, cpu: float, grid: integrator.Grid, y) -> None:
        """Book a kernel call: statistics, failure -> IntegrationError, else y (never a
        buffer reused by the next call) is the new state."""
        io = grid.io
        stats, counts, last = self.stats, io.stats, self.last_call
        for name, i in integrator.STATS.items():
            stats[name] += counts[i]
            last[name] = counts[i]
        last["cpu_s"] = cpu
        if status != integrator.OK:
            k = io.k
            t, y = float(grid.t[k]), grid.out_y[k + 1]
            message = self._failure(status, t, y, io.stroke_chain, grid.out_res[k + 1])
            if status == integrator.STROKE:
                i = int(io.stroke_chain)
                raise StrokeError(message, i + 1, t, float(y[i]),
                                  0.0 if y[i] < 0 else self.m.link.length)
            raise IntegrationError(message)
        self.y, self.h, self.t = y, io.h, float(grid.t[-1])
        self.multipliers = grid.out_lam[-1].copy()

    def _failure(self, status, t, y, stroke_chain, residual) -> str:
        text = integrator.STATUS_TEXT[status]
        if status == integrator.STROKE:
            i = int(stroke_chain)
            rho = y[i]
            limit = "0 m" if rho < 0 else f"l = {self.m.link.length:g} m"
            hint = ""
            if self.m.effort_mode and self.m.model.damping_ratio == 0.0:
                hint = ("; a closed loop on undamped links is unstable at a control rate below "
                        "their modes (docs/model.md, 'Closed loop'): damp them "
                        "(model.damping_ratio=0.01) or raise the rate")
            return (f"integration stopped after t = {t:.6g} s: chain {i + 1} left its stroke, "
                    f"rho_{i + 1} = {rho:.6g} m beyond the limit {limit}{hint}")
        if status == integrator.DRIFT:
            return (f"integration stopped after t = {t:.6g} s: closure residual {residual:.3g} m "
                    f"exceeds solver.max_constraint_residual = "
                    f"{self.m.solver.max_constraint_residual:g} m")
        return f"integration failed after t = {t:.6g} s: {text}"

    def energy(self) -> float:
        """Energy T + V (Eqs 14, 15), J, of the current state."""
        return float(energy(self.packed, self.y))


def check_samples(duration: float, rate: float) -> float:
    """duration * rate output samples, refused above MAX_SAMPLES (O(1), before allocating)."""
    if not (math.isfinite(rate) and rate > 0):
        raise IntegrationError(f"rate = {rate} Hz must be a finite number > 0")
    samples = duration * rate  # checked as a float, before anything is allocated
    if samples > MAX_SAMPLES:
        raise IntegrationError(f"duration {duration:g} s at {rate:g} Hz is {samples:.3g} output "
                               f"samples, above the limit of {MAX_SAMPLES:g} held in memory "
                               f"(shorten the duration or lower the rate)")
    return samples


def time_grid(duration: float, rate: float) -> np.ndarray:
    """t_k = k / rate for k = 0..round(duration * rate) (exact multiples, as the node uses)."""
    count = int(round(check_samples(duration, rate)))
    if count < 1:
        raise IntegrationError(f"duration {duration:g} s holds no sample at {rate:g} Hz")
    return np.arange(count + 1) / rate


def simulate(m: Manipulator, duration: float, rate: float = 10_000.0, *, eta0=None,
             eta_dot0=None, check_workspace: bool = True) -> Result:
    """Batch run of the built-in reference from t = 0, sampled at t_k = k / rate."""
    if m.effort_mode:
        raise ParameterError("actuation.mode = effort: the efforts come from a controller "
                             "(rpr-flex simulate --controller pd) or Simulation.advance")
    if not math.isfinite(duration) or duration <= 0:
        raise IntegrationError(f"duration = {duration} s must be > 0")
    if check_workspace:
        check_trajectory(m, duration)
    t = time_grid(duration, rate)
    pos, vel, acc = driving(m, t)
    sim = Simulation(m, eta0=eta0, eta_dot0=eta_dot0)
    return sim.run_grid(t, pos, vel, acc)
