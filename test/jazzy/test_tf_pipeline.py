"""The robot as RViz and Foxglove get it from a running pipeline (Jazzy tools, tf2_msgs as
the installer builds it; tf2_ros is not there, so the messages themselves are checked):
two `ros2 launch ... record:=true` in namespaces at once, each bag read back. /tf and
/tf_static hold every frame the URDF on /robot_description names at each /tf sample; the
URDF parses (yourdfpy) and its forward kinematics at the published URDF joint values
equals the TF to 1e-12 m; the TF is the model's frames at the recorded state (the
exaggerated bend included), and the two robots' frames never share a name."""
from __future__ import annotations

import io
import json
import math
import subprocess

import numpy as np
import yaml
import yourdfpy

from rpr_flex_ros.model import params
from rpr_flex_ros.model.frames import Frames, frame_prefix
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.nodes import messages

from integration.harness import assert_clean_exit
from .tools import TIMEOUT

LAUNCH = ("launch", "rpr_flex_ros", "pipeline.launch.py")
FK_TOL = 1e-12        # m and rad: the same double arithmetic, reordered
TF_EVERY = 20         # samples: the default tf_rate 50 Hz at 1 kHz
EXAGGERATION = 50.0   # the bend drawn 50 times larger: the segment frames then differ visibly
SAMPLES = 101         # duration 0.1 s at 1 kHz

# In the Jazzy tools' Python (tf2_msgs installed there): the bag's description and TF
# topics and the state they were drawn from, as JSON.
READ = """
import json, math, sys
from rpr_flex_ros.bag.reader import Bag
def stamp(h): return h.stamp.sec * 10**9 + h.stamp.nanosec
def tf(msg): return [[t.header.frame_id, t.child_frame_id, stamp(t.header),
                      t.transform.translation.x, t.transform.translation.y,
                      t.transform.translation.z, t.transform.rotation.x,
                      t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w]
                     for t in msg.transforms]
out = {"tf": [], "static": [], "urdf": [], "joints": {}, "states": {}, "modal": {},
       "poses": {}, "marker_frames": set()}
with Bag(sys.argv[1]) as bag:
    for raw, msg in bag.decoded(["/tf", "/tf_static", "/robot_description",
                                 "/rpr/urdf_joint_states", "/rpr/joint_states",
                                 "/rpr/modal_states", "/rpr/platform_pose", "/rpr/markers"]):
        if raw.topic == "/tf": out["tf"].append(tf(msg))
        elif raw.topic == "/tf_static": out["static"].append(tf(msg))
        elif raw.topic == "/robot_description": out["urdf"].append(msg.data)
        elif raw.topic == "/rpr/urdf_joint_states":
            out["joints"][stamp(msg.header)] = dict(zip(msg.name, msg.position))
        elif raw.topic == "/rpr/markers":
            out["marker_frames"] |= {m.header.frame_id for m in msg.markers}
        elif raw.topic == "/rpr/platform_pose":
            p = msg.pose
            out["poses"][stamp(msg.header)] = [p.position.x, p.position.y, msg.header.frame_id]
        else:
            key = "states" if raw.topic == "/rpr/joint_states" else "modal"
            out[key][stamp(msg.header)] = dict(zip(msg.name, msg.position))
out["marker_frames"] = sorted(out["marker_frames"])
json.dump(out, sys.stdout)
"""


def _params_file(jazzy, tmp_path):
    """The installed pipeline.yaml with the simulator's deflection_exaggeration set."""
    share = subprocess.run(["ros2", "pkg", "prefix", "--share", "rpr_flex_ros"],
                           env=jazzy.env, capture_output=True, text=True, check=True)
    with open(f"{share.stdout.strip()}/msg_config/pipeline.yaml", encoding="utf-8") as f:
        config = yaml.safe_load(f)
    config["/**/simulator_node"] = {"ros__parameters": {  # in every namespace
        "deflection_exaggeration": EXAGGERATION}}
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def _planar(matrix):
    assert abs(matrix[2, 3]) < FK_TOL and np.allclose(matrix[2, :3], [0, 0, 1], atol=FK_TOL)
    return np.array([matrix[0, 3], matrix[1, 3], math.atan2(matrix[1, 0], matrix[0, 0])])


