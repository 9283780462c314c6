"""Issue 17, class 3: what the analysis reports covers exactly what it says, or says what is
missing. In study/analysis.py: a stamp that repeats within a run is refused (_series), every
t = 0 starts a run (a reset, also right after another), messages of another manipulator than
the metadata names are refused (_check_names), a pose without its partner is counted as
missing and named in a warning (Run.coverage), and a bag's figures draw each distinct
manipulator's workspace once."""
import dataclasses
import json

import pytest
from cli_child import assert_refused, rpr_flex

import hostile_bags
import synthetic
from rpr_flex_ros import topics
from rpr_flex_ros.bag.writer import PACKAGE_RECORD, package_metadata
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.study import analysis
from rpr_flex_ros.study.metrics import run_metrics

POSE, REF = topics.PLATFORM_POSE, topics.REFERENCE_POSE
LOG0 = 10 ** 18  # synthetic.write's first log time, one ns per sample


def _head(res, n: int):
    """The first n samples of a solver Result."""
    return dataclasses.replace(res, t=res.t[:n], x=res.x[:n], xd=res.xd[:n],
                               multipliers=res.multipliers[:n], residual=res.residual[:n],
                               drive=res.drive[:n])


@pytest.fixture(scope="module")
def good(tmp_path_factory, offline_1rpr):
    path = tmp_path_factory.mktemp("coverage") / "1rpr.mcap"
    synthetic.write(path, offline_1rpr, "1rpr")
    return path


def _stamp_ns(res, k: int) -> int:
    return round(res.t[k] * 1e9)


@pytest.mark.parametrize("topic, k, x", [
    (POSE, 50, 5.0),     # the issue's: exit 0, max deviation 5060 mm
    (POSE, 50, None),    # the same message twice (nothing tells a copy from a sample)
    (REF, 100, 0.0),     # a second reference at the last stamp
    (POSE, 1, 0.0),
])
def test_a_stamp_that_repeats_within_a_run_is_refused(tmp_path, good, offline_1rpr, topic,
                                                      k, x):
    ns = _stamp_ns(offline_1rpr, k)
    row = offline_1rpr.pose[k] if topic is POSE else offline_1rpr.reference[k]
    data = hostile_bags.pose(ns, row[0] if x is None else x, row[1], topic)
    path = tmp_path / "dup.mcap"
    hostile_bags.copy(good, path, extra=[(topic.name, data, LOG0 + k)])
    assert_refused(rpr_flex("analyze", path), str(path), topic.name,
                   f"t = {ns * 1e-9:.9g} s in run 1")


def test_a_repeated_tip_deflection_is_refused_too(tmp_path, good):
    from rpr_flex_ros.bag.reader import Bag
    with Bag(good) as bag:
        tip = next(raw for raw in bag.raw([topics.TIP_DEFLECTION.name]))
    path = tmp_path / "dup.mcap"
    hostile_bags.copy(good, path, extra=[(tip.topic, tip.data, tip.log_time)])
    assert_refused(rpr_flex("analyze", path), str(path), topics.TIP_DEFLECTION.name)


@pytest.mark.parametrize("recorded, claimed", [("1rpr", "3rpr"), ("3rpr", "1rpr"),
                                               ("2rpr", "3rpr"), ("3rpr", "2rpr")])
def test_messages_of_another_manipulator_than_the_metadata_are_refused(tmp_path, recorded,
                                                                       claimed):
    # the issue's: 1-RPR messages under a 3-RPR record were labelled 3rpr, the paper's
    # 10.003 mm beside 8.47 mm, exit 0
    m = params.load(recorded)
    path, mixed = tmp_path / "run.mcap", tmp_path / "mixed.mcap"
    synthetic.write(path, simulate(m, 0.02, rate=1000.0), recorded)
    other = params.load(claimed)
    hostile_bags.copy(path, mixed, metadata={
        PACKAGE_RECORD: package_metadata(claimed, other.to_dict())})
    assert_refused(rpr_flex("analyze", mixed), str(mixed), f"{other.n}-chain manipulator "
                   f"{claimed}", "different manipulators")


def test_joint_states_recorded_before_phi_p_joined_them_still_read(tmp_path, offline_1rpr):
    path = tmp_path / "old.mcap"
    synthetic.write(path, offline_1rpr, "1rpr", platform_joint=False)
    assert analysis.analyze([path])[1]["1rpr"]["samples"] == 101


