"""Issue 11, class 6 (command-line parts): what a new user reads is true. compare prints the
trajectory it ran and the paper's columns only beside the paper's study; analyze without
recorded parameters uses the 100 ms window --help promises; simulate's summary is on stdout;
modes --format json names the pose; workspace JSON calls the sampled area sampled;
package.xml names the runtime dependencies; make demo leaves the tracked files alone;
every figure gives a manipulator the same colour; the ratio = 1 line of a map is a line."""
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate

REPO = Path(__file__).resolve().parents[2]


def rpr_flex(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _table_rows(markdown: str) -> list[list[str]]:
    """The cells of a Markdown table's body rows (after the header and the rule)."""
    rows = []
    for line in markdown.splitlines()[2:]:
        if not line.startswith("|"):
            break  # the table ends; notes may follow it
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def test_compare_prints_the_trajectory_it_ran_and_no_paper_column_beside_it():
    p = rpr_flex("compare", "--set", "trajectory.frequency=5")
    assert p.returncode == 0, p.stderr
    assert "at 10 Hz" not in p.stderr and "circle R = 30 mm at 5 Hz" in p.stderr
    rows = _table_rows(p.stdout)
    assert [r[0] for r in rows] == ["1rpr", "2rpr", "3rpr"]
    for row in rows:  # name, max, paper, mean, paper, ...
        assert row[2] == "-" and row[4] == "-", row
        assert "8.474" not in row and "10.003" not in row
        # and the note under the table says why (paper.differences)
        assert (f"No paper figures beside {row[0]}: the paper's study differs in "
                "trajectory.frequency = 5.0 (the paper's 10.0).") in p.stdout


def test_compare_of_the_papers_study_keeps_the_paper_columns():
    p = rpr_flex("compare")
    assert p.returncode == 0, p.stderr
    assert "circle R = 30 mm at 10 Hz" in p.stderr and "(the paper's study)" in p.stderr
    rows = {row[0]: row for row in _table_rows(p.stdout)}
    assert rows["1rpr"][2] == "8.474" and rows["3rpr"][2] == "10.003"  # paper.PAPER
    assert rows["1rpr"][4] == "3.92" and rows["3rpr"][4] == "4.82"


def test_compare_error_names_the_manipulator():
    # link.diameter = 0.006: the 1-RPR runs, chain 2 of the 2-RPR leaves its stroke.
    p = rpr_flex("compare", "--set", "link.diameter=0.006")
    assert p.returncode == 2
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("rpr-flex compare: error: 2rpr: ") and "chain 2" in line


def _bag_without_parameters(path, res):
    """What recorder_node writes without `manipulator`: the poses, no parameters."""
    from rclpy.serialization import serialize_message
    from rpr_flex_ros import topics
    from rpr_flex_ros.bag.writer import PACKAGE_RECORD, BagWriter, package_metadata
    from rpr_flex_ros.nodes import messages
    with BagWriter(path) as bag:
        bag.add_metadata(PACKAGE_RECORD, package_metadata())
        chans = {t: bag.add_topic(t.name, t.type)
                 for t in (topics.PLATFORM_POSE, topics.REFERENCE_POSE)}
        for k, t in enumerate(res.t):
            ns = round(t * 1e9)
            for topic, values in ((topics.PLATFORM_POSE, res.pose[k]),
                                  (topics.REFERENCE_POSE, res.reference[k])):
                msg = messages.set_pose(messages.new(topic), ns, *values)
                bag.write(chans[topic], serialize_message(msg), log_time=10**18 + k)


def test_analyze_without_parameters_uses_the_100_ms_window(tmp_path):
    res = simulate(params.load("1rpr"), 0.2, rate=1000.0)
    bag = tmp_path / "plain.mcap"
    _bag_without_parameters(bag, res)
    p = rpr_flex("analyze", bag, "--format", "json")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)["plain"]
    assert got["window_s"] == 0.1 and got["samples"] == 101  # t = 0, 1, ..., 100 ms
    keep = res.t <= 0.1 + 1e-9
    assert got["max_deviation_mm"] == pytest.approx(res.deviation[keep].max() * 1e3, rel=1e-12)
    # a recording shorter than that window is figured over what it has, and says so
    short = simulate(params.load("1rpr"), 0.05, rate=1000.0)
    _bag_without_parameters(tmp_path / "short.mcap", short)
    p = rpr_flex("analyze", tmp_path / "short.mcap", "--format", "json")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)["short"]
    assert got["samples"] == 51 and got["samples_missing"] == 0


