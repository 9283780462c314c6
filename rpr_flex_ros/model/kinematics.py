"""Closure (Eqs 17-19), rigid inverse kinematics and the workspace (Eqs 1-5 and sampling).

Coordinate vector X: layout.Layout. The platform from the driven chain (platform_position) and
each chain's rigid inverse kinematics (chain_ik, the kernel's rpr_chain_ik) are defined here
once; model.trajectory builds the drive on them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, WorkspaceError
from . import _clib as C
from .layout import Layout
from .modes import modal_integrals, psi
from .params import Manipulator

_P, _D, _L = C.VOIDP, C.DBL, C.LONG
_chain_ik_c = C.declare("rpr_chain_ik", None, _P, _L, _D, _D, _D, _D, _D, _P)


def tip_deflections(m: Manipulator, x: np.ndarray) -> np.ndarray:
    """w_i(l) = sum_j eta_ij psi_j(1) for every link; x of shape (..., size)."""
    eta = x[..., Layout(m.n, m.r).flexible]  # the eta_ij, link by link, at the end of X
    return eta.reshape(*eta.shape[:-1], m.n, m.r) @ modal_integrals(m.r).tip


def deviation(pose: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|P_actual - P_desired| (m) of platform poses (..., 3) against the reference at the same
    times: the paper's tracking error, of a solver Result and of a recorded bag alike."""
    return np.hypot(*np.moveaxis(pose[..., :2] - reference[..., :2], -1, 0))


def platform_position(m: Manipulator, rho, theta, phi_p, w=0.0) -> tuple:
    """(x_p, y_p) (m) of the platform centre from the driven chain d's joints and its link's
    tip deflection w_d(l) (w = 0: rigid links), closure Eqs (18)-(19):
    P = A_d + (rho_d + l) e(theta_d) + w_d n(theta_d) - r_PC e(phi_d + phi_p), e(a) =
    (cos a, sin a), n(a) = (-sin a, cos a). Scalars or arrays of one shape."""
    ch = m.chains[m.driven_chain - 1]
    reach, r, ang = rho + m.link.length, m.platform.attachment_radius, ch.attachment_angle + phi_p
    c, s = np.cos(theta), np.sin(theta)
    return (ch.base_joint[0] + reach * c - w * s - r * np.cos(ang),
            ch.base_joint[1] + reach * s + w * c - r * np.sin(ang))


@dataclass(frozen=True)
class PoseDerivatives:
    """Platform pose and its rates: arrays of shape (..., 3) = (x_p, y_p, phi_p)."""
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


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


def ik_rows(m: Manipulator, chain: int, rows: np.ndarray) -> np.ndarray:
    """Rigid IK of one chain (0-based) for pose rows (K, 3 pos/vel/acc, 3): (K, 3, 2) rows of
    (rho, theta) and their first and second derivatives (the kernel's rpr_chain_ik)."""
    ch = m.chains[chain]
    out = np.empty((rows.shape[0], 3, 2))
    _chain_ik(rows, ch.base_joint[0], ch.base_joint[1], ch.attachment_angle,
              m.platform.attachment_radius, m.link.length, out)
    return out


def chain_ik(m: Manipulator, chain: int, pose: PoseDerivatives):
    """Rigid IK of one chain (0-based) with rates: (rho, theta) and their 1st/2nd derivatives,
    each array of the pose's leading shape."""
    shape = np.shape(pose.pos)[:-1]
    out = ik_rows(m, chain, _pose_rows(pose))
    return tuple((out[:, d, 0].reshape(shape), out[:, d, 1].reshape(shape)) for d in range(3))


def driven_pose(m: Manipulator, drive: np.ndarray) -> np.ndarray:
    """Platform pose(s) (..., 3) of the driven chain's coordinates drive (..., 3) = (rho_d,
    theta_d, phi_p): its rigid forward kinematics, the desired pose of a prescribed drive
    (equal to the Eq 22 reference for the built-in one)."""
    rho, th, php = np.moveaxis(np.asarray(drive, float), -1, 0)
    return np.stack([*platform_position(m, rho, th, php), php], -1)


