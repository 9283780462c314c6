"""Sweeps: a sweep point is exactly a separate run; Dask equals the local pool; a killed
sweep resumes without recomputing; bad SPECs fail before work; failures are recorded."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from rpr_flex_ros import cli
from rpr_flex_ros.errors import ParameterError, RprFlexError, WorkspaceError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.study.paper import result_metrics
from rpr_flex_ros.sweep import report, runner, spec as spec_mod
from rpr_flex_ros.sweep.store import RESULTS, read_table
from rpr_flex_ros.sweep.task import RUN_METRICS

# 2 x 2 on the 1-RPR: frequency below/at the paper's, payload light/nominal.
GRID = {"name": "grid", "manipulators": ["1rpr"], "duration": 0.05, "rate": 2000,
        "axes": {"trajectory.frequency": [4, 10], "platform.mass": [0.3, 0.5094586]}}


def write_spec(tmp_path, data, name="spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


def test_2x2_sweep_equals_four_separate_runs(tmp_path):
    # Same parameters, same kernel, same grid: every metric must agree bit for bit, and the
    # `rpr-flex simulate` CSV (12 significant digits) must agree to its printed precision.
    spec = spec_mod.load(write_spec(tmp_path, GRID))
    summary = runner.run(spec, tmp_path / "out", workers=1, progress=False)
    rows = read_table(tmp_path / "out").to_pylist()
    assert summary["computed"] == 4 and len(rows) == 4
    for row in rows:
        overrides = {"trajectory.frequency": row["trajectory.frequency"],
                     "platform.mass": row["platform.mass"]}
        figures = result_metrics(simulate(params.load("1rpr", overrides), 0.05, 2000), 0.05)
        for name in RUN_METRICS:
            assert row[name] == figures[name], name
        csv = tmp_path / f"run{row['point']}.csv"
        assert cli.main(["simulate", "-m", "1rpr", "--duration", "0.05", "--rate", "2000",
                         "-o", str(csv)] + [a for k, v in overrides.items()
                                            for a in ("--set", f"{k}={v!r}")]) == 0
        with open(csv) as fh:
            column = fh.readline().strip().split(",").index("deviation_m")
        deviation = np.loadtxt(csv, delimiter=",", skiprows=1)[:, column]
        assert deviation.max() * 1e3 == pytest.approx(row["max_deviation_mm"], rel=1e-11)


@pytest.mark.slow  # a Dask local cluster
def test_dask_local_cluster_equals_local_pool(tmp_path):
    # The task function is the same on both backends and deterministic: identical tables.
    from distributed import LocalCluster
    spec = spec_mod.load(write_spec(tmp_path, {**GRID, "manipulators": ["1rpr", "3rpr"]}))
    local = runner.run(spec, tmp_path / "pool", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        dask = runner.run(spec, tmp_path / "dask", scheduler=cluster.scheduler_address,
                          progress=False)
    assert local["backend"] == "pool of 2" and dask["backend"].startswith("dask tcp://127.0.0.1")
    assert dask["computed"] == local["computed"] == 8
    assert read_table(tmp_path / "dask").equals(read_table(tmp_path / "pool"))


# The kill window is made, not hoped for: in the sweep process, every finished row is flushed
# at once (FLUSH_SECONDS = 0) and the point after the first KILL_AFTER blocks until it is killed,
# so the kill always lands mid-sweep however fast the machine computes.
KILL_AFTER = 10
BLOCKING_SWEEP = f"""
import sys, time
from rpr_flex_ros import cli
from rpr_flex_ros.sweep import runner
real, done = runner.evaluate, []
def evaluate(task):
    while len(done) == {KILL_AFTER}:
        time.sleep(1)
    done.append(task)
    return real(task)
