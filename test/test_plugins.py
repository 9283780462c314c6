"""The controller plugin contract offline: loading by entry point and by module:Class, the
guarded runner against hostile plugins, the state a plugin reads, initial_state, and the
example package's plugin as its README prints it."""
from __future__ import annotations

import logging
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros.control import laws, loading
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.control.plugin import JOINTS, Description, Plugin, Sensors
from rpr_flex_ros.control.runner import Runner
from rpr_flex_ros.errors import ControllerError, ParameterError
from rpr_flex_ros.model import params, solver
from rpr_flex_ros.model.layout import Layout
from rpr_flex_ros.model.trajectory import Plan

ROOT = Path(__file__).resolve().parents[1]
HOSTILE = ROOT / "test" / "control_plugins"
EXAMPLE = ROOT / "examples" / "rpr_hold_controller"


@pytest.fixture
def hostile(monkeypatch):
    monkeypatch.syspath_prepend(str(HOSTILE))


def effort_model(name="3rpr", **overrides):
    return params.load(name, {"actuation.mode": "effort", **overrides})


def test_the_plugin_modules_never_import_rclpy():
    code = ("import sys; from rpr_flex_ros.control import plugin, loading, runner, loop; "
            "from rpr_flex_ros.model import params; "
            "loop.closed_loop(params.load('1rpr', {'actuation.mode': 'effort'}), 'tip', "
            "0.002, 1000.0); print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pd_and_tip_are_found_by_entry_point_and_by_module_class():
    assert {"pd", "tip"} <= set(loading.installed())
    assert loading.find("pd") is loading.find("rpr_flex_ros.control.laws:Pd") is laws.Pd
    assert loading.find("tip") is laws.Tip
    assert laws.Pd.reads == {JOINTS} and laws.Tip.reads == {"joints", "tips"}


@pytest.mark.parametrize("name, message", [
    ("lqr", "controller 'lqr' is not installed (installed: "),
    ("", "controller '': give an installed name"),
    ("no_such_module:Law", "controller no_such_module:Law: import failed "
                           "(ModuleNotFoundError: No module named 'no_such_module')"),
    ("broken_import:Law", "controller broken_import:Law: import failed (ImportError: this "
                          "module needs a driver that is not installed)"),
    ("hostile:Missing", "controller hostile:Missing: import failed (AttributeError: "),
    ("hostile:NotAPlugin", "controller hostile:NotAPlugin is not a controller plugin: "),
    ("hostile:FAIR_S", "0.0025 is not a subclass of rpr_flex_ros.control.plugin.Plugin"),
    ("os:path", "is not a subclass of rpr_flex_ros.control.plugin.Plugin"),
])
def test_a_bad_controller_name_is_one_line(hostile, name, message):
    with pytest.raises(ControllerError) as err:
        loading.configured(effort_model(), name, rate=1000.0)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_failed_import_leaves_its_traceback_at_debug_level(hostile, caplog):
    with caplog.at_level(logging.DEBUG, logger="rpr_flex_ros.control.loading"):
        with pytest.raises(ControllerError):
            loading.find("broken_import:Law")
    assert "Traceback" in caplog.text and "broken_import.py" in caplog.text


def test_gains_are_the_plugins_own_and_checked():
    record = loading.gains_record("tip", {"alpha": 0.25})
    assert record["alpha"] == 0.25 and record["kp_rho"] == laws.PdGains().kp_rho
    assert "alpha" not in loading.gains_record("pd")
    with pytest.raises(ParameterError, match=r"gains.beta = 2.0 is out of range: must be <= 1$"):
        loading.gains_record("tip", {"beta": 2.0})


def run_hostile(name, duration=0.01, **kwargs):
    return closed_loop(effort_model(), f"hostile:{name}", duration, 1000.0, **kwargs)


@pytest.mark.parametrize("name, message", [
    ("Raises", "controller hostile:Raises: update at t = 0.003 s raised ZeroDivisionError: "
               "the plugin divided by zero"),
    ("ReturnsNan", "controller hostile:ReturnsNan: update at t = 0.003 s returned rho_1 = nan: "
                   "efforts must be finite"),
    ("WrongLength", "update at t = 0.003 s returned 2 value(s) of shape (2,), expected 3 "
                    "efforts (rho_1, theta_1, phi_p)"),
    ("NotNumbers", "update at t = 0.003 s raised ValueError: could not convert string"),
    ("Exits", "update at t = 0.003 s raised SystemExit: 0"),
    ("BadConfigure", "controller hostile:BadConfigure: configure failed (RuntimeError: no "
                     "hardware here)"),
])
def test_a_hostile_plugin_is_one_line_naming_it_and_the_sample(hostile, name, message):
    with pytest.raises(ControllerError) as err:
        run_hostile(name)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_cli_says_a_hostile_plugin_in_one_line_and_its_traceback_with_debug():
    env = {"PYTHONPATH": str(HOSTILE), "PATH": "/usr/bin:/bin"}
    base = [sys.executable, "-m", "rpr_flex_ros.cli", "simulate", "-m", "1rpr", "--set",
            "actuation.mode=effort", "--controller", "hostile:Raises", "--duration", "0.01"]
    quiet = subprocess.run(base, capture_output=True, text=True, env=env, timeout=120)
    assert quiet.returncode == 2 and quiet.stderr.count("\n") == 1, quiet.stderr
    assert quiet.stderr.startswith("rpr-flex simulate: error: controller hostile:Raises: ")
    loud = subprocess.run(base + ["--debug"], capture_output=True, text=True, env=env,
                          timeout=120)
    assert loud.returncode == 2 and "Traceback" in loud.stderr and "hostile.py" in loud.stderr


def test_the_watchdog_ends_an_update_that_never_returns():
    # in-process: the watchdog thread calls expire (here: records, then lets the update go)
    said, release = [], threading.Event()

    class Waits(Plugin):
        def update(self, t, state):
            release.wait(30.0)
            return [0.0, 0.0, 0.0]
    m = effort_model("1rpr")
    plugin = Waits()
    plugin.configure(Description(m, 1000.0, Plan(m)), None)
    runner = Runner(plugin, "Waits", timeout=0.2,
                    expire=lambda msg: (said.append(msg), release.set()))
    start = time.monotonic()
    runner(0.0, Sensors(m)(solver.Simulation(m).y))
    assert 0.2 <= time.monotonic() - start < 5.0
    assert said == ["controller Waits: update at t = 0 s has not returned after 0.2 s "
                    "(update timeout): the run ends here"]
    runner.close()


def test_the_cli_ends_a_hanging_plugin_with_one_line():
    env = {"PYTHONPATH": str(HOSTILE), "PATH": "/usr/bin:/bin"}
    p = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "simulate", "-m", "1rpr",
                        "--set", "actuation.mode=effort", "--controller", "hostile:Hangs",
                        "--duration", "0.01", "--update-timeout", "1"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 2
    assert p.stderr.splitlines()[-1] == (
        "rpr-flex simulate: error: controller hostile:Hangs: update at t = 0.003 s has not "
        "returned after 1 s (update timeout): the run ends here")


def test_latency_and_deadline_figures(hostile, caplog):
    # Slow sleeps 2 sample periods per update: every update misses, and once the last
    # second of updates took longer than that second it is said, once, with the ratio
    m = effort_model("1rpr")
    plugin = loading.find("hostile:Slow")()
    plugin.configure(Description(m, 200.0, Plan(m)), None)
    runner = Runner(plugin, "hostile:Slow", log=logging.getLogger("test.slow"))
    state = Sensors(m, plugin.reads)(solver.Simulation(m).y)
    with caplog.at_level(logging.WARNING, logger="test.slow"):
        for k in range(250):
            runner(k / 200.0, state)
    f = runner.figures()
    assert f["updates"] == 250 and f["deadline_misses"] == 250
    assert 10.0 <= f["latency_median_ms"] <= f["latency_p99_ms"] <= f["latency_worst_ms"]
    [line] = [r.message for r in caplog.records]
    assert "its last 200 updates (to t = 0.995 s)" in line and "cannot run in real time" in line
    ratio = float(re.search(r"ms each on average, (\S+) times", line).group(1))
    assert 2.0 <= ratio < 10.0  # sleep(10 ms) per 5 ms sample: at least 2
    runner.close()


def test_a_plugin_reads_what_the_simulator_would_publish(hostile):
    # ReadsAll keeps every State: joints, tips and modes equal the model's coordinates,
    # named as /rpr/joint_states, /rpr/tip_deflection and /rpr/modal_states name them
    m = effort_model("2rpr")
    plugin = loading.configured(m, "hostile:ReadsAll", rate=1000.0)
    sim = solver.Simulation(m)
    state = Sensors(m, plugin.reads)(sim.y)
    lay, half = Layout(m.n, m.r), len(sim.y) // 2
    assert state.joints.names == ("rho_1", "rho_2", "theta_1", "theta_2", "phi_p")
    assert state.joints["rho_2"] == (sim.y[lay.rho(1)], sim.y[half + lay.rho(1)])
    assert state.tips.names == ("link_1", "link_2")
    assert state.modes.names[:2] == ("eta_1_1", "eta_1_2") and len(state.modes.names) == 2 * m.r
    np.testing.assert_array_equal(state.modes.position, sim.y[lay.flexible])
    assert Sensors(m, {JOINTS})(sim.y).tips is None  # not read, not made


def test_initial_state_rest_starts_still_and_stays_still_without_effort():
    moving = solver.Simulation(effort_model())
    m = effort_model(**{"actuation.initial_state": "rest"})
    still = solver.Simulation(m)
    half = len(still.y) // 2
    np.testing.assert_array_equal(still.y[:half], moving.y[:half])  # the same start pose
    assert np.abs(moving.y[half:]).max() > 0.1 and not still.y[half:].any()
    # no load, no effort: Newton says it stays (to the integrator's rounding)
    row = still.advance(0.05, effort=np.zeros(3))
    assert np.abs(row.x[0] - still.y[:half][None]).max() < 1e-12
    with pytest.raises(ParameterError, match="actuation.initial_state = 'still' is not one of"):
        effort_model(**{"actuation.initial_state": "still"})
    # a prescribed run starts on its drive whatever the key says
    prescribed = params.load("3rpr", {"actuation.initial_state": "rest"})
    np.testing.assert_array_equal(solver.Simulation(prescribed).y,
                                  solver.Simulation(params.load("3rpr")).y)


# ---------------------------------------------------------------- the example package

def printed_block() -> str:
    """The example's code block as its README prints it (the README section the lead
    moves into the project README; the test then reads it there)."""
    text = (EXAMPLE / "README.md").read_text()
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


def test_the_printed_example_is_the_package_module():
    assert printed_block() == (EXAMPLE / "rpr_hold_controller" / "hold.py").read_text()
    assert len(printed_block().splitlines()) <= 25


def test_the_printed_example_runs_by_module_class(tmp_path, monkeypatch):
    # the block written as a module of its own, found by module:Class: from rest it holds
    # the robot still to the end; from the moving reference it cannot (as the README says)
    (tmp_path / "my_hold.py").write_text(printed_block())
    monkeypatch.syspath_prepend(str(tmp_path))
    m = effort_model(**{"actuation.initial_state": "rest"})
    res = closed_loop(m, "my_hold:Hold", 0.5, 1000.0, gains={"kp": 1e4})
    assert len(res.t) == 501 and not res.effort.any()
    assert np.ptp(res.x[:, 0]) == 0.0  # rho_1 never moved
    with pytest.raises(Exception, match="left its stroke"):
        closed_loop(effort_model(), "my_hold:Hold", 0.5, 1000.0)
