"""Desired platform motion (Eq 22) and the moving constraints it induces (Eqs 23-25).

The reference is the platform pose (x_p, y_p, phi_p) with its first two time derivatives;
the driving coordinates (rho_d, theta_d, phi_p) of the driven chain follow from rigid inverse
kinematics of that chain, with their derivatives in closed form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Manipulator


@dataclass(frozen=True)
class PoseDerivatives:
    """Platform pose and its rates: arrays of shape (..., 3) = (x_p, y_p, phi_p)."""
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


def reference(m: Manipulator, t) -> PoseDerivatives:
    """Eq (22): P = c + R (cos wt, sin wt), phi_p constant; t scalar or array (s)."""
    tr = m.trajectory
    t = np.asarray(t, float)
    w = 2.0 * math.pi * tr.frequency
    cx, cy = tr.centre_xy
    c, s = np.cos(w * t), np.sin(w * t)
    zero = np.zeros_like(t)
    pos = np.stack([cx + tr.radius * c, cy + tr.radius * s, zero + tr.orientation], -1)
    vel = np.stack([-tr.radius * w * s, tr.radius * w * c, zero], -1)
    acc = np.stack([-tr.radius * w * w * c, -tr.radius * w * w * s, zero], -1)
    return PoseDerivatives(pos, vel, acc)


def chain_ik(m: Manipulator, chain: int, pose: PoseDerivatives):
    """Rigid IK of one chain (0-based) with rates: (rho, theta) and their 1st/2nd derivatives.

    C_i = P + r_PC e(phi_i + phi_p); D = C_i - A_i = (rho + l) e(theta).
    """
    ch = m.chains[chain]
    r_pc = m.platform.attachment_radius
    phi = ch.attachment_angle + pose.pos[..., 2]
    dphi, ddphi = pose.vel[..., 2], pose.acc[..., 2]
    e = np.stack([np.cos(phi), np.sin(phi)], -1)
    nrm = np.stack([-np.sin(phi), np.cos(phi)], -1)
    d = pose.pos[..., :2] + r_pc * e - np.asarray(ch.base_joint)
    dd = pose.vel[..., :2] + r_pc * dphi[..., None] * nrm
    ddd = (pose.acc[..., :2] + r_pc * ddphi[..., None] * nrm
           - r_pc * (dphi ** 2)[..., None] * e)
    dist2 = np.sum(d * d, -1)
    dist = np.sqrt(dist2)
    dot = np.sum(d * dd, -1)
    cross = d[..., 0] * dd[..., 1] - d[..., 1] * dd[..., 0]
    rho = dist - m.link.length
    theta = np.arctan2(d[..., 1], d[..., 0])
    rho_d = dot / dist
    theta_d = cross / dist2
    rho_dd = (np.sum(dd * dd, -1) + np.sum(d * ddd, -1)) / dist - dot ** 2 / dist ** 3
    theta_dd = ((d[..., 0] * ddd[..., 1] - d[..., 1] * ddd[..., 0]) / dist2
                - 2.0 * cross * dot / dist2 ** 2)
    return (rho, theta), (rho_d, theta_d), (rho_dd, theta_dd)


def driving(m: Manipulator, t):
    """Driving coordinates (rho_d, theta_d, phi_p) of the driven chain at t: pos, vel, acc,
    each of shape (..., 3). This is what /rpr/actuator_command carries."""
    pose = reference(m, t)
    (rho, th), (rho_d, th_d), (rho_dd, th_dd) = chain_ik(m, m.driven_chain - 1, pose)
    stack = lambda a, b, c: np.stack([a, b, c], -1)
    return (stack(rho, th, pose.pos[..., 2]), stack(rho_d, th_d, pose.vel[..., 2]),
            stack(rho_dd, th_dd, pose.acc[..., 2]))
