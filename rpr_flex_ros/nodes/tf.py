"""TF and URDF joint-state messages of the manipulator's frames (model/frames.py computes
them; nothing here is physics).

`TfMessages(frames)` makes the messages once and refills them per sample, as nodes/messages
does: `moving(t_ns, x, e)` the /tf message (every moving joint's child in its parent's frame,
stamped with the state's sim time), `static(t_ns)` the /tf_static one (the fixed joints),
`joint_state(t_ns, x, e)` the URDF's joint values (segment bends included) for a
robot_state_publisher, whose TF then equals these. tf2_msgs has no wheel: where it is not
importable `TF2_MISSING` says so in one line and `TfMessages.available` is False; the
TransformStamped list (`transforms`) and the joint state still work (geometry_msgs,
sensor_msgs have wheels).
"""
from __future__ import annotations

import math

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


def _fill(msg: TransformStamped, stamp, pose) -> None:
    msg.header.stamp = stamp
    x, y, yaw = (float(v) for v in pose)
    msg.transform.translation.x, msg.transform.translation.y = x, y
    msg.transform.rotation.z, msg.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)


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
        """self.transforms at state x (sim time t_ns): each moving joint's child frame in its
        parent's."""
        poses, stamp = self.frames.poses(x, exaggeration), time_msg(t_ns)
        for msg, pose in zip(self.transforms,
                             self.frames.transforms(poses, self.frames.moving)):
            _fill(msg, stamp, pose)
        return self.transforms

    def moving(self, t_ns: int, x, exaggeration: float = 1.0):
        """The /tf message at state x (needs tf2_msgs: `available`)."""
        return TFMessage(transforms=self.fill(t_ns, x, exaggeration))

    def fill_static(self, t_ns: int = 0) -> list[TransformStamped]:
        """self.fixed: the fixed joints, whose transforms are their origins."""
        stamp = time_msg(t_ns)
        for msg, j in zip(self.fixed, self.frames.fixed):
            _fill(msg, stamp, j.origin)
        return self.fixed

    def static(self, t_ns: int = 0):
        """The /tf_static message (needs tf2_msgs: `available`)."""
        return TFMessage(transforms=self.fill_static(t_ns))

    def joint_state(self, t_ns: int, x, exaggeration: float = 1.0) -> JointState:
        """The URDF's moving joints at state x: rad (revolute), m (prismatic)."""
        self.joints.header.stamp = time_msg(t_ns)
        self.joints.position = np.asarray(self.frames.joint_values(x, exaggeration),
                                          float).tolist()
        return self.joints