runner.evaluate, runner.FLUSH_SECONDS = evaluate, 0.0
sys.exit(cli.main(sys.argv[1:]))
"""


def _stored_rows(parts: Path) -> dict:
    # parts are written whole and renamed into place, so any file that matches is complete
    return {r["key"]: r for f in parts.glob("part-*.parquet") for r in pq.read_table(f).to_pylist()}


@pytest.mark.slow  # a sweep of 77 points, run twice
def test_killed_sweep_resumes_without_recomputing(tmp_path):
    data = {**GRID, "name": "kill", "duration": 0.2, "rate": 5000, "manipulators": ["1rpr"],
            "axes": {"trajectory.frequency": {"start": 1, "stop": 20, "step": 0.25}}}
    path = write_spec(tmp_path, data)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", BLOCKING_SWEEP, "sweep", str(path),
                             "--output", str(out), "--workers", "1", "--quiet"],
                            start_new_session=True, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(_stored_rows(out / "parts")) < KILL_AFTER and time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep process ended before it was killed"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / RESULTS).exists()
    spec = spec_mod.load(path)
    before = _stored_rows(out / "parts")
    assert len(before) == KILL_AFTER and len(spec.points) == 77
    resumed = runner.run(spec, out, workers=1, resume=True, progress=False)
    assert set(resumed["computed_keys"]).isdisjoint(before)
    assert resumed["computed"] == len(spec.points) - len(before)
    fresh = runner.run(spec, tmp_path / "fresh", workers=1, progress=False)
    assert fresh["computed"] == 77
    assert read_table(out).equals(read_table(tmp_path / "fresh"))
    again = runner.run(spec, out, workers=1, resume=True, progress=False)
    assert again["computed"] == 0 and again["rows"] == 77


@pytest.mark.parametrize("change, error, words", [
    ({"axes": {"trajectory.frequncy": [4]}}, ParameterError, "unknown key 'trajectory.frequncy'"),
    ({"axes": {"platform.mass": []}}, ParameterError, "axis 'platform.mass' is empty"),
    ({"axes": {"trajectory.centre": [[0.3, 0.3]]}}, WorkspaceError, "leaves the workspace"),
    ({"axes": {"link.diameter": [-0.01]}}, ParameterError, "link.diameter = -0.01 m is out of range"),
    ({"metrics": ["max_deviation_m"]}, ParameterError, "= 'max_deviation_m' is not one of: "),
    ({"window": 0.2}, ParameterError, "window = 0.2 s exceeds duration = 0.05 s"),
    ({"manipulator": ["1rpr"]}, ParameterError, "unknown key 'manipulator'"),
])
def test_bad_spec_fails_before_any_work(tmp_path, capsys, change, error, words):
    path = write_spec(tmp_path, {**GRID, **change})
    with pytest.raises(error, match=words):
        spec_mod.load(path)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not out.exists()  # nothing was started, not even the output directory


def test_failed_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    # At 20 Hz the 3-RPR's passive chain 2 is pushed past rho = l by the link's deflection
    # (its first natural frequency is 23.9 Hz); at 4 Hz it tracks to about a millimetre.
    data = {**GRID, "manipulators": ["3rpr"], "axes": {"trajectory.frequency": [20, 4]}}
    runner.run(spec_mod.load(write_spec(tmp_path, data)), tmp_path / "out", workers=1,
               progress=False)
    failed, ok = read_table(tmp_path / "out").to_pylist()
    assert failed["status"] == "failed" and failed["max_deviation_mm"] is None
    assert "chain 2 left its stroke" in failed["reason"]
    assert failed["first_natural_frequency_Hz"] == pytest.approx(23.85, abs=0.01)
    assert ok["status"] == "ok" and ok["reason"] is None
    assert 0.5 < ok["max_deviation_mm"] < 2.0


def test_existing_results_need_resume(tmp_path):
    spec = spec_mod.load(write_spec(tmp_path, {**GRID, "axes": {"trajectory.frequency": [4]}}))
    runner.run(spec, tmp_path / "out", workers=1, progress=False)
    with pytest.raises(RprFlexError, match="already holds 1 sweep rows: pass --resume"):
        runner.run(spec, tmp_path / "out", workers=1, progress=False)
    other = spec_mod.load(write_spec(tmp_path, {**GRID, "axes": {"trajectory.frequency": [5]}}))
    with pytest.raises(RprFlexError, match="holds points of another SPEC"):
        runner.run(other, tmp_path / "out", workers=1, resume=True, progress=False)


def test_workspace_axis_keeps_only_centres_inside_the_common_workspace(tmp_path):
    # The 3-RPR's reachable region at phi_p = pi/4 spans about 220 mm x 208 mm; a 30 mm
    # circle fits around a 60 mm grid's centres near O, and each accepted centre must pass
    # the model's own workspace check for every manipulator (validated again per point).
    data = {**GRID, "manipulators": ["1rpr", "3rpr"],
            "axes": {"trajectory.centre": {"workspace_spacing": 0.06}}}
    spec = spec_mod.load(write_spec(tmp_path, data))
    centres = spec.axes["trajectory.centre"]
    assert 3 <= len(centres) <= 12
    assert all(np.hypot(*c) < 0.12 for c in centres)
    assert len(spec.points) == 2 * len(centres)


def test_crossovers_interpolate_where_the_ratio_passes_one():
    # 1.18 -> 0.998 crosses at 10 + 0.18 / 0.182; 0.998 -> 1.002 at 11.5; None breaks a pair.
    got = report.crossovers([10, 11, 12, 13], [1.18, 0.998, 1.002, None])
    assert got == pytest.approx([10 + 0.18 / 0.182, 11.5], abs=1e-12)


def test_report_names_flips_and_failures(tmp_path):
    # 1-RPR vs 3-RPR at 4 Hz (paper's ordering: 3-RPR worse by ~20 %) and 20 Hz (3-RPR fails).
    data = {**GRID, "manipulators": ["1rpr", "3rpr"],
            "axes": {"trajectory.frequency": [4, 20]}}
    runner.run(spec_mod.load(write_spec(tmp_path, data)), tmp_path / "out", workers=1,
               progress=False)
    files = report.write(tmp_path / "out", tmp_path / "report")
    assert {"deviation_vs_frequency.png", "ratio_vs_frequency.png", "summary.md"} <= set(files)
    text = (tmp_path / "report" / "summary.md").read_text()
    assert "| 3rpr / 1rpr | 1 | 0 | 1 |" in text
    ratio = float(text.split("3rpr / 1rpr: ratio from ")[1].split()[0])
    assert ratio == pytest.approx(1.2, abs=0.03)
    assert "3rpr: 1 failed" in text and "left its stroke" in text
