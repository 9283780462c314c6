"""TF messages of the frames (nodes/tf.py): the transforms, composed along the tree from the
messages alone, put every frame where model/frames.py computes it; stamped like the state."""
import importlib.util
import math

import numpy as np

from rpr_flex_ros.model import kinematics as kin
from rpr_flex_ros.model import params, trajectory
from rpr_flex_ros.model.frames import Frames
from rpr_flex_ros.nodes import tf


def _state(m):
    eta = np.random.default_rng(5).normal(0.0, 1e-4, (m.n, m.r))
    return kin.coordinates_from_modes(m, trajectory.driving(m, 0.037)[0], eta)


def _compose(parent, msg):
    """parent (x, y, yaw) composed with the planar transform of a TransformStamped."""
    t, q = msg.transform.translation, msg.transform.rotation
    assert t.z == 0.0 and q.x == 0.0 and q.y == 0.0
    yaw = 2 * math.atan2(q.z, q.w)
    c, s = math.cos(parent[2]), math.sin(parent[2])
    return np.array([parent[0] + c * t.x - s * t.y, parent[1] + s * t.x + c * t.y,
                     parent[2] + yaw])


def test_the_tf_transforms_compose_to_the_frames():
    m = params.load("3rpr")
    frames = Frames(m, prefix="run7/")
    messages = tf.TfMessages(frames)
    x, t_ns, e = _state(m), 37_000_000, 20.0
    moving = messages.fill(t_ns, x, e)
    fixed = messages.fill_static(0)
    by_child = {msg.child_frame_id: msg for msg in moving + fixed}
    assert sorted(by_child) == sorted(frames.names[1:])  # every frame but the root, once
    assert all((msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, t_ns) for msg in moving)
    poses = frames.poses(x, e)
    known = {frames.base: np.zeros(3)}
    while len(known) < len(frames.names):  # walk the tree from the root, messages only
        for child, msg in by_child.items():
            if child not in known and msg.header.frame_id in known:
                known[child] = _compose(known[msg.header.frame_id], msg)
    for name, pose in poses.items():
        assert np.abs(known[name][:2] - pose[:2]).max() < 1e-12, name
        assert abs(math.remainder(known[name][2] - pose[2], 2 * math.pi)) < 1e-12, name


def test_the_urdf_joint_state_names_every_moving_joint():
    m = params.load("2rpr")
    frames = Frames(m)
    messages = tf.TfMessages(frames)
    messages.fill(5_000_000, _state(m), 3.0)
    state = messages.joints
    assert list(state.name) == [j.name for j in frames.moving]
    np.testing.assert_array_equal(state.position, frames.joint_values(_state(m), 3.0))
    assert (state.header.stamp.nanosec, state.header.frame_id) == (5_000_000, "base")


def test_without_tf2_msgs_it_says_so_in_one_line():
    assert tf.TfMessages.available == (importlib.util.find_spec("tf2_msgs") is not None)
    assert "\n" not in tf.TF2_MISSING and "/tf" in tf.TF2_MISSING
