"""`rpr-flex closedloop` on a short window through the real nodes: its figures are the
offline closed loop's (the in-process loop and lockstep are bit-identical to it), computed
here from the offline Result directly; the bags carry the effort commands and what drove the
run."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.control.loading import configured, gains_record
from rpr_flex_ros.control.plugin import Sensors
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params
from rpr_flex_ros.ros_env import ros_env

DURATION, STOP, SPAN, RATE = 0.04, 0.015, 0.01, 1000.0  # s, s, s, Hz
# serial and conventional parallel, in process (the default); one through controller_node
CASES = [("1rpr", "tip", "in-process"), ("3rpr_prismatic", "pd", "in-process"),
         ("2rpr", "tip", "lockstep")]
# the bag holds the offline run's float64 samples; the figures of the two differ only by
# summation order: 1e-12 m is far below any physical effect and far above rounding (1e-18)
TOL = 1e-12


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("closedloop")
    env = ros_env(log_dir=out / "log")
    argv = [sys.executable, "-m", "rpr_flex_ros.cli", "closedloop", "--output", str(out),
            "--duration", str(DURATION), "--stop-time", str(STOP), "--stop-duration", str(SPAN)]
    for name, law, loop in CASES:  # one invocation per case keeps the argument parsing simple
        loop_args = [] if loop == "in-process" else ["--loop", loop]
        p = subprocess.run(argv + ["--manipulators", name, "--laws", law, *loop_args], env=env,
                           cwd=out, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-3000:]
        (out / f"{name}_{law}.json").write_text((out / "results.json").read_text())
    return out


def offline(name, law):
    m = params.load(name, {"actuation.mode": "effort", "trajectory.stop_time": STOP,
                           "trajectory.stop_duration": SPAN})
    return m, closed_loop(m, law, DURATION, RATE)


@pytest.mark.parametrize("name, law, loop", CASES)
def test_figures_are_the_offline_closed_loops(study, name, law, loop):
    (row,) = json.loads((study / f"{name}_{law}.json").read_text())["runs"]
    m, res = offline(name, law)
    dev, tip = res.deviation, np.abs(res.tip_deflection).max(axis=1)
    paper = res.t <= 0.1 + 1e-9  # the paper's window covers the whole short run
    rest = res.t >= STOP + SPAN - 1e-9
    whole = row["whole"]
    assert row["samples_missing"] == 0
    assert whole["max_deviation_mm"] * 1e-3 == pytest.approx(dev.max(), abs=TOL)
    assert row["paper"]["max_deviation_mm"] * 1e-3 == pytest.approx(dev[paper].max(), abs=TOL)
    assert whole["max_tip_deflection_mm"] * 1e-3 == pytest.approx(tip.max(), abs=TOL)
    assert whole["residual_window_s"] == pytest.approx([STOP + SPAN, DURATION], abs=1e-9)
    assert whole["residual_peak_deviation_mm"] * 1e-3 == pytest.approx(dev[rest].max(),
                                                                        abs=TOL)
    rms = np.sqrt(np.trapezoid(dev[rest] ** 2, res.t[rest]) / (DURATION - STOP - SPAN))
    assert whole["residual_rms_deviation_mm"] * 1e-3 == pytest.approx(rms, abs=TOL)
    assert whole["residual_peak_tip_mm"] * 1e-3 == pytest.approx(tip[rest].max(), abs=TOL)
    for k, joint in enumerate(m.actuated):  # N or N m: 1e-9 of ~100 N is rounding too
        assert whole["peak_effort"][joint] == pytest.approx(np.abs(res.effort[:, k]).max(),
                                                            abs=1e-9)


@pytest.mark.parametrize("name, law, loop", CASES)
def test_bag_records_the_commands_and_what_drove_the_run(study, name, law, loop):
    m, res = offline(name, law)
    with Bag(study / f"{name}_{law}.mcap") as bag:
        control = bag.control()
        parameters = bag.package()["parameters"]
        commands = [ros for _, ros in bag.decoded([topics.EFFORT_COMMAND.name])]
    assert control["sync"] == loop and control["law"] == law
    assert control["gains"] == gains_record(law)
    assert parameters["actuation"]["mode"] == "effort"
    assert parameters["trajectory"]["stop_time"] == STOP
    # the command stamped t_k is held over [t_k, t_k+1]: the offline effort of row k + 1
    # (none reaches its limit in these short runs: the command is the effort applied)
    got = np.array([[dict(zip(c.name, c.effort))[j] for j in m.actuated] for c in commands])
    np.testing.assert_array_equal(got[:len(res.t) - 1], res.effort[1:])
    if loop == "in-process":  # every applied command, no more
        assert len(commands) == len(res.t) - 1
    else:  # controller_node answers the final state too (the law on it, never applied)
        assert len(commands) == len(res.t)
        plugin = configured(m, law, rate=RATE)
        last = plugin.update(res.t[-1], Sensors(m)(np.concatenate([res.x[-1], res.xd[-1]])))
        np.testing.assert_array_equal(got[-1], last)


def test_analyze_reports_actuation_law_gains_and_residual(study):
    env = ros_env(log_dir=study / "log")
    p = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "analyze",
                        str(study / "1rpr_tip.mcap")], env=env, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert "actuation effort on rho_1, theta_1, phi_p" in p.stdout
    assert "sync in-process, law tip" in p.stdout and "kp_rho 20000" in p.stdout
    assert "residual RMS dev" in p.stdout
