"""Load: paced at real time, 1 kHz for 10 s of sim time, to a subscriber in another process
over reliable QoS; every message of every simulator topic is counted (nothing may be lost)."""
from __future__ import annotations

import re

import numpy as np

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages

from .harness import assert_clean_exit, read_probe, stamp_ns

RATE, DURATION = 1000.0, 10.0
SAMPLES = round(RATE * DURATION) + 1
MARKER_EVERY = 20  # default marker_rate 50 Hz
STATE = (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES, topics.TIP_DEFLECTION,
         topics.PLATFORM_POSE)


def test_paced_run_loses_no_message(launch, tmp_path):
    out = tmp_path / "probe.pkl"
    expect = {t.name: SAMPLES for t in STATE}
    expect[topics.MARKERS.name] = (SAMPLES - 1) // MARKER_EVERY + 1
    expect[topics.REFERENCE_POSE.name] = 0
    # 1-RPR: the model steps it at about 1.4 k samples/s here, so real time is reachable.
    traj = launch("trajectory_node", manipulator="1rpr")
    probe = launch("probe", str(out), *(f"{k}={v}" for k, v in expect.items()))
    sim = launch("simulator_node", manipulator="1rpr", duration=DURATION, real_time_factor=1.0,
                 wait_for_subscribers=1)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    traj.signal()
    assert_clean_exit(traj)
    got, _ = read_probe(out)
    grid = np.array([messages.sample_ns(k, RATE) for k in range(SAMPLES)])
    for t in STATE:
        assert np.array_equal([stamp_ns(m) for m in got[t.name]], grid), t.name
    markers = got[topics.MARKERS.name]
    assert np.array_equal([stamp_ns(a.markers[0]) for a in markers], grid[::MARKER_EVERY])
    rtf = float(re.search(r"wall: real-time factor ([0-9.]+)", sim.stderr).group(1))
    print(f"\nload: {SAMPLES} samples per topic, 0 lost; achieved real-time factor {rtf:.3f}; "
          f"reference poses received {len(got[topics.REFERENCE_POSE.name])}")
    # Paced at 1: never faster than real time (a slower run is the machine, not a loss).
    assert rtf <= 1.0 + 1e-3
