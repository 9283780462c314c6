"""The frame tree and the URDF (model/frames.py, model/urdf.py): the URDF parsed by a real
parser (yourdfpy) and its forward kinematics at Frames.joint_values against the poses
Frames computes from the geometry; the poses against the model's own kinematics."""
import io
import math

import numpy as np
import pytest
import yourdfpy

from rpr_flex_ros.model import kinematics as kin
from rpr_flex_ros.model import params, trajectory
from rpr_flex_ros.model.frames import Frames, frame_prefix
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.model.urdf import urdf

FK_TOL = 1e-12  # m and rad: rounding of ~40 composed transforms of 0.5 m lengths is ~1e-16


def _states(m, count=4, amplitude=2e-4, seed=3):
    """Closed states (coordinates_from_modes: closure exact to rounding) along the Eq 22
    circle with random modal coordinates, the tip deflections ~amplitude (m)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in np.linspace(0.0, 0.09, count):
        eta = rng.normal(0.0, amplitude, (m.n, m.r)) / np.arange(1, m.r + 1) ** 2
        out.append(kin.coordinates_from_modes(m, trajectory.driving(m, t)[0], eta))
    return out


def _parsed(frames):
    robot = yourdfpy.URDF.load(io.BytesIO(urdf(frames).encode()), build_scene_graph=True,
                               load_meshes=False)
    assert robot.validate(), "yourdfpy finds the URDF invalid"
    return robot


def _planar(matrix):
    """(x, y, yaw) of a 4x4 transform that must lie in the plane z = 0 about z."""
    assert abs(matrix[2, 3]) < FK_TOL and np.allclose(matrix[2, :3], [0, 0, 1], atol=FK_TOL)
    return np.array([matrix[0, 3], matrix[1, 3], math.atan2(matrix[1, 0], matrix[0, 0])])


def _yaw_error(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


@pytest.mark.parametrize("name", params.NAMED)
@pytest.mark.parametrize("exaggeration", [1.0, 200.0])
def test_the_urdf_forward_kinematics_equals_the_frames(name, exaggeration):
    """yourdfpy's FK of the generated URDF at the joint values puts every link where Frames
    computes its frame, to 1e-12 m: the tree a robot_state_publisher would publish from
    the joint values is the TF the frames give."""
    m = params.load(name)
    frames = Frames(m, prefix="run1/")
    robot = _parsed(frames)
    assert set(robot.link_map) == set(frames.names)
    assert [j.name for j in frames.moving] == list(robot.actuated_joint_names)
    for x in _states(m):
        robot.update_cfg(frames.joint_values(x, exaggeration))
        for frame, pose in frames.poses(x, exaggeration).items():
            got = _planar(robot.get_transform(frame, frames.base))
            assert np.abs(got[:2] - pose[:2]).max() < FK_TOL, frame
            assert _yaw_error(got[2], pose[2]) < FK_TOL, frame


def test_tips_platform_and_corners_are_the_models():
    """Unexaggerated by any factor: each tip frame is the end of the Eq 6 curve
    (kinematics.deformed_links), the platform frame the state's pose, and each corner the
    platform's attachment point, which the other chains' tips reach (closure, Eqs 18-19)."""
    m = params.load("3rpr")
    frames = Frames(m)
    lay = Layout(m.n, m.r)
    for x in _states(m, amplitude=1e-3):
        poses = frames.poses(x, exaggeration=500.0)
        curve = kin.deformed_links(m, x)
        platform = x[lay.platform]
        np.testing.assert_allclose(poses[frames.platform], platform, rtol=0, atol=1e-15)
        for i in range(1, m.n + 1):
            tip, corner = poses[frames.tip(i)], poses[frames.corner(i)]
            np.testing.assert_allclose(tip[:2], curve[i - 1, -1], rtol=0, atol=1e-15)
            ang = platform[2] + m.chains[i - 1].attachment_angle
            c = platform[:2] + m.platform.attachment_radius * np.array([math.cos(ang),
                                                                        math.sin(ang)])
            np.testing.assert_allclose(corner[:2], c, rtol=0, atol=1e-15)
            np.testing.assert_allclose(tip[:2], corner[:2], rtol=0, atol=1e-15)
            assert _yaw_error(corner[2], platform[2]) < 1e-15


def test_the_drawn_beam_follows_the_deflection_curve_exaggerated():
    """The segment frames start on the Eq 6 curve of the link: at E = 1 to the second order
    of the slope (the drawn beam keeps its length l, the curve's x(xi) = xi l does not: the
    difference is bounded by l max|w'|^2), and at E their lateral offsets are E times those,
    to the relative (E max|w'|)^2 by which a chord's sine and tangent differ."""
    m = params.load("3rpr")
    frames = Frames(m)
    lay, l, e = Layout(m.n, m.r), m.link.length, 50.0
    checked = 0
    for amplitude in (1e-3, 1e-5):
        x = _states(m, count=1, amplitude=amplitude)[0]
        curve = kin.deformed_links(m, x, samples=frames.segments + 1)
        drawn = {k: frames.poses(x, k) for k in (1.0, e)}
        for i in range(1, m.n + 1):
            theta, a = x[lay.theta(i - 1)], np.array(m.chains[i - 1].base_joint)
            n = np.array([-math.sin(theta), math.cos(theta)])
            w = (curve[i - 1] - a) @ n  # Eq 6's w_i at the segment ends, m
            slope = np.abs(np.diff(w)).max() / frames.piece
            starts = np.array([drawn[1.0][frames.segment(i, k)][:2]
                               for k in range(1, frames.segments + 1)])
            assert np.abs(starts - curve[i - 1, :-1]).max() <= l * slope ** 2
            lateral = {k: np.array([(p[frames.segment(i, s)][:2] - a) @ n
                                    for s in range(2, frames.segments + 1)])
                       for k, p in drawn.items()}
            assert np.abs(lateral[1.0]).max() > amplitude / 10  # a bend to be seen
            if e * slope < 0.1:
                np.testing.assert_allclose(lateral[e], e * lateral[1.0],
                                           rtol=(e * slope) ** 2)
                checked += 1
    assert checked >= m.n  # the small deflections took the E-scaling branch


def test_the_urdf_inertias_are_the_models():
    """The link's segments sum to its mass m and, about A_i at a stroke rho (straight link),
    to m (l^2/3 + l rho + rho^2): the M_thetatheta of model/dynamics.py less I_c, which the
    cylinder carries; the platform carries m_p and I_p."""
    m = params.load("2rpr")
    frames = Frames(m)
    robot = _parsed(frames)
    x = kin.coordinates_from_modes(m, trajectory.driving(m, 0.02)[0], np.zeros((m.n, m.r)))
    robot.update_cfg(frames.joint_values(x))
    lay, l = Layout(m.n, m.r), m.link.length
    for i in range(1, m.n + 1):
        rho, a = x[lay.rho(i - 1)], np.array(m.chains[i - 1].base_joint)
        mass = about_a = 0.0
        for k in range(1, frames.segments + 1):
            inertial = robot.link_map[frames.segment(i, k)].inertial
            centre = (robot.get_transform(frames.segment(i, k), frames.base)
                      @ inertial.origin)[:2, 3]
            mass += inertial.mass
            about_a += inertial.inertia[2, 2] + inertial.mass * np.sum((centre - a) ** 2)
        assert mass == pytest.approx(m.link.mass, rel=1e-14)
        assert about_a == pytest.approx(m.link.mass * (l ** 2 / 3 + l * rho + rho ** 2),
                                        rel=1e-12)
        assert robot.link_map[frames.cylinder(i)].inertial.inertia[2, 2] == m.cylinder.inertia
    platform = robot.link_map[frames.platform].inertial
    assert (platform.mass, platform.inertia[2, 2]) == (m.platform.mass, m.platform.inertia)


def test_the_stroke_is_the_prismatic_joints_range():
    m = params.load("1rpr")
    robot = _parsed(Frames(m))
    limit = robot.joint_map["rho_1"].limit
    assert (limit.lower, limit.upper) == (0.0, m.link.length)


@pytest.mark.parametrize("namespace, prefix", [("", ""), ("/", ""), ("/run1", "run1/"),
                                               ("/a/b/", "a/b/")])
def test_frame_prefix_follows_the_namespace(namespace, prefix):
    assert frame_prefix(namespace) == prefix
    frames = Frames(params.load("1rpr"), frame_prefix(namespace))
    assert all(name.startswith(prefix) for name in frames.names)
    assert frames.base == prefix + "base"
