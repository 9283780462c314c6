"""`ros2 launch rpr_flex_ros pipeline.launch.py` for real use: two recording pipelines on one
ROS domain never mix (without namespaces the second refuses in one line, with namespace:=
both run and each bag holds one run), overrides:= and gains:= reach the nodes, rviz:=true
says in one line that rviz2 is not installed here, and the views are installed."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag

from integration.harness import assert_clean_exit
from .tools import TIMEOUT

LAUNCH = ("launch", "rpr_flex_ros", "pipeline.launch.py")
EXIT_ERROR = 2


def _analyses_as_one_run(bag: Path, samples: int | None = None) -> dict:
    done = subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", "analyze", "--format",
                           "json", str(bag)], capture_output=True, text=True, timeout=TIMEOUT)
    assert done.returncode == 0, done.stdout + done.stderr
    (run,) = json.loads(done.stdout).values()
    if samples is not None:
        assert run["samples"] == samples
    return run


def _refusal_lines(out: str) -> list[str]:
    return [line for line in out.splitlines() if "already runs on this ROS graph" in line]


def test_a_second_pipeline_with_the_same_names_refuses_and_the_bags_never_mix(jazzy,
                                                                             tmp_path):
    first_bag, second_bag = tmp_path / "first.mcap", tmp_path / "second.mcap"
    first = jazzy.start(*LAUNCH, "manipulator:=1rpr", "duration:=0.0",
                        "real_time_factor:=0.5", "record:=true", f"output:={first_bag}")
    first.wait_for_line("publishing from t = 0", timeout=TIMEOUT)
    second = jazzy.ros2(*LAUNCH, "manipulator:=1rpr", "duration:=0.1", "record:=true",
                        f"output:={second_bag}")
    out = second.stdout + second.stderr
    assert second.returncode == EXIT_ERROR, out
    refused = _refusal_lines(out)
    assert refused and all("namespace:=run2" in line for line in refused), out
    assert {"/trajectory_node", "/simulator_node"} <= {
        line.split("]: ")[1].split()[0] for line in refused}, out
    assert "Traceback" not in out and not second_bag.exists()
    assert first.popen.poll() is None, first.stderr  # the first one ran on, undisturbed
    first.signal(signal.SIGINT)
    assert_clean_exit(first, timeout=TIMEOUT)
    _analyses_as_one_run(first_bag)
    with Bag(first_bag) as bag:  # one simulator's clock: each sample once, in order
        clock = [msg.clock.sec * 10 ** 9 + msg.clock.nanosec
                 for _, msg in bag.decoded([topics.CLOCK.name])]
    assert clock == sorted(set(clock)) and len(clock) > 10


def test_a_recording_launch_never_records_a_pipeline_of_another_launch(jazzy, tmp_path):
    # pipeline 1 runs without a recorder; pipeline 2's recorder would be no duplicate of
    # any node there, and recorded pipeline 1's samples until launch 2 shut down (issue 19)
    bag = tmp_path / "second.mcap"
    first = jazzy.start(*LAUNCH, "manipulator:=1rpr", "duration:=0.0",
                        "real_time_factor:=0.5")
    first.wait_for_line("publishing from t = 0", timeout=TIMEOUT)
    second = jazzy.ros2(*LAUNCH, "manipulator:=1rpr", "duration:=0.1", "record:=true",
                        f"output:={bag}")
    out = second.stdout + second.stderr
    assert second.returncode == EXIT_ERROR, out
    assert _refusal_lines(out) and "Traceback" not in out
    assert not bag.exists(), out  # no bag of another pipeline's run, not even an empty one
    assert first.popen.poll() is None, first.stderr  # the first one ran on, undisturbed
    first.signal(signal.SIGINT)
    assert_clean_exit(first, timeout=TIMEOUT)


def test_two_pipelines_in_namespaces_run_at_once_each_bag_one_run(jazzy, tmp_path):
    bags = {ns: tmp_path / f"{ns}.mcap" for ns in ("run1", "run2")}
    launches = {ns: jazzy.start(*LAUNCH, "manipulator:=1rpr", "duration:=0.1",
                                "real_time_factor:=0.0", "record:=true", f"namespace:={ns}",
                                f"output:={bag}", "overrides:=trajectory.radius=0.02")
                for ns, bag in bags.items()}
    for ns, launch in launches.items():
        assert_clean_exit(launch, timeout=TIMEOUT)
        assert not _refusal_lines(launch.stderr), launch.stderr
        run = _analyses_as_one_run(bags[ns], samples=101)
        with Bag(bags[ns]) as bag:
            package = bag.package()
            refs = [msg for _, msg in bag.decoded([topics.REFERENCE_POSE.name])]
        assert package["parameters"]["trajectory"]["radius"] == 0.02  # overrides:= reached
        assert run["manipulator"] == "1rpr" and len(refs) == 101


def test_gains_reach_the_controller_and_need_a_law(jazzy, tmp_path):
    refused = jazzy.ros2(*LAUNCH, "gains:=kp_rho=2e4")
    out = refused.stdout + refused.stderr
    assert refused.returncode == EXIT_ERROR, out
    assert "gains:=kp_rho=2e4 needs a control law: law:=pd or law:=tip" in out
    bad = jazzy.ros2(*LAUNCH, "overrides:=[1, 2")
    assert bad.returncode == EXIT_ERROR and "expected KEY=VALUE items" in bad.stdout + bad.stderr
    bag_path = tmp_path / "loop.mcap"
    done = jazzy.ros2(*LAUNCH, "manipulator:=1rpr", "duration:=0.02", "law:=pd",
                      "gains:=kp_rho=21000.0", "record:=true", f"output:={bag_path}")
    assert done.returncode == 0, done.stdout + done.stderr
    with Bag(bag_path) as bag:
        control = bag.control()
    assert control["law"] == "pd" and control["gains"]["kp_rho"] == 21000.0, control


def test_rviz_true_says_in_one_line_that_rviz2_is_missing(jazzy):
    done = jazzy.ros2(*LAUNCH, "manipulator:=1rpr", "duration:=0.01", "real_time_factor:=0.0",
                      "rviz:=true")
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert "rviz:=true: rviz2 is not installed here (a desktop ROS 2 Jazzy install brings " \
           "it); running without it" in out


def test_the_views_are_installed_in_share(jazzy):
    prefix = Path(jazzy.ros2("pkg", "prefix", "rpr_flex_ros").stdout.strip())
    share = prefix / "share" / "rpr_flex_ros"
    assert (share / "rviz" / "pipeline.rviz").is_file()
    assert (share / "foxglove" / "pipeline.json").is_file()
