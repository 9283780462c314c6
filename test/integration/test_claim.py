"""One node per name on a graph (nodes/claim.py): a second node of a running one's fully
qualified name exits 2 with one line naming the first and a namespace that separates them;
in another namespace both run; of two started at once exactly one runs."""
from __future__ import annotations

import re
import signal

from .harness import assert_clean_exit

EXIT_ERROR = 2
REFUSAL = (r"/trajectory_node already runs on this ROS graph \(pid (\d+) on .*, since "
           r"[0-9:]+\): a second pipeline with the same names would mix both runs; start it "
           r"in a namespace of its own, e.g. namespace:=run2 \(ros2 launch\) or --ros-args "
           r"-r __ns:=/run2")


def _errors(proc):
    return [line for line in proc.lines if "[ERROR]" in line or "Traceback" in line]


def test_a_second_node_of_a_running_name_refuses_naming_the_first(launch):
    first = launch("trajectory_node", manipulator="1rpr")
    first.wait_for_line("previews of")
    second = launch("trajectory_node", manipulator="1rpr")
    assert second.wait() == EXIT_ERROR
    (line,) = _errors(second)
    assert int(re.search(REFUSAL, line).group(1)) == first.popen.pid
    assert "previews of" not in second.stderr  # it never started
    assert first.popen.poll() is None  # the first one runs on
    first.signal(signal.SIGINT)
    assert_clean_exit(first)


def test_in_another_namespace_both_run(launch):
    first = launch("trajectory_node", manipulator="1rpr")
    other = launch("trajectory_node", "--ros-args", "-r", "__ns:=/run2", manipulator="1rpr")
    for proc in (first, other):
        proc.wait_for_line("previews of")
    for proc in (first, other):
        proc.signal(signal.SIGINT)
        assert_clean_exit(proc)


def test_of_two_started_at_once_exactly_one_runs(launch):
    procs = [launch("trajectory_node", manipulator="1rpr") for _ in range(2)]
    refused = [p for p in procs if _wait_either(p) == "refused"]
    assert len(refused) == 1, [p.stderr for p in procs]
    (running,) = [p for p in procs if p is not refused[0]]
    running.signal(signal.SIGINT)
    assert_clean_exit(running)


def _wait_either(proc) -> str:
    match = proc.wait_for_line(r"previews of|already runs on this ROS graph")
    return "refused" if "already runs" in match.group(0) else "running"
