"""TF and URDF joint-state messages of the manipulator's frames (model/frames.py computes
them; nothing here is physics).

`TfMessages(frames)` makes the messages once and refills them per sample, as nodes/messages
does: `fill(t_ns, x, e)` sets, from one evaluation of the joint values at state x, the /tf
transforms (every moving joint's child in its parent's frame, stamped with the state's sim
time) and `joints`, the URDF's joint values (segment bends included) for a
robot_state_publisher, whose TF then equals these; `moving()` is the /tf message and
`static(t_ns)` the /tf_static one (the fixed joints). tf2_msgs has no wheel: where it is not
importable `TF2_MISSING` says so in one line and `TfMessages.available` is False; the
TransformStamped list (`transforms`) and the joint state still work (geometry_msgs,
sensor_msgs have wheels).
"""
from __future__ import annotations

import array

import numpy as np
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState

from ..model.frames import Frames
from .messages import time_msg

try:
    from tf2_msgs.msg import TFMessage
except ImportError:  # no wheel: a Jazzy install (or its rosidl build) brings it
    TFMessage = None

TF2_MISSING = ("tf2_msgs is not installed (it has no wheel; a ROS 2 Jazzy install brings it): "
               "running without /tf and /tf_static")


def _transform(parent: str, child: str) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id, msg.child_frame_id = parent, child
    return msg


def _fill(msgs: list[TransformStamped], stamp, poses: np.ndarray) -> None:
    """Each msgs[k] at stamp, its transform the planar pose poses[k] = (x, y, yaw)."""
    half = 0.5 * poses[:, 2]
    for msg, x, y, qz, qw in zip(msgs, poses[:, 0].tolist(), poses[:, 1].tolist(),
                                 np.sin(half).tolist(), np.cos(half).tolist()):
        msg.header.stamp = stamp
        t, r = msg.transform.translation, msg.transform.rotation
        t.x, t.y, r.z, r.w = x, y, qz, qw


class TfMessages:
    """The TF messages and URDF joint state of `frames`, made once, refilled per sample."""

    available = TFMessage is not None

    def __init__(self, frames: Frames):
        self.frames = frames
        self.transforms = [_transform(j.parent, j.child) for j in frames.moving]
        self.fixed = [_transform(j.parent, j.child) for j in frames.fixed]
        self.joints = JointState(name=[j.name for j in frames.moving])
        self.joints.header.frame_id = frames.base

    def fill(self, t_ns: int, x, exaggeration: float = 1.0) -> list[TransformStamped]:
        """self.transforms and self.joints at state x (sim time t_ns, deflections drawn
        exaggeration times larger); returns self.transforms."""
        q, stamp = self.frames.joint_values(x, exaggeration), time_msg(t_ns)
        _fill(self.transforms, stamp, self.frames.moving_transforms(q))
        self.joints.header.stamp = stamp
        self.joints.position = array.array("d", q)  # rad (revolute), m (prismatic)
        return self.transforms

    def moving(self):
        """The /tf message of the last fill (needs tf2_msgs: `available`)."""
        return TFMessage(transforms=self.transforms)

    def fill_static(self, t_ns: int = 0) -> list[TransformStamped]:
        """self.fixed: the fixed joints, whose transforms are their origins."""
        _fill(self.fixed, time_msg(t_ns), np.array([j.origin for j in self.frames.fixed]))
        return self.fixed

    def static(self, t_ns: int = 0):
        """The /tf_static message (needs tf2_msgs: `available`)."""
        return TFMessage(transforms=self.fill_static(t_ns))