def test_simulate_without_output_prints_its_summary_on_stdout(tmp_path):
    p = rpr_flex("simulate", "-m", "1rpr", "--duration", "0.01", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert re.match(r"1-RPR: 11 samples over 0.01 s; max deviation [0-9.]+ mm", p.stdout)
    assert p.stderr == "" and not list(tmp_path.iterdir())
    p = rpr_flex("simulate", "-m", "1rpr", "--duration", "0.01", "-o", "run.csv", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout == "" and "wrote run.csv" in p.stderr


def test_modes_json_names_the_default_pose():
    from rpr_flex_ros.model.minimal import natural_frequencies
    from rpr_flex_ros.model.trajectory import reference
    p = rpr_flex("modes", "-m", "3rpr", "--format", "json")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    m = params.load("3rpr")
    start = reference(m, 0.0).pos  # Eq 22 at t = 0: the circle starts at O
    np.testing.assert_allclose(got["pose"], start, atol=1e-15)
    np.testing.assert_allclose(got["frequencies_Hz"], natural_frequencies(m, start), rtol=1e-12)


def test_workspace_json_calls_the_area_sampled():
    p = rpr_flex("workspace", "-m", "1rpr", "--format", "json", "--resolution", "0.005")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    assert "area_exact_m2" not in got
    # At a fixed orientation the 1-RPR's C_1 reaches l <= |C_1 - A_1| <= 2 l (stroke 0..l plus
    # the link) and P is C_1 shifted by a constant: an annulus of area 3 pi l^2; the 5 mm
    # grid misses at most about half a cell along both rims (< 2 %).
    length = params.load("1rpr").link.length
    assert got["area_sampled_m2"] == pytest.approx(3 * np.pi * length ** 2, rel=0.02)


def test_package_xml_names_the_runtime_dependencies():
    root = ET.parse(REPO / "package.xml").getroot()
    deps = {e.text for e in root.iter() if e.tag in ("exec_depend", "depend")}
    # rosdep keys that exist in rosdistro for what rpr_flex_ros imports at run time
    for key in ("rclpy", "rcl_interfaces", "python3-numpy", "python3-scipy", "python3-yaml",
                "python3-matplotlib", "python3-tqdm"):
        assert key in deps, key
    text = (REPO / "package.xml").read_text()
    for pip_only in ("mcap", "mcap-ros2-support", "pyarrow", "dask"):  # no rosdep key
        assert re.search(rf"pip-only.*{re.escape(pip_only)}", text, re.S), pip_only


def test_make_demo_writes_into_an_untracked_folder():
    from rpr_flex_ros.commands.demo import DEFAULT_OUTPUT
    make = subprocess.run(["make", "-n", "demo"], cwd=REPO, capture_output=True, text=True)
    command = next(line for line in make.stdout.splitlines() if "rpr-flex demo" in line)
    folder = command.split("--output", 1)[1].split()[0]
    assert folder.rstrip("/") == DEFAULT_OUTPUT
    ignored = subprocess.run(["git", "check-ignore", "-q", f"{folder}/1rpr.mcap"], cwd=REPO)
    assert ignored.returncode == 0, f"{folder} is not ignored by git"
    tracked = subprocess.run(["git", "ls-files", folder], cwd=REPO, capture_output=True,
                             text=True).stdout
    assert tracked == ""


def test_a_manipulator_has_one_colour_in_every_figure():
    from rpr_flex_ros.study.plots import colour
    for names in (["1-RPR", "1rpr", "1-RPR / ..."], ["2-RPR", "2rpr"], ["3-RPR", "3rpr",
                                                                       "3rpr / 1rpr"]):
        assert len({colour(n, k) for k, n in enumerate(names)}) == 1, names
    assert len({colour(n) for n in ("1rpr", "2rpr", "3rpr", "mine.yaml")}) == 4


def test_ratio_line_of_a_single_crossing_cell_is_its_outline():
    # One cell below 1 amid cells above: the contour of the centres would be a dot; the
    # line is the cell's outline, 4 edges of one grid step each.
    from rpr_flex_ros.study.plots import crossover_segments
    x, y = [1.0, 2.0, 3.0], [10.0, 20.0, 30.0]
    v = np.full((3, 3), 1.2)
    v[1, 1] = 0.99
    segments = crossover_segments(x, y, v)
    lengths = sorted(float(np.hypot(b[0] - a[0], b[1] - a[1])) for a, b in segments)
    assert lengths == pytest.approx([1.0, 1.0, 10.0, 10.0])
    # beside failed points and at the map's edge (the 2-RPR at 29-30 Hz, 1 kg) it is
    # outlined as well: a corner cell below 1 next to a failed one still has 4 edges
    v[1, 1], v[2, 2], v[2, 1] = 1.2, 0.9, np.nan
    edges = {tuple(map(tuple, s)) for s in crossover_segments(x, y, v)}
    assert edges == {((2.5, 25.0), (2.5, 35.0)), ((3.5, 25.0), (3.5, 35.0)),
                     ((2.5, 25.0), (3.5, 25.0)), ((2.5, 35.0), (3.5, 35.0))}