def _in_base(transforms, base):
    """Every frame's (x, y, yaw) in base, composed along the tree the transforms span."""
    edges = {child: (parent, np.array([x, y, 2 * math.atan2(qz, qw)]))
             for parent, child, _, x, y, z, qx, qy, qz, qw in transforms}
    for parent, child, _, x, y, z, qx, qy, qz, qw in transforms:  # planar: z, roll, pitch 0
        assert z == 0.0 and qx == 0.0 and qy == 0.0, child
    out = {base: np.zeros(3)}

    def pose(frame):
        if frame not in out:
            parent, rel = edges[frame]
            p = pose(parent)
            c, s = math.cos(p[2]), math.sin(p[2])
            out[frame] = np.array([p[0] + c * rel[0] - s * rel[1],
                                   p[1] + s * rel[0] + c * rel[1], p[2] + rel[2]])
        return out[frame]
    for frame in edges:
        pose(frame)
    return out


def _state(m, joints: dict, modal: dict, pose) -> np.ndarray:
    """The model's coordinates X from the recorded joint states, modes and platform pose."""
    lay, x = Layout(m.n, m.r), np.zeros(Layout(m.n, m.r).size)
    for i in range(m.n):
        x[lay.rho(i)], x[lay.theta(i)] = joints[f"rho_{i + 1}"], joints[f"theta_{i + 1}"]
        x[lay.eta(i)] = [modal[f"eta_{i + 1}_{j + 1}"] for j in range(m.r)]
    x[lay.platform] = pose[0], pose[1], joints["phi_p"]
    return x


def _yaw_error(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


def _check_bag(got: dict, ns: str) -> set[str]:
    """Every check of one bag; returns its frame names."""
    m = params.load("3rpr")
    frames = Frames(m, frame_prefix(ns))
    (text,) = got["urdf"]  # latched, once
    robot = yourdfpy.URDF.load(io.BytesIO(text.encode()), build_scene_graph=True,
                               load_meshes=False)
    assert robot.validate()
    links = set(robot.link_map)
    assert links == set(frames.names) and all(n.startswith(f"{ns}/") for n in links)
    (static,) = got["static"]
    assert {t[1] for t in static} == {j.child for j in frames.fixed}
    stamps = sorted(int(s) for s in got["joints"])
    assert stamps == [messages.sample_ns(k, 1000.0) for k in range(0, SAMPLES, TF_EVERY)]
    assert [sorted({t[2] for t in tf}) for tf in got["tf"]] == [[s] for s in stamps]
    bend = 0.0  # m: how far the drawn segments lie from their true (unexaggerated) place
    for tf, t_ns in zip(got["tf"], stamps):
        # every URDF link but the root is the child of exactly one transform
        children = [t[1] for t in tf + static]
        assert sorted(children) == sorted(links - {frames.base})
        placed = _in_base(tf + static, frames.base)
        robot.update_cfg(got["joints"][str(t_ns)])
        x = _state(m, got["states"][str(t_ns)], got["modal"][str(t_ns)],
                   got["poses"][str(t_ns)])
        model = frames.poses(x, EXAGGERATION)
        for frame in links:
            fk = _planar(robot.get_transform(frame, frames.base))
            assert np.abs(fk[:2] - placed[frame][:2]).max() < FK_TOL, frame
            assert _yaw_error(fk[2], placed[frame][2]) < FK_TOL, frame
            # the recorded doubles are the simulator's state: its frames, to rounding
            assert np.abs(model[frame][:2] - placed[frame][:2]).max() < FK_TOL, frame
        true = frames.poses(x, 1.0)
        bend = max(bend, max(np.hypot(*(true[f][:2] - placed[f][:2])) for f in links))
    # deflection_exaggeration reached the TF: the drawn bend is ~50 x the true ~0.1 mm one
    assert bend > 1e-3, bend
    assert got["marker_frames"] == [frames.base]
    assert {p[2] for p in got["poses"].values()} == {frames.base}
    return links


def test_two_robots_publish_tf_and_a_urdf_whose_fk_is_the_tf(jazzy, tmp_path):
    config = _params_file(jazzy, tmp_path)
    bags = {ns: tmp_path / f"{ns}.mcap" for ns in ("run1", "run2")}
    launches = {ns: jazzy.start(*LAUNCH, "manipulator:=3rpr", "duration:=0.1",
                                "real_time_factor:=0.0", "record:=true", f"namespace:={ns}",
                                f"output:={bag}", f"params_file:={config}")
                for ns, bag in bags.items()}
    names = {}
    for ns, launch in launches.items():
        assert_clean_exit(launch, timeout=TIMEOUT)
        read = subprocess.run(["python", "-c", READ, str(bags[ns])], env=jazzy.env,
                              capture_output=True, text=True, timeout=TIMEOUT)
        assert read.returncode == 0, read.stderr
        names[ns] = _check_bag(json.loads(read.stdout), ns)
    assert not names["run1"] & names["run2"]  # two robots on one graph: no frame shared