def rigid_ik(m: Manipulator, pose: np.ndarray):
    """(rho_i, theta_i) of every chain for platform pose(s) (..., 3), rigid links."""
    zero = np.zeros_like(pose)
    res = [chain_ik(m, i, PoseDerivatives(pose, zero, zero))[0] for i in range(m.n)]
    return np.stack([r for r, _ in res], -1), np.stack([t for _, t in res], -1)


def coordinates_from_modes(m: Manipulator, drive_pos, eta: np.ndarray) -> np.ndarray:
    """X as an explicit function of the driving coordinates (rho_d, theta_d, phi_p) and the
    modal coordinates eta (n, r): closure (18)-(19) solved in closed form, no iteration.

    P follows from the driven chain; each other chain i reaches C_i = P + r_PC e(phi_i+phi_p)
    with |C_i - A_i|^2 = (rho_i + l)^2 + w_i^2 and theta_i = atan2(C_i - A_i) - atan2(w_i,
    rho_i + l)."""
    lay, l, r_pc = Layout(m.n, m.r), m.link.length, m.platform.attachment_radius
    tip = modal_integrals(m.r).tip
    eta = np.asarray(eta, float).reshape(m.n, m.r)
    w = eta @ tip
    d = m.driven_chain - 1
    rho_d, th_d, php = (float(v) for v in drive_pos)
    p = np.array(platform_position(m, rho_d, th_d, php, w[d]))
    x = np.zeros(lay.size)
    x[lay.platform] = [p[0], p[1], php]
    for i, ch in enumerate(m.chains):
        x[lay.eta(i)] = eta[i]
        if i == d:
            x[lay.rho(i)], x[lay.theta(i)] = rho_d, th_d
            continue
        ang = ch.attachment_angle + php
        dv = p + r_pc * np.array([math.cos(ang), math.sin(ang)]) - np.asarray(ch.base_joint)
        length = math.sqrt(max(dv @ dv - w[i] ** 2, 0.0))
        x[lay.rho(i)] = length - l
        x[lay.theta(i)] = math.atan2(dv[1], dv[0]) - math.atan2(w[i], length)
    return x


def check_poses(m: Manipulator, t: np.ndarray, pos: np.ndarray) -> None:
    """Raise WorkspaceError naming the chain and the first time t[k] at which the rigid
    stroke of the platform poses pos (K, 3) leaves [0, l] (a non-finite stroke, from a pose
    that overflowed, leaves it too)."""
    rho, _ = rigid_ik(m, pos)
    lo, hi = 0.0, m.link.length
    for i in range(m.n):
        bad = np.flatnonzero(~((rho[:, i] >= lo) & (rho[:, i] <= hi)))
        if bad.size:
            k = bad[0]
            limit = "0 m" if rho[k, i] < lo else f"l = {hi:g} m"
            raise WorkspaceError(
                f"trajectory leaves the workspace: chain {i + 1} needs rho_{i + 1} = "
                f"{rho[k, i]:.6g} m at t = {t[k]:.6g} s, beyond the stroke limit {limit}")


# ---------------------------------------------------------------- workspace

MAX_GRID_CELLS = 4_000_000  # sampled workspace points (a 2000 x 2000 grid, ~0.5 GB of masks)

def geometric_radii(m: Manipulator) -> dict[str, float]:
    """Eqs (1)-(5): R1 = l + b/sqrt3, R2 = 2l + b/sqrt3, R3 = l - b/sqrt3 (m)."""
    l, r_pc = m.link.length, m.platform.attachment_radius
    return {"R1": l + r_pc, "R2": 2 * l + r_pc, "R3": l - r_pc}


