"""The trajectory -> simulator pipeline through real DDS, checked on what a subscriber gets."""
from __future__ import annotations

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.model.trajectory import driving, reference
from rpr_flex_ros.nodes import messages

from .harness import Launcher, assert_clean_exit, read_probe, stamp_ns

MANIPULATOR = "3rpr"   # the most coupled case: two passive chains
RATE = 1000.0          # Hz, the default publish rate
DURATION = 0.1         # s: the paper's window, one revolution of the circle
SAMPLES = round(DURATION * RATE) + 1
MARKER_EVERY = 20      # samples: default marker_rate 50 Hz at 1 kHz
STATE_TOPICS = (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES,
                topics.TIP_DEFLECTION, topics.PLATFORM_POSE)


@pytest.fixture(scope="module")
def offline():
    """The model's batch run on the node's sample grid (bit-identical to stepping it)."""
    return solver.simulate(params.load(MANIPULATOR), DURATION, RATE)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One topic-driven run, trajectory node first; the probe expects every sample."""
    tmp = tmp_path_factory.mktemp("pipeline")
    launcher = Launcher(tmp / "log")
    out = tmp / "probe.pkl"
    expect = {t.name: SAMPLES for t in STATE_TOPICS}
    expect[topics.MARKERS.name] = (SAMPLES - 1) // MARKER_EVERY + 1
    expect[topics.REFERENCE_POSE.name] = 0     # not waited for: it is not back-pressured
    expect[topics.ACTUATOR_COMMAND.name] = 0
    try:
        traj = launcher.start("trajectory_node", manipulator=MANIPULATOR)
        probe = launcher.start("probe", str(out), *(f"{k}={v}" for k, v in expect.items()))
        sim = launcher.start("simulator_node", manipulator=MANIPULATOR, duration=DURATION,
                             real_time_factor=0.0, wait_for_subscribers=1)
        assert_clean_exit(sim)
        assert_clean_exit(probe, timeout=20)  # all sent and acknowledged: already there
        traj.signal()  # SIGINT, as Ctrl-C
        assert_clean_exit(traj)
    finally:
        launcher.close()
    got, types = read_probe(out)
    return {"got": got, "types": types, "sim": sim, "traj": traj}


def stamps(msgs) -> np.ndarray:
    return np.array([stamp_ns(m) for m in msgs])


def test_every_topic_has_its_contract_type(run):
    for t in topics.ALL:
        if t in topics.CONTROLLER_TOPICS:  # prescribed pipeline: no controller
            assert t.name not in run["types"], t.name
            continue
        assert run["types"].get(t.name) == [t.type], t.name


def test_every_sample_arrives_once_on_the_grid(run):
    # Unpaced, but the simulator waited for the probe: nothing may be missing or repeated,
    # and stamps are the exact multiples k / rate in ns (clock and state alike).
    grid = np.array([messages.sample_ns(k, RATE) for k in range(SAMPLES)])
    for t in STATE_TOPICS:
        assert np.array_equal(stamps(run["got"][t.name]), grid), t.name
    markers = run["got"][topics.MARKERS.name]
    assert np.array_equal([messages.to_ns(a.markers[0].header.stamp) for a in markers],
                          grid[::MARKER_EVERY])


def test_joint_names_follow_the_contract(run):
    m = params.load(MANIPULATOR)
    names = {topics.JOINT_STATES: list(Layout(m.n, m.r).joint_names),
             topics.MODAL_STATES: list(Layout(m.n, m.r).modal_names),
             topics.TIP_DEFLECTION: topics.link_names(m.n)}
    for t, expected in names.items():
        assert all(list(msg.name) == expected for msg in run["got"][t.name]), t.name
    cmd = run["got"][topics.ACTUATOR_COMMAND.name]
    assert cmd and all(list(c.joint_names) == topics.drive_names(1) for c in cmd)


def test_topic_run_equals_the_offline_model(run, offline):
    # Driven through /rpr/actuator_command, the platform follows the built-in run: the
    # preview points lie on the sample grid, so no interpolation error enters (1e-9 m).
    poses = run["got"][topics.PLATFORM_POSE.name]
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    phi = np.array([messages.yaw(p) for p in poses])
    assert np.max(np.hypot(*(xy - offline.pose[:, :2]).T)) < 1e-9
    assert np.max(np.abs(phi - offline.pose[:, 2])) < 1e-9
    # Deviation |P - P_desired| against the Eq 22 circle, as the offline study (1e-6 m).
    m = params.load(MANIPULATOR)
    desired = reference(m, np.arange(SAMPLES) / RATE).pos
    deviation = np.hypot(*(xy - desired[:, :2]).T)
    assert np.max(np.abs(deviation - offline.deviation)) < 1e-6
    assert np.max(deviation) > 1e-3  # the flexible links do deflect (paper: ~10 mm)


def test_efforts_are_the_finite_driving_multipliers(run, offline):
    js = run["got"][topics.JOINT_STATES.name]
    effort = np.array([j.effort for j in js])
    assert np.all(np.isfinite(effort))
    n = params.load(MANIPULATOR).n
    # rho_1, theta_1 and phi_p are driven (Eqs 23-25); passive joints carry no effort.
    driven = [0, n, 2 * n]
    assert np.all(np.delete(effort, driven, axis=1) == 0.0)
    assert np.all(np.abs(effort[:, driven] - offline.actuator) <= 1e-6 * np.max(
        np.abs(offline.actuator), axis=0))
    # and the joint positions are the model's coordinates (phi_p: the platform angle)
    positions = np.array([j.position for j in js])
    lay = offline.layout
    assert np.max(np.abs(positions[:, -1] - offline.pose[:, 2])) < 1e-9
    assert np.max(np.abs(positions[:, :n] - offline.x[:, [lay.rho(i) for i in range(n)]])) < 1e-9


def test_tip_deflection_and_modes_match_the_model(run, offline):
    tips = np.array([t.position for t in run["got"][topics.TIP_DEFLECTION.name]])
    assert np.max(np.abs(tips - offline.tip_deflection)) < 1e-9
    # the modal coordinates themselves, eta_ij (m) and rates (m/s): the same run to rounding
    modal = run["got"][topics.MODAL_STATES.name]
    eta = slice(offline.layout.eta(0).start, None)
    assert np.max(np.abs(np.array([j.position for j in modal]) - offline.x[:, eta])) < 1e-9
    assert np.max(np.abs(np.array([j.velocity for j in modal]) - offline.xd[:, eta])) < 1e-9


def test_markers_draw_the_closed_mechanism(run):
    m = params.load(MANIPULATOR)
    poses = {stamp_ns(p): p.pose.position for p in run["got"][topics.PLATFORM_POSE.name]}
    assert len({stamp_ns(a.markers[0]) for a in run["got"][topics.MARKERS.name]}) > 1
    for array in run["got"][topics.MARKERS.name]:
        links = [mk for mk in array.markers if mk.ns == "links"]
        (platform,) = [mk for mk in array.markers if mk.ns == "platform"]
        assert len(links) == m.n and all(mk.header.frame_id == topics.BASE_FRAME
                                         for mk in array.markers)
        corners = np.array([[p.x, p.y] for p in platform.points])
        assert corners.shape == (3, 2)
        # The state of its own stamp (the array is refilled for each): the corners of the
        # equilateral platform lie about P, their mean is P (to rounding, 1e-12 m).
        pose = poses[stamp_ns(platform)]
        assert np.hypot(*(corners.mean(0) - [pose.x, pose.y])) < 1e-12
        # Closure: each deformed link ends at its platform corner C_i (to 1e-9 m).
        for i, mk in enumerate(links):
            tip = np.array([mk.points[-1].x, mk.points[-1].y])
            assert np.hypot(*(tip - corners[i])) < 1e-9


def test_reference_and_preview_are_the_eq22_circle(run):
    m = params.load(MANIPULATOR)
    refs = run["got"][topics.REFERENCE_POSE.name]
    assert refs, "no reference pose received"
    t = stamps(refs) / messages.NS
    xy = np.array([[r.pose.position.x, r.pose.position.y] for r in refs])
    assert np.max(np.abs(xy - reference(m, t).pos[:, :2])) < 1e-12
    for cmd in run["got"][topics.ACTUATOR_COMMAND.name]:
        times, pos, vel, acc = messages.command_samples(cmd)
        assert np.all(times % messages.sample_ns(1, RATE) == 0)  # on the sample grid
        ref = driving(m, times / messages.NS)
        assert np.max(np.abs(pos - ref[0])) < 1e-12 and np.max(np.abs(vel - ref[1])) < 1e-9
