"""nodes.cdr's bytes are the messages the nodes published before (messages.set_*), field for
field: decoded by rclpy, every field equal with its floats bit for bit (-0.0, NaN and inf
included), and decoded by rosbags' own CDR code (no rclpy), which refuses a message whose
length is not what its fields take, as rclpy's publish puts it on the wire (an empty
float64[] unpadded: rclpy's serialize_message pads it, the wire does not)."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from rpr_flex_ros import topics
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.nodes import cdr, messages

SPECIAL = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, 1.7976931348623157e308]
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 2 ** 31 * messages.NS - 1]
ROSBAGS = get_typestore(Stores.LATEST)


def canonical(value):
    """A message as nested tuples, floats as their IEEE bits."""
    if hasattr(value, "get_fields_and_field_types"):
        return tuple((f, canonical(getattr(value, f))) for f in value.get_fields_and_field_types())
    if isinstance(value, float):
        return struct.pack("<d", value)
    if hasattr(value, "tobytes"):
        return value.tobytes()
    if isinstance(value, (list, tuple)):
        return tuple(canonical(v) for v in value)
    return value


def same(raw: bytes, msg, type_name: str) -> None:
    assert raw[:4] == cdr.ENCAPSULATION
    assert canonical(deserialize_message(raw, type(msg))) == canonical(msg)
    theirs = ROSBAGS.deserialize_cdr(raw, type_name)  # raises on a length mismatch
    stamp = theirs.clock if hasattr(theirs, "clock") else theirs.header.stamp
    ours = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    assert (stamp.sec, stamp.nanosec) == (ours.sec, ours.nanosec)


def values(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)
    out[: min(n, len(SPECIAL))] = SPECIAL[:n]
    return rng.permutation(out)


# the frame of a pipeline in no namespace, and of one in a namespace (model.frames.frame_prefix)
FRAMES = [topics.BASE_FRAME, "run2/" + topics.BASE_FRAME]


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("n, r", [(1, 0), (1, 3), (2, 2), (3, 3), (3, 8)])
def test_joint_states_tips_and_modes(n, r, frame):
    lay = Layout(n, r)
    cases = [(topics.JOINT_STATES, lay.joint_names, cdr.STATE),
             (topics.TIP_DEFLECTION, topics.link_names(n), cdr.MOTION),
             (topics.MODAL_STATES, lay.modal_names, cdr.MOTION)]
    for topic, names, carried in cases:
        encoder = cdr.JointState(names, carried, frame)
        msg = messages.new(topic, names, frame)
        for seed, t_ns in enumerate(STAMPS):
            arrays = [values(len(names), 3 * seed + i) for i in range(len(carried))]
            same(encoder.encode(t_ns, *arrays), messages.set_joint_state(msg, t_ns, *arrays),
                 topic.type)


@pytest.mark.parametrize("names", [["rho_1", "theta_1", "phi_p"], ["rho_2"],
                                   Layout(3, 0).joint_names])
def test_effort_command(names):
    # the in-process loop's applied command: efforts only, positions and velocities empty
    encoder, msg = cdr.JointState(names, cdr.EFFORTS), messages.new(topics.EFFORT_COMMAND,
                                                                     names)
    for seed, t_ns in enumerate(STAMPS):
        u = values(len(names), seed)
        same(encoder.encode(t_ns, u), messages.set_effort(msg, t_ns, u),
             topics.EFFORT_COMMAND.type)


def test_clock():
    encoder, msg = cdr.Clock(), messages.new(topics.CLOCK)
    for t_ns in STAMPS:
        same(encoder.encode(t_ns), messages.set_clock(msg, t_ns), topics.CLOCK.type)


@pytest.mark.parametrize("frame", FRAMES)
def test_pose(frame):
    encoder, msg = cdr.PoseStamped(frame), messages.new(topics.PLATFORM_POSE, frame=frame)
    rng = np.random.default_rng(7)
    for t_ns in STAMPS:
        for x, y, phi in [rng.normal(size=3), (-0.0, 0.0, -0.0), (1e300, -1e-300, math.pi),
                          (math.nan, math.inf, 12.5)]:
            pose = np.array([x, y, phi])
            same(encoder.encode(t_ns, *pose), messages.set_pose(msg, t_ns, *pose),
                 topics.PLATFORM_POSE.type)


def test_a_wrong_count_of_arrays_or_of_carried_arrays_is_refused():
    with pytest.raises(ValueError):
        cdr.JointState(["a", "b"], cdr.MOTION).encode(0, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0])
    for carried in [(), ("effort", "position"), ("velocity", "velocity"), ("mass",)]:
        with pytest.raises(ValueError):
            cdr.JointState(["a"], carried)


@pytest.mark.parametrize("points", [1, 2, 51, 500])
def test_preview(points):
    # a preview of the trajectory node, as rclpy messages built it (message by message)
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    names, frame = topics.drive_names(2), "3rpr kinematics=abc trajectory=def source=0123"
    encoder = cdr.JointTrajectory(names, frame, points)
    for seed, t0 in enumerate(STAMPS):
        offsets = [messages.sample_ns(k, 1000.0) for k in range(points)]
        offsets[-1] += 3 * messages.NS  # seconds too
        pos, vel, acc = (values(3 * points, 10 * seed + i).reshape(points, 3) for i in range(3))
        msg = JointTrajectory(joint_names=names)
        msg.header.stamp, msg.header.frame_id = messages.time_msg(t0), frame
        for off, p, v, a in zip(offsets, pos.tolist(), vel.tolist(), acc.tolist()):
            msg.points.append(JointTrajectoryPoint(
                positions=p, velocities=v, accelerations=a,
                time_from_start=Duration(sec=off // messages.NS, nanosec=off % messages.NS)))
        same(encoder.encode(t0, offsets, pos, vel, acc), msg, topics.ACTUATOR_COMMAND.type)