def geometric_workspace(m: Manipulator, points: np.ndarray) -> np.ndarray:
    """The paper's procedure: P is reachable by chain i if R1 <= |P - A_i| <= R2 (with R3
    for the inner radius of the single-chain 1-RPR, whose platform turns freely about C_1)."""
    radii = geometric_radii(m)
    inner = radii["R3"] if m.n == 1 else radii["R1"]
    ok = np.ones(points.shape[:-1], bool)
    for ch in m.chains:
        d = np.linalg.norm(points - np.asarray(ch.base_joint), axis=-1)
        ok &= (d >= inner) & (d <= radii["R2"])
    return ok


def reachable(m: Manipulator, points: np.ndarray, orientation: float) -> np.ndarray:
    """Exact reachability of platform positions (..., 2) at a fixed orientation: every chain
    within 0 <= rho_i <= l (rigid links)."""
    pose = np.concatenate([points, np.full(points.shape[:-1] + (1,), orientation)], -1)
    rho, _ = rigid_ik(m, pose)
    return np.all((rho >= 0.0) & (rho <= m.link.length), axis=-1)


def workspace_grid(m: Manipulator, orientation: float, resolution: float = 0.002,
                   extent: float | None = None):
    """Sampled workspace on a square grid: (xs, ys, mask_exact, mask_geometric), m."""
    half = extent or (np.max(np.abs(np.array([c.base_joint for c in m.chains]))) +
                      2 * m.link.length + m.platform.attachment_radius)
    if not (math.isfinite(resolution) and resolution > 0):
        raise ParameterError(f"workspace resolution = {resolution} m must be a finite number > 0")
    cells = (2 * half / resolution + 1) ** 2
    if cells > MAX_GRID_CELLS:
        raise ParameterError(f"workspace resolution {resolution:g} m over +-{half:g} m is "
                             f"{cells:.3g} grid points, above the limit of {MAX_GRID_CELLS:g}")
    xs = np.arange(-half, half + resolution / 2, resolution)
    gx, gy = np.meshgrid(xs, xs)
    pts = np.stack([gx, gy], -1)
    return xs, xs, reachable(m, pts, orientation), geometric_workspace(m, pts)


def deformed_links(m: Manipulator, x: np.ndarray, samples: int = 21,
                   exaggeration: float = 1.0) -> np.ndarray:
    """Points of every deformed link B_iC_i in the base frame, shape (n, samples, 2) in m:
    A_i + (rho_i + xi l) e(theta_i) + E w_i(xi l) n(theta_i) for xi in [0, 1] (Eq 6; E the
    exaggeration a drawing shows the deflection with, 1 = true)."""
    lay, l = Layout(m.n, m.r), m.link.length
    xi = np.linspace(0.0, 1.0, samples)
    shapes = psi(modal_integrals(m.r).alpha, xi)  # (r, samples)
    out = np.empty((m.n, samples, 2))
    for i, ch in enumerate(m.chains):
        rho, th = x[lay.rho(i)], x[lay.theta(i)]
        w = exaggeration * (x[lay.eta(i)] @ shapes)
        along = rho + xi * l
        out[i, :, 0] = ch.base_joint[0] + along * math.cos(th) - w * math.sin(th)
        out[i, :, 1] = ch.base_joint[1] + along * math.sin(th) + w * math.cos(th)
    return out


def platform_corners(m: Manipulator, x: np.ndarray) -> np.ndarray:
    """C_1..C_3 of the (rigid, equilateral) platform at pose x, shape (3, 2) in m; the
    corners at phi_i = -pi/6, pi/2, 7pi/6 of the paper's platform frame."""
    lay = Layout(m.n, m.r)
    xp, yp, php = x[lay.platform]
    ang = php + np.array([-math.pi / 6, math.pi / 2, 7 * math.pi / 6])
    r = m.platform.attachment_radius
    return np.stack([xp + r * np.cos(ang), yp + r * np.sin(ang)], -1)
