"""The rpr-flex command line as a user runs it: files, JSON, and one-line errors (exit 2)."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from rpr_flex_ros.study import paper
from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.model import params


def rpr_flex(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_simulate_writes_a_finite_csv_with_named_columns(tmp_path):
    out = tmp_path / "run.csv"
    p = rpr_flex("simulate", "--manipulator", "2rpr", "--duration", "0.05", "--output", str(out))
    assert p.returncode == 0, p.stderr
    rows = list(csv.reader(out.open()))
    head = rows[0]
    for name in ("t_s", "x_p_m", "deviation_m", "rho_2_m", "theta_1_rad", "w_2_l_m",
                 "actuator_force_N", "actuator_torque_Nm", "platform_torque_Nm", "residual_m"):
        assert name in head
    data = np.array(rows[1:], float)
    assert data.shape == (51, len(head))  # t = k / 1000 Hz for k = 0..50
    assert np.all(np.isfinite(data))
    np.testing.assert_allclose(data[:, 0], np.arange(51) / 1000.0, atol=1e-12)


def test_compare_json_matches_the_library_study():
    p = rpr_flex("compare", "--format", "json", "--duration", "0.02")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    assert set(got) == {"1rpr", "2rpr", "3rpr"}
    ref = paper.run(0.02)
    for name in got:
        for key in ("max_deviation_mm", "mean_deviation_mm", "max_tip_deflection_mm",
                    "max_constraint_residual_m"):
            assert got[name][key] == pytest.approx(ref[name][key], rel=1e-12, abs=1e-18)


def test_workspace_plot(tmp_path):
    png = tmp_path / "ws.png"
    p = rpr_flex("workspace", "--manipulator", "3rpr", "--plot", str(png), "--resolution", "0.005")
    assert p.returncode == 0, p.stderr
    assert "R1 = 257.735 mm, R2 = 457.735 mm, R3 = 142.265 mm" in p.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, message", [
    (["--set", "link.diamter=0.01"], "unknown key 'link.diamter'"),
    (["--set", "link.length=abc"], "link.length: expected a number, got 'abc'"),
    (["--set", "link.youngs_modulus=0"], "link.youngs_modulus = 0.0 Pa is out of range"),
    (["--modes", "9"], "model.modes = 9 is out of range: must be <= 6"),
    (["--set", "trajectory.radius=0.25"], "trajectory leaves the workspace: chain "),
    (["--manipulator", "/no/such.yaml"], "neither one of 1rpr, 2rpr, 3rpr, 3rpr_prismatic nor an existing file"),
])
def test_bad_input_exits_2_with_one_line(args, message, tmp_path):
    out = tmp_path / "never.csv"
    p = rpr_flex("simulate", *args, "--duration", "0.01", "--output", str(out))
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in p.stderr
    assert not out.exists()


def test_stroke_exit_during_the_run_exits_2(tmp_path, stroke_exit_centre):
    # chain 2 of the 2-RPR placed 0.05 mm inside its stroke (see test_solver): the flexible
    # run leaves it; nothing half-written is left behind.
    x, y = stroke_exit_centre
    out = tmp_path / "run.csv"
    p = rpr_flex("simulate", "-m", "2rpr", "--set", f"trajectory.centre=[{x!r}, {y!r}]",
                 "--output", str(out))
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "chain 2 left its stroke" in p.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_simulate_closed_loop_writes_the_applied_efforts(tmp_path):
    # the CSV's efforts are the offline closed loop's, to the printed 12 digits
    out = tmp_path / "loop.csv"
    p = rpr_flex("simulate", "-m", "3rpr_prismatic", "--controller", "pd", "--duration", "0.02",
                 "--gain", "kp_rho=1e4", "--output", str(out))
    assert p.returncode == 0, p.stderr
    rows = list(csv.reader(out.open()))
    cols = [rows[0].index(f"effort_rho_{i}_N") for i in (1, 2, 3)]
    data = np.array(rows[1:], float)
    m = params.load("3rpr_prismatic")
    ref = closed_loop(m, "pd", 0.02, 1000.0, gains={"kp_rho": 1e4})
    np.testing.assert_allclose(data[:, cols], ref.effort, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("args, message", [
    (["-m", "3rpr_prismatic"], "actuation.mode = effort: the efforts come from a controller"),
    (["-m", "3rpr", "--controller", "pd"], "a controller needs actuation.mode = effort"),
    (["-m", "3rpr_prismatic", "--controller", "pd", "--gain", "kd_rho=-1"],
     "gains.kd_rho = -1.0 N s/m is out of range"),
    (["-m", "3rpr", "--set", "actuation.joints=[rho_1, rho_1]"], "named twice"),
])
def test_simulate_closed_loop_bad_input_is_one_line(args, message):
    p = rpr_flex("simulate", "--duration", "0.01", *args)
    assert p.returncode == 2
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
