"""The manipulator's frames at a state X: the tree a TF publisher and a URDF share (no ROS).

Planar: every frame lies in the base plane (z = 0) and turns about z, so a pose is
(x, y, yaw) in m, m, rad. Per chain i (1-based), from the root `base`:

    base --theta_i (revolute about z, at A_i)--> cylinder_i    base joint frame (A_i, theta_i)
      cylinder_i --rho_i (prismatic along x)--> slider_i       B_i = A_i + rho_i e_i, where
                                                               the link is clamped
      slider_i --bend_i_1 (revolute about z)--> segment_i_1 --bend_i_2--> ... segment_i_S
      slider_i --w_i (prismatic along y, at (l, 0))--> tip_i   C_i = B_i + l e_i + w_i(l) n_i
    the driven chain d:  tip_d --c_d (revolute about z)--> corner_d (C_d, platform's yaw)
                         corner_d --fixed--> platform           (P, phi_p)
    every other chain:   platform --fixed--> corner_i           (C_i where the platform has it)

Segment k of link i is the straight piece of length l/S that the beam is drawn with between
xi = (k-1)/S and k/S, along the chord of the deflection curve E w_i(xi l) (Eq 6, E the
deflection exaggeration) over that span: the drawn beam keeps its length and shows the bend E
times larger. The tips and the platform are never exaggerated: tip_i is the link's true end
C_i (Eq 6 at xi = 1), and the platform hangs on the driven chain's tip, so it lies at the
state's x_p, y_p to the closure residual of that chain (Eqs 18-19, which the solver keeps
below solver.max_constraint_residual); every other chain's tip meets its corner to its own.

`Frames.poses` computes every pose from the geometry directly; `Frames.joint_values` gives
the joint values that put the tree (`Frames.joints`, what model/urdf.py writes) at the same
poses, so a robot_state_publisher fed those values publishes the same TF.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .layout import BASE_FRAME, Layout
from .modes import modal_integrals, psi
from .params import Manipulator

SEGMENTS = 10  # straight pieces a link is drawn with (mode 6 has ~5.5 half waves)
BASE = BASE_FRAME


def frame_prefix(namespace: str) -> str:
    """Prefix of every frame name of a pipeline in ROS namespace `namespace` ('' or '/' =
    none): '/run1' -> 'run1/', so two robots on one TF tree do not collide."""
    ns = namespace.strip("/")
    return f"{ns}/" if ns else ""


def base_frame(namespace: str) -> str:
    """The base frame of a pipeline in ROS namespace `namespace`: every header names it."""
    return frame_prefix(namespace) + BASE


@dataclass(frozen=True)
class Joint:
    """An edge of the tree. kind: continuous (a revolute joint without limits), prismatic or
    fixed; axis: the unit vector it turns about or slides along, in the child's frame;
    origin: the child's pose (x, y, yaw) in the parent frame at joint value 0; limits
    (lower, upper) of a prismatic joint, m."""
    name: str
    kind: str
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limits: tuple[float, float] | None = None


def _compose(pose: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """Pose(s) rel (..., 3) given in the frame of pose (..., 3), in pose's parent frame."""
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([pose[..., 0] + c * rel[..., 0] - s * rel[..., 1],
                     pose[..., 1] + s * rel[..., 0] + c * rel[..., 1],
                     pose[..., 2] + rel[..., 2]], -1)


