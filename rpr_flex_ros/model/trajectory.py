"""Desired platform motion (Eq 22) and the moving constraints it induces (Eqs 23-25).

The reference is the platform pose (x_p, y_p, phi_p) with its first two time derivatives;
the driving coordinates (rho_d, theta_d, phi_p) of the driven chain follow from rigid inverse
kinematics of that chain, with their derivatives in closed form. Between drive samples the
kernel interpolates by a quintic Hermite polynomial per interval (`hermite`, `drive_eval`).
The loops are compiled C (kernel/trajectory.c), so a scalar call (the stepping API, every
millisecond) costs microseconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import schema
from . import _clib as C
from .kinematics import PoseDerivatives, check_poses, ik_rows
from .params import Manipulator, Trajectory

# called on every interval of the stepping API: arrays checked here, passed as addresses
_P, _D, _L = C.VOIDP, C.DBL, C.LONG
_circle_c = C.declare("rpr_circle", None, _P, _L, _D, _D, _D, _D, _D, _P)
_drive_eval = C.declare("rpr_drive_eval", None, C.F64, _D, C.F64W)
_hermite = C.declare("rpr_hermite", None, _D, C.F64, C.F64, C.F64W)


def _circle(t, cx, cy, radius, omega, phi, out):
    """out[k] = (pos, vel, acc) rows of P = c + R (cos wt, sin wt), phi_p constant."""
    t = C.arg_in(t, "t")
    if t.ndim != 1:
        raise ValueError(f"t: expected a vector, got shape {t.shape}")
    out = C.arg_out(out, "out", shape=(t.shape[0], 3, 3))
    _circle_c(C.addr(t), t.shape[0], float(cx), float(cy), float(radius), float(omega),
              float(phi), C.addr(out))


def _circle_of(m: Manipulator) -> tuple:
    """(cx, cy, R, omega, phi_p) of the reference circle."""
    tr = m.trajectory
    return (*tr.centre_xy, tr.radius, 2.0 * math.pi * tr.frequency, tr.orientation)


def reference_struct(m: Manipulator) -> C.Reference:
    """The reference for the kernel, which then computes the drive itself (the stepping
    API's built-in drive: the same C functions as `driving`, so the same numbers)."""
    cx, cy, radius, omega, phi = _circle_of(m)
    return C.Reference(centre=(C.DBL * 2)(cx, cy), radius=radius, omega=omega,
                       orientation=phi)


def _reference_rows(m: Manipulator, t) -> np.ndarray:
    t = np.ascontiguousarray(t, dtype=float).ravel()
    out = np.empty((t.size, 3, 3))
    _circle(t, *_circle_of(m), out)
    stop = stop_change(m)
    if stop is not None:
        later = t >= stop.start
        if later.any():
            out[later] = stop.rows(t[later])
    return out


def stop_change(m: Manipulator) -> "Change | None":
    """The stop-and-hold of trajectory.stop_time as a blend to the same circle at f = 0:
    the angular rate falls from 2 pi f to 0 along the smoothstep over stop_duration, so
    position, velocity and acceleration stay continuous (C2) and the platform then rests
    where the phase ended (on the circle: the stop adds no pose outside it). None: never."""
    tr = m.trajectory
    if tr.stop_time is None:
        return None
    return Change(tr.stop_time, tr.stop_duration, tr, replace(tr, frequency=0.0),
                  2.0 * math.pi * tr.frequency * tr.stop_time)


def reference(m: Manipulator, t) -> PoseDerivatives:
    """Eq (22): P = c + R (cos wt, sin wt), phi_p constant; t scalar or array (s); with
    trajectory.stop_time, the stop-and-hold from then on (stop_change)."""
    t = np.asarray(t, float)
    rows = _reference_rows(m, t)
    shape = t.shape + (3,)
    return PoseDerivatives(rows[:, 0].reshape(shape), rows[:, 1].reshape(shape),
                           rows[:, 2].reshape(shape))


def driving(m: Manipulator, t):
    """Driving coordinates (rho_d, theta_d, phi_p) of the driven chain at t: pos, vel, acc,
    each of shape t.shape + (3,). This is what /rpr/actuator_command carries."""
    t = np.asarray(t, float)
    return _driving_rows(m, _reference_rows(m, t), t.shape)


def _driving_rows(m: Manipulator, rows: np.ndarray, shape: tuple) -> tuple:
    ik = ik_rows(m, m.driven_chain - 1, rows)
    out = np.concatenate([ik, rows[:, :, 2:3]], axis=2)  # (K, 3, 3): rho, theta, phi_p
    shape = shape + (3,)
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def check_trajectory(m: Manipulator, duration: float, samples_per_period: int = 720) -> None:
    """Raise WorkspaceError naming the chain and the first time a rigid stroke leaves [0, l]."""
    f = m.trajectory.frequency
    span = duration if f == 0 else min(duration, 1.0 / f)
    count = max(2, int(math.ceil(samples_per_period * (span * f if f else 1.0))) + 1)
    t = np.linspace(0.0, span, count)
    stop = m.trajectory.stop_time
    if stop is not None and stop < duration:  # the deceleration and the held pose too
        t = np.concatenate([t[t < stop], np.linspace(stop, min(duration, stop
                                                                + m.trajectory.stop_duration),
                                                      samples_per_period + 1)])
    check_poses(m, t, reference(m, t).pos)


def drive_eval(dc, tau, out):
    """Quintic drive polynomial rows dc (3, 6) in tau: out[0]=pos, out[1]=vel, out[2]=acc."""
    _drive_eval(C.arg_in(dc, "dc", shape=(3, 6)), float(tau), C.arg_out(out, "out", shape=(3, 3)))


def hermite(h, start, end, dc):
    """Quintic per drive coordinate on [0, h] matching pos, vel, acc (rows of start and end,
    each (3, 3)) at both ends, so the moving constraints are C2 across intervals: dc (3, 6)
    of ascending powers of tau."""
    _hermite(float(h), C.arg_in(start, "start", shape=(3, 3)), C.arg_in(end, "end", shape=(3, 3)),
             C.arg_out(dc, "dc", shape=(3, 6)))


# ---------------------------------------------------------------- live changes (C2 blends)

def smoothstep(tau):
    """Quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (clipped outside) with its
    first two derivatives and its integral from 0: s, s', s'' vanish at both ends except
    s(1) = 1, so a blend weighted by s joins position, velocity and acceleration."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    integral = tau ** 4 * (2.5 - 3.0 * tau + tau ** 2)
    return s, ds, dds, integral


@dataclass(frozen=True)
class Change:
    """From start on, the circle blends from `old` to `new` over blend_time (s): radius,
    centre and orientation along smoothstep s, the angular rate omega too, and the phase
    theta is the integral of omega from theta0 = theta(start) (no phase jump when the
    frequency changes). After the blend the new circle runs on at its own omega."""
    start: float
    blend_time: float
    old: Trajectory
    new: Trajectory
    theta0: float

    def phase_end(self) -> float:
        """theta at start + blend_time."""
        w0, w1 = (2.0 * math.pi * tr.frequency for tr in (self.old, self.new))
        return self.theta0 + self.blend_time * (w0 + 0.5 * (w1 - w0))  # int of s over [0,1]

    def rows(self, t: np.ndarray) -> np.ndarray:
        """(K, 3, 3) rows pos/vel/acc of (x_p, y_p, phi_p) at times t >= start."""
        T = self.blend_time
        s, ds, dds, integral = smoothstep((t - self.start) / T)
        late = t > self.start + T
        (ax, ay), (bx, by) = self.old.centre_xy, self.new.centre_xy
        a, b = self.old, self.new
        w0, w1 = 2.0 * math.pi * a.frequency, 2.0 * math.pi * b.frequency
        # each blended quantity q = q0 + s dq: value, rate ds/T dq, acceleration dds/T^2 dq
        def blend(q0, q1):
            dq = q1 - q0
            return q0 + s * dq, ds / T * dq, dds / T ** 2 * dq
        cx, cy, radius, phi = (blend(ax, bx), blend(ay, by), blend(a.radius, b.radius),
                               blend(a.orientation, b.orientation))
        w, dw, _ = blend(w0, w1)
        theta = np.where(late, self.phase_end() + w1 * (t - self.start - T),
                         self.theta0 + T * (w0 * np.clip((t - self.start) / T, 0, 1)
                                            + (w1 - w0) * integral))
        c, sn = np.cos(theta), np.sin(theta)
        e, e_perp = np.stack([c, sn], -1), np.stack([-sn, c], -1)
        R, dR, ddR = (q[:, None] for q in radius)
        W, dW = w[:, None], dw[:, None]
        out = np.empty((t.size, 3, 3))
        out[:, 0, :2] = np.stack([cx[0], cy[0]], -1) + R * e
        out[:, 1, :2] = np.stack([cx[1], cy[1]], -1) + dR * e + R * W * e_perp
        out[:, 2, :2] = (np.stack([cx[2], cy[2]], -1) + (ddR - R * W ** 2) * e
                         + (2.0 * dR * W + R * dW) * e_perp)
        out[:, :, 2] = np.stack(phi, -1)
        return out


MAX_CHECKED_REVOLUTIONS = 2000  # 1.4M samples, about 1.5 s of CPU: what a live change may ask
CHECK_CHUNK = 50_000  # samples of a reachability check evaluated at once (~30 MB)

class Plan:
    """The reference over time with live changes: Eq (22) of the manipulator until the
    first change, then each Change from its start. Immutable: `changed` returns a new plan
    that equals this one before the change's start, so a preview already sent stays valid."""

    def __init__(self, m: Manipulator, changes: tuple[Change, ...] = ()) -> None:
        self.m = m
        self.changes = changes
        self._starts = np.array([c.start for c in changes])  # increasing: see changed

    @property
    def trajectory(self) -> Trajectory:
        """The circle the plan ends on."""
        return self.changes[-1].new if self.changes else self.m.trajectory

    @property
    def settled(self) -> float:
        """Time (s) from which the last change's blend is over (0 without changes)."""
        return self.changes[-1].start + self.changes[-1].blend_time if self.changes else 0.0

    def changed(self, start: float, blend_time: float, **fields) -> "Plan":
        """The plan with a blend from the current circle to one with `fields` replaced
        (radius, frequency, orientation, centre), starting at start (s; not before the end
        of a blend still in progress). ValueError for a non-positive blend_time,
        ParameterError for a field a manipulator file could not hold (NaN, out of range)."""
        if not blend_time > 0:
            raise ValueError(f"blend_time = {blend_time} s must be > 0")
        if self.m.trajectory.stop_time is not None:
            raise ValueError(f"trajectory.stop_time = {self.m.trajectory.stop_time:g} s is "
                             f"set: the stopping reference takes no live change")
        start = max(start, self.settled)
        theta0 = self._phase(start)
        change = Change(start, blend_time, self.trajectory,
                        schema.replace(self.trajectory, "trajectory", **fields),
                        theta0)
        return Plan(self.m, self.changes + (change,))

    def _phase(self, t: float) -> float:
        """Circle angle theta at t >= settled."""
        if not self.changes:
            return 2.0 * math.pi * self.m.trajectory.frequency * t
        last = self.changes[-1]
        return last.phase_end() + 2.0 * math.pi * last.new.frequency * (t - self.settled)

    def rows(self, t) -> np.ndarray:
        """(K, 3, 3) rows pos/vel/acc of the platform pose at the times t (s). Each time
        takes the last change started by then (starts never decrease), found by bisection:
        the cost grows with the changes in force over t, not with every past change."""
        t = np.ascontiguousarray(t, dtype=float).ravel()
        out = _reference_rows(self.m, t)  # Eq 22, bit for bit the unchanged reference
        if not self.changes:
            return out
        which = np.searchsorted(self._starts, t, side="right") - 1  # -1: before the first change
        for k in np.unique(which[which >= 0]):
            mine = which == k
            out[mine] = self.changes[k].rows(t[mine])
        return out

    def reference(self, t) -> PoseDerivatives:
        """Like reference(m, t), along the plan."""
        t = np.asarray(t, float)
        rows, shape = self.rows(t), t.shape + (3,)
        return PoseDerivatives(rows[:, 0].reshape(shape), rows[:, 1].reshape(shape),
                               rows[:, 2].reshape(shape))

    def driving(self, t):
        """Like driving(m, t), along the plan."""
        t = np.asarray(t, float)
        return _driving_rows(self.m, self.rows(t), t.shape)

    def check_reachable(self, samples_per_period: int = 720) -> None:
        """WorkspaceError unless the last change's blend and one revolution of the circle
        after it (the start pose when f = 0) keep every chain in its stroke; ValueError
        when that span is more than MAX_CHECKED_REVOLUTIONS, before any work (time
        bounded), and evaluated CHECK_CHUNK samples at a time (memory bounded)."""
        start = self.changes[-1].start if self.changes else 0.0
        f = self.trajectory.frequency
        end = self.settled + (1.0 / f if f > 0 else 0.0)
        fastest = max([f] + [c.old.frequency for c in self.changes[-1:]])
        revolutions = max((end - start) * fastest, 1.0)
        if revolutions > MAX_CHECKED_REVOLUTIONS:
            raise ValueError(f"the blend and one revolution after it are {revolutions:.4g} "
                             f"revolutions at {fastest:g} Hz, more than the "
                             f"{MAX_CHECKED_REVOLUTIONS} a reachability check takes: a "
                             "shorter blend_time or a smaller frequency")
        count = max(2, math.ceil(samples_per_period * revolutions) + 1)
        t = np.linspace(start, end, count)
        for first in range(0, count, CHECK_CHUNK):  # memory bounded by the chunk
            chunk = t[first:first + CHECK_CHUNK]
            with np.errstate(over="ignore", invalid="ignore"):  # an overflow fails the check
                check_poses(self.m, chunk, self.reference(chunk).pos)
