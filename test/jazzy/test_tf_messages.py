"""nodes/tf.py with the real tf2_msgs (built by the Jazzy tools installer, as it has no
wheel): the /tf and /tf_static messages serialise, and read back they hold every frame of
the URDF once, each child in its parent's frame as model/frames.py places it."""
from __future__ import annotations

import json
import math
import subprocess

import numpy as np

from rpr_flex_ros.model import params
from rpr_flex_ros.model.frames import Frames

from .tools import TIMEOUT

SCRIPT = """
import json, sys
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from tf2_msgs.msg import TFMessage
from rpr_flex_ros.model import kinematics, params, trajectory
from rpr_flex_ros.model.frames import Frames
from rpr_flex_ros.nodes.tf import TfMessages
m = params.load("3rpr")
eta = np.random.default_rng(2).normal(0.0, 1e-4, (m.n, m.r))
x = kinematics.coordinates_from_modes(m, trajectory.driving(m, 0.021)[0], eta)
tf = TfMessages(Frames(m, prefix="run1/"))
out = []
tf.fill(21_000_000, x, 10.0)
for msg in (tf.moving(), tf.static(0)):
    back = deserialize_message(serialize_message(msg), TFMessage)
    out.append([[t.header.frame_id, t.child_frame_id, t.header.stamp.nanosec,
                 t.transform.translation.x, t.transform.translation.y,
                 t.transform.rotation.z, t.transform.rotation.w] for t in back.transforms])
json.dump({"available": TfMessages.available, "x": x.tolist(), "messages": out}, sys.stdout)
"""


def test_tf_messages_hold_every_urdf_frame_once(jazzy):
    done = subprocess.run(["python", "-c", SCRIPT], env=jazzy.env, capture_output=True,
                          text=True, timeout=TIMEOUT)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    assert got["available"]
    frames = Frames(params.load("3rpr"), prefix="run1/")
    moving, static = got["messages"]
    children = [t[1] for t in moving + static]
    assert sorted(children) == sorted(frames.names[1:])  # every link but the root, once
    assert {t[2] for t in moving} == {21_000_000}  # stamped like the state
    poses = frames.poses(np.array(got["x"]), 10.0)
    for parent, child, _, x, y, qz, qw in moving + static:
        want = frames.transforms(poses, [j for j in frames.joints if j.child == child])[0]
        assert abs(x - want[0]) < 1e-12 and abs(y - want[1]) < 1e-12, child
        assert abs(math.remainder(2 * math.atan2(qz, qw) - want[2], 2 * math.pi)) < 1e-12
        assert parent == next(j.parent for j in frames.joints if j.child == child)