def relative(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """Pose(s) child (..., 3) in the frame of parent (..., 3), both given in one frame."""
    c, s = np.cos(parent[..., 2]), np.sin(parent[..., 2])
    dx, dy = child[..., 0] - parent[..., 0], child[..., 1] - parent[..., 1]
    yaw = np.arctan2(np.sin(child[..., 2] - parent[..., 2]),
                     np.cos(child[..., 2] - parent[..., 2]))
    return np.stack([c * dx + s * dy, -s * dx + c * dy, yaw], -1)


class Frames:
    """The frame tree of manipulator m with frame names prefixed by `prefix` (frame_prefix),
    each link drawn as `segments` pieces."""

    def __init__(self, m: Manipulator, prefix: str = "", segments: int = SEGMENTS):
        if segments < 1:
            raise ValueError(f"segments = {segments}: at least 1")
        self.m, self.prefix, self.segments = m, prefix, segments
        self.layout = Layout(m.n, m.r)
        self._rho = [self.layout.rho(i) for i in range(m.n)]  # where X holds them
        self._theta = [self.layout.theta(i) for i in range(m.n)]
        self.piece = m.link.length / segments  # m, length of one drawn segment
        # mode shapes at the segment ends xi_k = k / S, k = 0..S: (r, S + 1)
        self._shapes = psi(modal_integrals(m.r).alpha, np.linspace(0.0, 1.0, segments + 1))
        self.base = prefix + BASE
        self.joints = self._tree()
        self.names = (self.base,) + tuple(j.child for j in self.joints)
        self.moving = tuple(j for j in self.joints if j.kind != "fixed")
        self.fixed = tuple(j for j in self.joints if j.kind == "fixed")
        # the moving joints as arrays: origin (x, y, yaw), slide direction (0 if revolute)
        self._origins = np.array([j.origin for j in self.moving])
        self._slides = np.array([j.axis[:2] if j.kind == "prismatic" else (0.0, 0.0)
                                 for j in self.moving])
        self._turns = np.array([j.kind != "prismatic" for j in self.moving], float)

    # ------------------------------------------------------------ names
    def cylinder(self, i: int) -> str:
        """Frame name of chain i's cylinder A_iB_i."""
        return f"{self.prefix}cylinder_{i}"

    def slider(self, i: int) -> str:
        """Frame name of chain i's slider (the prismatic joint rho_i)."""
        return f"{self.prefix}slider_{i}"

    def segment(self, i: int, k: int) -> str:
        """Frame name of segment k of link i."""
        return f"{self.prefix}segment_{i}_{k}"

    def tip(self, i: int) -> str:
        """Frame name of link i's tip."""
        return f"{self.prefix}tip_{i}"

    def corner(self, i: int) -> str:
        """Frame name of the platform corner C_i."""
        return f"{self.prefix}corner_{i}"

    @property
    def platform(self) -> str:
        """Frame name of the platform."""
        return f"{self.prefix}platform"

    # ------------------------------------------------------------ the tree
    def _tree(self) -> tuple[Joint, ...]:
        m, d = self.m, self.m.driven_chain
        l, r_pc = m.link.length, m.platform.attachment_radius
        joints = []
        for i, ch in enumerate(m.chains, 1):
            ax, ay = (float(v) for v in ch.base_joint)
            joints += [Joint(f"theta_{i}", "continuous", self.base, self.cylinder(i),
                             (ax, ay, 0.0)),
                       Joint(f"rho_{i}", "prismatic", self.cylinder(i), self.slider(i),
                             (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, l))]
            parent = self.slider(i)
            for k in range(1, self.segments + 1):
                joints.append(Joint(f"bend_{i}_{k}", "continuous", parent, self.segment(i, k),
                                    (0.0 if k == 1 else self.piece, 0.0, 0.0)))
                parent = self.segment(i, k)
            joints.append(Joint(f"w_{i}", "prismatic", self.slider(i), self.tip(i),
                                (l, 0.0, 0.0), (0.0, 1.0, 0.0), (-l, l)))
        phi_d = m.chains[d - 1].attachment_angle
        joints += [Joint(f"c_{d}", "continuous", self.tip(d), self.corner(d), (0.0, 0.0, 0.0)),
                   Joint("platform", "fixed", self.corner(d), self.platform,
                         (-r_pc * math.cos(phi_d), -r_pc * math.sin(phi_d), 0.0))]
        joints += [Joint(f"corner_{i}", "fixed", self.platform, self.corner(i),
                         (r_pc * math.cos(ch.attachment_angle),
                          r_pc * math.sin(ch.attachment_angle), 0.0))
                   for i, ch in enumerate(m.chains, 1) if i != d]
        return tuple(joints)

    # ------------------------------------------------------------ at a state
    def _chain(self, x: np.ndarray, exaggeration: float):
        """Per chain: (theta, rho, w at xi = 1, chord angles beta_1..S of the drawn beam)."""
        m = self.m
        w = x[self.layout.flexible].reshape(m.n, m.r) @ self._shapes  # (n, S + 1) at the segment ends
        beta = np.arctan2(exaggeration * np.diff(w, axis=1), self.piece)
        return x[self._theta], x[self._rho], w[:, -1], beta

    def joint_values(self, x, exaggeration: float = 1.0) -> np.ndarray:
        """The value of every moving joint (self.moving, in order) at state x: rad for the
        revolute ones, m for the prismatic ones."""
        x = np.asarray(x, float)
        theta, rho, w_tip, beta = self._chain(x, exaggeration)
        per_chain = np.column_stack([theta, rho, np.diff(beta, axis=1, prepend=0.0), w_tip])
        phi_p = x[self.layout.platform][2]
        return np.append(per_chain.ravel(), phi_p - theta[self.m.driven_chain - 1])

    def poses(self, x, exaggeration: float = 1.0) -> dict[str, np.ndarray]:
        """{frame name: (x, y, yaw) in the base frame} at state x, in self.names order."""
        x = np.asarray(x, float)
        m, l = self.m, self.m.link.length
        out = {self.base: np.zeros(3)}
        for i, (ch, theta, rho, w_tip, beta) in enumerate(
                zip(m.chains, *self._chain(x, exaggeration)), 1):
            a = np.array([ch.base_joint[0], ch.base_joint[1], theta])
            out[self.cylinder(i)] = a
            out[self.slider(i)] = _compose(a, np.array([rho, 0.0, 0.0]))
            # the drawn beam in the chain frame: segment k starts where k - 1 ends
            start = np.concatenate([[0.0], np.cumsum(self.piece * np.cos(beta))[:-1]]), \
                np.concatenate([[0.0], np.cumsum(self.piece * np.sin(beta))[:-1]])
            rel = np.stack([rho + start[0], start[1], beta], -1)
            for k, pose in enumerate(_compose(np.broadcast_to(a, rel.shape), rel), 1):
                out[self.segment(i, k)] = pose
            out[self.tip(i)] = _compose(a, np.array([rho + l, w_tip, 0.0]))
        d, phi_p = m.driven_chain, float(x[self.layout.platform][2])
        tip = out[self.tip(d)]
        out[self.corner(d)] = np.array([tip[0], tip[1], phi_p])
        platform = _compose(out[self.corner(d)], np.array(self._origin("platform")))
        out[self.platform] = platform
        for i, ch in enumerate(m.chains, 1):
            if i != d:
                out[self.corner(i)] = _compose(platform, np.array(self._origin(f"corner_{i}")))
        return {name: out[name] for name in self.names}

    def moving_transforms(self, q: np.ndarray) -> np.ndarray:
        """(x, y, yaw) of each moving joint's child in its parent's frame at the joint values
        q (joint_values): the joint's origin moved by its value, what /tf carries."""
        slide = q[:, None] * self._slides
        return _compose(self._origins, np.column_stack([slide, q * self._turns]))

    def _origin(self, joint: str) -> tuple[float, float, float]:
        return next(j.origin for j in self.joints if j.name == joint)

    def transforms(self, poses: dict[str, np.ndarray], joints=None) -> np.ndarray:
        """(x, y, yaw) of each joint's child in its parent's frame (joints: default every
        one, in self.joints order), from poses: what a TF message carries."""
        joints = self.joints if joints is None else joints
        parent = np.array([poses[j.parent] for j in joints])
        child = np.array([poses[j.child] for j in joints])
        return relative(parent, child)
