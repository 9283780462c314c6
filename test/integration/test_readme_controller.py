"""The own-controller example of docs/ros.md (the rclpy node under "Driving the simulator
from your own controller"), run as it is printed against simulator_node in lockstep: it must
drive the loop to the end, and the efforts applied are the example's law of the state
before (lockstep: the effort field at t_k is the command that answered t_k-1)."""
from __future__ import annotations

import re
import sys

from rpr_flex_ros import topics

from .harness import ROOT, Launcher, Proc, assert_clean_exit, read_probe, stamp_ns

RATE, DURATION = 1000.0, 0.02
SAMPLES = round(RATE * DURATION) + 1


def readme_controller() -> str:
    text = (ROOT / "docs" / "ros.md").read_text()
    section = text.split("### Driving the simulator from your own controller", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_controller_drives_a_lockstep_run(tmp_path):
    code = readme_controller()
    assert len(code.strip().splitlines()) <= 25  # the issue asks for a ~20-line example
    script = tmp_path / "my_controller.py"
    script.write_text(code)
    launcher = Launcher(tmp_path / "roslog")
    try:
        out = tmp_path / "probe.pkl"
        probe = launcher.start("probe", str(out), f"{topics.JOINT_STATES.name}={SAMPLES}",
                               f"{topics.PLATFORM_POSE.name}={SAMPLES}")
        mine = Proc([sys.executable, str(script)], launcher.env)
        launcher.procs.append(mine)
        sim = launcher.start("simulator_node", manipulator="3rpr", actuation="effort",
                             sync="lockstep", duration=DURATION, wait_for_subscribers=1,
                             peer_timeout=30.0)
        assert_clean_exit(sim)
        assert_clean_exit(probe, timeout=20)
        assert mine.popen.poll() is None, mine.stderr  # still answering: it was never stuck
    finally:
        launcher.close()
    joints = read_probe(out)[0][topics.JOINT_STATES.name]
    assert [stamp_ns(j) for j in joints] == [round(k * 1e9 / RATE) for k in range(SAMPLES)]
    rho = [j.position[0] for j in joints]
    applied = [j.effort[0] for j in joints]
    # the example's law, computed here as it computes it (Python floats: exact)
    assert applied[1:] == [2e4 * (0.1083 - q) for q in rho[:-1]]
