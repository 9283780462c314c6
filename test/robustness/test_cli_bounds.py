"""Issue 11, class 5: every request is bounded before work starts, and NaN, infinities and
nonsense in any option end in exit 2 with one line that names the value and the limit.

Each case runs as a user runs it (a process), under a 3 GB address-space limit and a time
limit (cli_child), so a request that allocates or works before checking fails here instead
of passing slowly: with the limit, the MemoryError of `--duration 1e9` becomes a traceback."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from cli_child import assert_refused, rpr_flex

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "bags" / "3rpr.mcap"


@pytest.mark.parametrize("args, fragments", [
    # samples held in memory: refused with the number and the limit (nothing streams)
    (["simulate", "--duration", "1e9"], ["1e+12 output samples", "limit of 1e+06"]),
    (["simulate", "--rate", "1e9"], ["1e+08 output samples", "limit of 1e+06"]),
    (["compare", "--duration", "1e9"], ["1rpr:", "limit of 1e+06"]),
    (["simulate", "--rate", "inf"], ["--rate", "inf is not a finite number"]),
    (["simulate", "--rate", "nan"], ["--rate", "nan is not a finite number"]),
    (["simulate", "--rate", "0"], ["--rate", "must be > 0 Hz"]),
    (["simulate", "--duration", "-1"], ["--duration", "must be > 0 s"]),
    (["simulate", "--duration", "nan"], ["--duration", "not a finite number"]),
    (["simulate", "-o", ""], ["--output", "empty path"]),
    (["compare", "--duration", "nan"], ["--duration", "not a finite number"]),
    (["workspace", "--orientation", "nan"], ["--orientation", "not a finite number"]),
    (["workspace", "--resolution", "0"], ["--resolution", "must be > 0 m"]),
    (["workspace", "--resolution", "-1"], ["--resolution", "must be > 0 m"]),
    (["workspace", "--resolution", "1e-7"], ["grid points", "limit of 4e+06"]),
    (["workspace", "--plot", "x.txt"], ["--plot", "unknown image extension '.txt'"]),
    (["modes", "--pose", "nan", "0", "0"], ["--pose", "nan is not a finite number"]),
    (["modes", "--count", "-3"], ["--count", "must be >= 1"]),
    (["replay", BAG, "--wait-for-subscribers", "-1"], ["--wait-for-subscribers", ">= 0"]),
    (["replay", BAG, "--rate", "inf"], ["--rate", "not a finite number"]),
    (["analyze", BAG, "--window", "-1"], ["--window", "must be > 0 s"]),
    (["analyze", BAG, "--window", "nan"], ["--window", "not a finite number"]),
    (["analyze", BAG, "--window", "1e9"], ["--window 1e+09 s exceeds the recording",
                                          "t = 0.1 s"]),
    (["analyze", BAG, "--plots", ""], ["--plots", "empty path"]),
    (["bag", "check", BAG, "-o", ""], ["--output", "empty path"]),
    (["sweep", "SPEC.yaml", "--workers", "100000"], ["--workers = 100000", "out of range"]),
    (["sweep", "SPEC.yaml", "--workers", "0"], ["--workers", "must be >= 1"]),
    (["sweep", "SPEC.yaml", "--scheduler", "not a url"], ["--scheduler",
                                                          "not a scheduler address"]),
    (["sweep-report", "out", "-o", ""], ["--output", "empty path"]),
    (["demo", "--real-time-factor", "nan"], ["--real-time-factor", "not a finite number"]),
    (["demo", "--real-time-factor", "1e4"], ["--real-time-factor", "must be <= 1000"]),
    (["closedloop", "--stop-time", "0.6"], ["--stop-time 0.6 s", "--duration 0.5 s"]),
    (["closedloop", "--stop-duration", "0"], ["--stop-duration", "must be > 0 s"]),
    (["closedloop", "--duration", "nan"], ["--duration", "not a finite number"]),
    # physical nonsense named at load time, not "KKT system became singular" after the start
    (["simulate", "--set", "link.youngs_modulus=1e308"], ["link.youngs_modulus = 1e+308 Pa",
                                                          "must be <= 1e+13 Pa"]),
    # each in its range, together out of the model's: a derived quantity names them
    (["simulate", "--set", "link.youngs_modulus=1e13", "--set", "link.length=0.001"],
     ["link.youngs_modulus = 1e+13 Pa", "exceeds the limit 1e+06 Hz"]),
    (["simulate", "--set", "link.diameter=1e-300"], ["link.diameter = 1e-300 m",
                                                     "not representable"]),
    (["simulate", "--set", "link.diameter=1e-100"], ["link.diameter = 1e-100 m"]),
    (["compare", "--set", "link.density=1e300"], ["1rpr:", "link.density = 1e+300"]),
    (["simulate", "--set", "platform.mass=1e-200"], ["platform.mass = 1e-200 kg"]),
])
def test_bad_request_is_refused_in_one_line(args, fragments, tmp_path):
    if args[0] == "sweep":  # a valid SPEC, so only the option is wrong
        shutil.copy(REPO / "msg_config" / "studies" / "frequency.yaml", tmp_path / "SPEC.yaml")
    assert_refused(rpr_flex(*args, cwd=tmp_path), *fragments)
    assert not any(tmp_path.glob("*.part"))


def _spec(tmp_path, axes, **extra) -> Path:
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump({"manipulators": ["1rpr", "2rpr"], "duration": 0.01,
                                    "rate": 1000, "axes": axes, **extra}))
    return path


@pytest.mark.parametrize("axes, extra, fragments", [
    # two 1000-value axes: 2 x 1000 x 1000 points, refused before a point is expanded
    ({"platform.mass": {"start": 0.1, "stop": 100.0, "step": 0.1},
      "trajectory.frequency": {"start": 1, "stop": 1000, "step": 1}}, {},
     ["2 x 1000 x 1000 = 2000000 points", "limit of 100000"]),
    ({"platform.mass": {"start": 0.1, "stop": 1.0, "step": 1e-12}}, {},
     ["9e+11 values", "limit of 100000"]),
    ({"platform.mass": [0.5]}, {"rate": 1e12}, ["output samples", "limit of 1e+06"]),
])
def test_sweep_grid_is_bounded_before_expansion(tmp_path, axes, extra, fragments):
    assert_refused(rpr_flex("sweep", _spec(tmp_path, axes, **extra), "-o", tmp_path / "out",
                            cwd=tmp_path, timeout=60), *fragments)
    assert not (tmp_path / "out").exists()


def test_corrupt_results_are_named_on_resume_and_report(tmp_path):
    spec = tmp_path / "tiny.yaml"
    spec.write_text(json.dumps({"manipulators": ["1rpr"], "duration": 0.01, "rate": 1000,
                                "axes": {"platform.mass": [0.5]}}))
    out = tmp_path / "out"
    p = rpr_flex("sweep", spec, "-o", out, "--workers", "1", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    results = out / "results.parquet"
    data = bytearray(results.read_bytes())
    data[len(data) // 2:] = b"\0" * (len(data) - len(data) // 2)  # footer and half the data
    results.write_bytes(bytes(data))
    message = f"{results}: not a readable Parquet file"
    # the sweep's first line says what it is about to do (its SPEC is valid), then the error
    assert_refused(rpr_flex("sweep", spec, "-o", out, "--resume", "--quiet", cwd=tmp_path),
                   message, preamble=1)
    assert_refused(rpr_flex("sweep-report", out, cwd=tmp_path), message)


def test_demo_output_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "FILE"
    target.write_text("keep me")
    assert_refused(rpr_flex("demo", "--output", target, cwd=tmp_path), "is not a directory")
    assert target.read_text() == "keep me"


def test_closed_stdout_is_quiet():
    # `rpr-flex bag check X | head -2`: the reader leaves. Made certain here by a pipe whose
    # reading end is closed before the command writes: no BrokenPipeError traceback.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        p = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "bag", "check", str(BAG),
                            "--no-recover"], stdout=write_end, stderr=subprocess.PIPE,
                           text=True, timeout=60)
    finally:
        os.close(write_end)
    assert p.stderr == ""
    assert p.returncode == 141  # 128 + SIGPIPE, as a shell reports other tools in a pipe


def test_sampled_limits_are_checked_in_the_library_too():
    # One place for each limit: the model refuses what the CLI refuses (nodes, sweeps).
    from rpr_flex_ros.errors import IntegrationError, ParameterError
    from rpr_flex_ros.model import params
    from rpr_flex_ros.model.kinematics import workspace_grid
    from rpr_flex_ros.model.solver import MAX_SAMPLES, time_grid
    assert len(time_grid(MAX_SAMPLES / 1000.0, 1000.0)) == MAX_SAMPLES + 1  # the limit itself
    with pytest.raises(IntegrationError, match="above the limit"):
        time_grid(MAX_SAMPLES / 1000.0 + 0.01, 1000.0)
    with pytest.raises(IntegrationError, match="finite number"):
        time_grid(0.1, float("inf"))
    with pytest.raises(ParameterError, match="finite number > 0"):
        workspace_grid(params.load("3rpr"), 0.0, float("nan"))
