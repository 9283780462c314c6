"""Free-running effort mode through a real process: no controller -> one warning, efforts
zero, the run completes and publishes finite states."""
from __future__ import annotations

import numpy as np

from rpr_flex_ros import topics

from .harness import assert_clean_exit, read_probe

RATE, DURATION = 1000.0, 0.05
SAMPLES = round(DURATION * RATE) + 1


def test_missing_commands_drop_the_efforts_to_zero_with_one_warning(launch, tmp_path):
    out = tmp_path / "probe.pkl"
    probe = launch("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                   f"{topics.PLATFORM_POSE.name}={SAMPLES}")
    sim = launch("simulator_node", manipulator="3rpr_prismatic", actuation="effort",
                 sync="free", duration=DURATION, real_time_factor=1.0, wait_for_subscribers=1)
    assert_clean_exit(sim)
    assert_clean_exit(probe, timeout=20)
    warnings = [line for line in sim.lines if "efforts zero" in line]
    assert len(warnings) == 1, sim.stderr
    got, _ = read_probe(out)
    joints = got[topics.JOINT_STATES.name]
    assert len(joints) == SAMPLES
    effort = np.array([j.effort for j in joints])
    assert np.all(effort == 0.0) and np.all(np.isfinite([j.position for j in joints]))