@pytest.mark.parametrize("lengths", [(101, 1, 2, 101), (1, 1, 1), (2, 1, 101), (101, 1)])
def test_every_reset_starts_a_run_also_right_after_another(tmp_path, offline_1rpr, lengths):
    # the (101, 1, 2, 101) was read as 3 runs: the run of one sample at t = 0 and
    # the next run's t = 0 were one stamp (the second dropped)
    runs = [_head(offline_1rpr, n) for n in lengths]
    path = tmp_path / "resets.mcap"
    synthetic.write(path, runs[0], "1rpr", then=runs[1:])
    found, results = analysis.analyze([path])
    assert [len(r.t) for r in found] == list(lengths)
    for run, res in zip(found, runs):  # each run's figures are its own model run's
        key = run.key
        expect = run_metrics(res.t, res.deviation, res.tip_deflection, res.actuator,
                             res.residual, run.window)
        assert results[key]["max_deviation_mm"] == pytest.approx(
            expect["max_deviation_mm"], rel=1e-9, abs=1e-12)
        assert results[key]["samples_missing"] == 0 and "warnings" not in results[key]


CUT = 160_000_000  # ns: the trajectory node "dies" at 0.16 s of the 0.5 s closed loop


@pytest.mark.parametrize("case", ["reference ends early", "poses end early",
                                  "reference starts late, after the window"])
def test_a_pose_without_its_partner_is_counted_missing_and_named(tmp_path, case):
    # the issue's: a closed-loop bag whose trajectory node died at 0.96 s of 3 s gave
    # "whole run" and residual figures over 0..0.96 s, "missing 0", no warning
    source = synthetic_closed_loop_bag()
    cut = {"reference ends early": lambda r: r.topic == REF.name and r.publish_time > CUT,
           "poses end early": lambda r: r.topic == POSE.name and r.publish_time > CUT,
           "reference starts late, after the window":
               lambda r: r.topic == REF.name and r.publish_time < CUT}
    path = tmp_path / "died.mcap"
    hostile_bags.copy(source, path, keep=lambda raw: not cut[case](raw))
    p = rpr_flex("analyze", path, "--format", "json")
    if "window" in case:  # no figure over the paper's window 0..0.1 s can be made
        assert_refused(p, str(path), "no sample in the window 0..0.1 s", "0.16..0.5 s")
        return
    assert p.returncode == 0, p.stderr
    result, = json.loads(p.stdout).values()
    alone = REF.name if case == "poses end early" else POSE.name
    assert result["samples_unmatched"][alone] == 340
    assert result["samples_missing"] == result["samples_unmatched"][alone]
    warning, = [line for line in p.stderr.splitlines() if "warning" in line]
    assert str(path) in warning and alone in warning and "0..0.5 s" in warning
    whole = result["closed_loop"]["whole"]
    assert whole["window_s"] == pytest.approx(0.16)


def synthetic_closed_loop_bag():
    from pathlib import Path
    path = Path(__file__).parents[2] / "bags" / "closedloop" / "1rpr_pd.mcap"
    if not path.exists():
        pytest.skip("bags/closedloop/1rpr_pd.mcap is not in this checkout")
    return path


def test_300_runs_with_a_report_draw_one_workspace(tmp_path, offline_1rpr):
    # the issue's: 300 runs of 2 samples with --report took 2.77 GB and a MemoryError,
    # the workspace of the same manipulator computed 300 times
    two = _head(offline_1rpr, 2)
    path = tmp_path / "many.mcap"
    synthetic.write(path, two, "1rpr", then=(two,) * 299)
    p = rpr_flex("analyze", path, "--report", tmp_path / "out" / "report.md", timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "out" / "fig04_workspace.png").exists()
    assert not (tmp_path / "out" / "fig05_workspaces.png").exists()  # one manipulator
    assert "1rpr#300" in (tmp_path / "out" / "report.md").read_text()


def test_bags_of_one_manipulator_are_named_by_their_files(tmp_path, offline_1rpr):
    # two pipelines of one manipulator (namespaces a and b) recorded side by side: each
    # row says which file it is, and a file given twice keeps both places
    paths = []
    for name in ("a", "b"):
        paths.append(tmp_path / f"{name}.mcap")
        synthetic.write(paths[-1], offline_1rpr, "1rpr")
    _, results = analysis.analyze(paths + paths[1:])
    assert list(results) == ["1rpr (a.mcap)", "1rpr (b.mcap)", "1rpr (b.mcap) #3"]
    figures = [r["max_deviation_mm"] for r in results.values()]
    assert figures[0] == figures[1] == figures[2]  # the same run, analysed three times
