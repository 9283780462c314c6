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
from dataclasses import dataclass

import numpy as np

from . import _clib as C
from .params import Manipulator

# called on every interval of the stepping API: arrays checked here, passed as addresses
_P, _D, _L = C.VOIDP, C.DBL, C.LONG
_circle_c = C.declare("rpr_circle", None, _P, _L, _D, _D, _D, _D, _D, _P)
_chain_ik_c = C.declare("rpr_chain_ik", None, _P, _L, _D, _D, _D, _D, _D, _P)
_drive_eval = C.declare("rpr_drive_eval", None, C.F64, _D, C.F64W)
_hermite = C.declare("rpr_hermite", None, _D, C.F64, C.F64, C.F64W)


@dataclass(frozen=True)
class PoseDerivatives:
    """Platform pose and its rates: arrays of shape (..., 3) = (x_p, y_p, phi_p)."""
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


def _circle(t, cx, cy, radius, omega, phi, out):
    """out[k] = (pos, vel, acc) rows of P = c + R (cos wt, sin wt), phi_p constant."""
    t = C.arg_in(t, "t")
    if t.ndim != 1:
        raise ValueError(f"t: expected a vector, got shape {t.shape}")
    out = C.arg_out(out, "out", shape=(t.shape[0], 3, 3))
    _circle_c(C.addr(t), t.shape[0], float(cx), float(cy), float(radius), float(omega),
              float(phi), C.addr(out))


def _chain_ik(pose, ax, ay, phi_i, r_pc, length, out):
    """Rigid IK of one chain for poses (K, 3 rows pos/vel/acc, 3): out[k] rows = (rho, theta)
    and their first and second derivatives. C_i = P + r_PC e(phi_i + phi_p),
    D = C_i - A_i = (rho + l) e(theta)."""
    pose = C.arg_in(pose, "pose")
    if pose.ndim != 3 or pose.shape[1:] != (3, 3):
        raise ValueError(f"pose: expected shape (K, 3, 3), got {pose.shape}")
    out = C.arg_out(out, "out", shape=(pose.shape[0], 3, 2))
    _chain_ik_c(C.addr(pose), pose.shape[0], float(ax), float(ay), float(phi_i), float(r_pc),
                float(length), C.addr(out))


def _pose_rows(pose: PoseDerivatives) -> np.ndarray:
    """(K, 3, 3) rows pos/vel/acc from PoseDerivatives of any leading shape."""
    return np.ascontiguousarray(np.stack([np.reshape(pose.pos, (-1, 3)),
                                          np.reshape(pose.vel, (-1, 3)),
                                          np.reshape(pose.acc, (-1, 3))], 1), dtype=float)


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


def _reference_rows(m: Manipulator, t: np.ndarray) -> np.ndarray:
    out = np.empty((t.size, 3, 3))
    _circle(np.ascontiguousarray(t, dtype=float).ravel(), *_circle_of(m), out)
    return out


def reference(m: Manipulator, t) -> PoseDerivatives:
    """Eq (22): P = c + R (cos wt, sin wt), phi_p constant; t scalar or array (s)."""
    t = np.asarray(t, float)
    rows = _reference_rows(m, t)
    shape = t.shape + (3,)
    return PoseDerivatives(rows[:, 0].reshape(shape), rows[:, 1].reshape(shape),
                           rows[:, 2].reshape(shape))


def _ik_rows(m: Manipulator, chain: int, rows: np.ndarray) -> np.ndarray:
    ch = m.chains[chain]
    out = np.empty((rows.shape[0], 3, 2))
    _chain_ik(rows, ch.base_joint[0], ch.base_joint[1], ch.attachment_angle,
              m.platform.attachment_radius, m.link.length, out)
    return out


def chain_ik(m: Manipulator, chain: int, pose: PoseDerivatives):
    """Rigid IK of one chain (0-based) with rates: (rho, theta) and their 1st/2nd derivatives,
    each array of the pose's leading shape."""
    shape = np.shape(pose.pos)[:-1]
    out = _ik_rows(m, chain, _pose_rows(pose))
    return tuple((out[:, d, 0].reshape(shape), out[:, d, 1].reshape(shape)) for d in range(3))


def driving(m: Manipulator, t):
    """Driving coordinates (rho_d, theta_d, phi_p) of the driven chain at t: pos, vel, acc,
    each of shape t.shape + (3,). This is what /rpr/actuator_command carries."""
    t = np.asarray(t, float)
    rows = _reference_rows(m, t)
    ik = _ik_rows(m, m.driven_chain - 1, rows)
    out = np.concatenate([ik, rows[:, :, 2:3]], axis=2)  # (K, 3, 3): rho, theta, phi_p
    shape = t.shape + (3,)
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def drive_eval(dc, tau, out):
    """Quintic drive polynomial rows dc (3, 6) in tau: out[0]=pos, out[1]=vel, out[2]=acc."""
    _drive_eval(C.arg_in(dc, "dc", shape=(3, 6)), float(tau), C.arg_out(out, "out", shape=(3, 3)))


def hermite(h, start, end, dc):
    """Quintic per drive coordinate on [0, h] matching pos, vel, acc (rows of start and end,
    each (3, 3)) at both ends, so the moving constraints are C2 across intervals: dc (3, 6)
    of ascending powers of tau."""
    _hermite(float(h), C.arg_in(start, "start", shape=(3, 3)), C.arg_in(end, "end", shape=(3, 3)),
             C.arg_out(dc, "dc", shape=(3, 6)))
