"""Running the Jazzy command-line tools against the colcon-built package, on one DDS domain."""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from rpr_flex_ros.ros_env import Domain, ros_env

from integration.harness import SCRIPTS, Proc

# of the test process's ROS settings (harness), those the tools' processes take over
ROS_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE",
            "ROS_LOG_DIR", "PYTHONUNBUFFERED")
TIMEOUT = 120.0  # s for one tool call or a launch to end; generous for a loaded 2-core box
NODE_TIMEOUT = "60"  # s a `ros2 param` call waits for the node to be discovered


class Jazzy:
    """ros2(...) runs a tool to its end; start(...) starts one (a Proc: lines can be
    awaited); close() stops what is still up."""

    def __init__(self, install_env: dict, tmp: Path) -> None:
        self.log_dir = tmp / "roslog"
        self.domain = Domain()
        ros = ros_env(self.domain.id, self.log_dir)
        self.env = dict(install_env, **{k: ros[k] for k in ROS_KEYS})
        self.env.pop("RMW_IMPLEMENTATION", None)
        self.procs: list[Proc] = []

    def ros2(self, *args: str, timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
        """`ros2 args...`; stdout and stderr as text."""
        return subprocess.run(["ros2", *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout)

    def start(self, *args: str) -> Proc:
        proc = Proc(["ros2", *args], self.env, merged=True, group=True)
        self.procs.append(proc)
        return proc

    def probe(self, out: Path, *topics: str) -> Proc:
        """test/integration/probe.py (the project's Python) recording topics to out."""
        proc = Proc([sys.executable, str(SCRIPTS["probe"]), str(out), *topics],
                    ros_env(int(self.env["ROS_DOMAIN_ID"]), self.log_dir))
        self.procs.append(proc)
        return proc

    def param(self, verb: str, node: str, *args: str) -> subprocess.CompletedProcess:
        """`ros2 param VERB /node ARGS` without the daemon (none is left running)."""
        return self.ros2("param", verb, "--no-daemon", node, *args, "--timeout", NODE_TIMEOUT)

    def close(self) -> None:
        for proc in self.procs:
            proc.kill()
        self.domain.release()


def rates(proc: Proc) -> list[float]:
    """The 'average rate: X' figures `ros2 topic hz` printed so far, Hz."""
    return [float(m.group(1)) for line in proc.lines
            if (m := re.search(r"average rate: ([0-9.]+)", line))]


def rate(proc: Proc, index: int, timeout: float = TIMEOUT) -> float:
    """The index-th figure `ros2 topic hz` prints (0-based), waiting for it."""
    deadline = time.monotonic() + timeout
    while len(got := rates(proc)) <= index:
        if time.monotonic() > deadline or proc.popen.poll() is not None:
            raise AssertionError(f"no rate report {index} from ros2 topic hz:\n{proc.stderr}")
        time.sleep(0.05)
    return got[index]


def paced_rate(proc: Proc, want: float, tolerance: float, first: int = 0,
               timeout: float = TIMEOUT) -> float:
    """The first figure of `ros2 topic hz` from the first-th on that lies within tolerance
    (relative) of want, Hz, waiting for it: AssertionError (rate) if none comes in timeout."""
    deadline = time.monotonic() + timeout
    index = first
    while abs((got := rate(proc, index, max(deadline - time.monotonic(), 0.0))) - want) \
            > tolerance * want:
        index += 1
    return got
