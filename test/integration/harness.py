"""Real node processes on an isolated DDS domain (shared notes/ros2_wheels.md): start them,
await their log lines, read what the probe recorded. The one harness of every real-process
test (integration, bag, jazzy) and of the benchmarks."""
from __future__ import annotations

import json
import os
import pickle
import queue
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages
from rpr_flex_ros.ros_env import Domain, ros_env

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
SCRIPTS = {"probe": Path(__file__).with_name("probe.py"),      # records topics
           "control": Path(__file__).with_name("control.py"),  # calls the control services
           "commander": Path(__file__).with_name("commander.py"),  # sends effort commands
           "publisher": ROOT / "test" / "bag" / "publisher.py"}  # sends samples to record
# the Jazzy tools installer: ../shared/jazzy beside the clone (CI has it), or $RPR_JAZZY_TOOLS
SHARED_JAZZY = Path(os.environ.get("RPR_JAZZY_TOOLS") or ROOT.parent / "shared" / "jazzy")
START_TIMEOUT = 60.0  # s: node start-up (~1 s) with generous room for a loaded 2-core machine
class Proc:
    """A child process whose stderr is read by a thread, so lines can be awaited (stdout
    too with merged=True: `ros2 launch` prints its nodes' logs there). group=True: a
    process group of its own, and signals go to the whole group, as a terminal's Ctrl-C
    does (`ros2 run` passes none on to its node)."""

    def __init__(self, argv: list[str], env: dict, merged: bool = False,
                 group: bool = False) -> None:
        self.argv = argv
        self.group = group
        self.popen = subprocess.Popen(
            argv, env=env, stdout=subprocess.PIPE if merged else subprocess.DEVNULL,
            stderr=subprocess.STDOUT if merged else subprocess.PIPE, text=True,
            start_new_session=group)
        self._stream = self.popen.stdout if merged else self.popen.stderr
        self.lines: list[str] = []
        self._new: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self._stream:
            self.lines.append(line)
            self._new.put(line)
        self._new.put(None)

    def wait_for_line(self, pattern: str, timeout: float = START_TIMEOUT) -> re.Match:
        """Block until a stderr line matches pattern (seen lines included)."""
        rx = re.compile(pattern)
        seen = 0
        while True:
            for line in self.lines[seen:]:
                if match := rx.search(line):
                    return match
            seen = len(self.lines)
            try:
                if self._new.get(timeout=timeout) is None and seen == len(self.lines):
                    raise AssertionError(f"{self.argv[0]} exited without printing {pattern!r}:"
                                         f"\n{self.stderr}")
            except queue.Empty:
                raise AssertionError(f"no {pattern!r} within {timeout} s:\n{self.stderr}")

    def signal(self, sig: int = signal.SIGINT) -> None:
        if self.group:
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:  # the whole group is gone already
                pass
        else:
            self.popen.send_signal(sig)

    def wait(self, timeout: float = START_TIMEOUT) -> int:
        return self.popen.wait(timeout=timeout)

    @property
    def stderr(self) -> str:
        return "".join(self.lines)

    def kill(self) -> None:
        if self.popen.poll() is None:
            self.signal(signal.SIGTERM)  # a clean rclpy exit leaves no /dev/shm behind
            try:
                self.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.signal(signal.SIGKILL)
                self.popen.wait()


def ros_args(**values) -> list[str]:
    out = ["--ros-args"]
    for key, value in values.items():
        text = "[" + ",".join(value) + "]" if isinstance(value, list) else value
        out += ["-p", f"{key}:={text}"]
    return out


def jazzy_env(env: dict) -> tuple[str, dict]:
    """(python, environment) of a venv with the Jazzy tools and simulation_interfaces
    (../shared/jazzy/install.sh), running this checkout; made on first use. The venv:
    $RPR_JAZZY_VENV, else test/jazzy/venv.sh's, cached outside the clone. Raises LookupError
    (one line) where ../shared is absent."""
    if not (SHARED_JAZZY / "install.sh").is_file():
        raise LookupError(f"no Jazzy tools installer at {SHARED_JAZZY}/install.sh "
                          "(simulation_interfaces)")
    if os.environ.get("RPR_JAZZY_VENV"):
        venv = Path(os.environ["RPR_JAZZY_VENV"])
    else:  # the one cached venv of the Jazzy tools tests (test/jazzy/venv.sh builds it once)
        made = subprocess.run([str(ROOT / "test" / "jazzy" / "venv.sh"), str(SHARED_JAZZY)],
                              check=True, capture_output=True, text=True)
        venv = Path(made.stdout.strip().splitlines()[-1])
    python = venv / "bin" / "python"
    setup = subprocess.run(["bash", "-c", f"source {venv}/jazzy_setup.bash && env -0"],
                           check=True, capture_output=True, env={"PATH": os.environ["PATH"]})
    sourced = dict(line.split("=", 1) for line in setup.stdout.decode().split("\0") if line)
    out = {k: v for k, v in env.items()
           if k not in ("_ROS_WHEELS_BOOTSTRAP_COMPLETE", "LD_LIBRARY_PATH", "VIRTUAL_ENV")}
    for key in ("PATH", "AMENT_PREFIX_PATH", "LD_LIBRARY_PATH"):
        out[key] = sourced[key]
    out["PYTHONPATH"] = f"{ROOT}:{sourced['PYTHONPATH']}"  # this checkout, its built kernel
    return str(python), out


class Launcher:
    """start(exe, *args, **params) -> Proc on a domain of their own (a Domain, held until
    close()); close() stops what is still up.
    args are the program's own arguments, params ROS parameters (a list: a string array).
    exe: a console script of the project venv, or a test script (SCRIPTS). With jazzy=True
    every process runs in the Jazzy venv (jazzy_env), nodes as `python -m ...nodes.start`."""

    def __init__(self, log_dir: Path, jazzy: bool = False) -> None:
        self.domain = Domain()
        self.env = ros_env(self.domain.id, log_dir)
        self.python = sys.executable
        if jazzy:
            self.python, self.env = jazzy_env(self.env)
        self.procs: list[Proc] = []

    def start(self, exe: str, *extra: str, **values) -> Proc:
        if exe in SCRIPTS:
            argv = [self.python, str(SCRIPTS[exe])]
        elif exe == "launcher":
            argv = [self.python, "-m", "rpr_flex_ros.nodes.launcher"]
        elif self.python != sys.executable:
            argv = [self.python, "-m", "rpr_flex_ros.nodes.start", exe.removesuffix("_node")]
        else:
            argv = [str(BIN / exe)]
        proc = Proc(argv + list(extra) + (ros_args(**values) if values else []), self.env)
        self.procs.append(proc)
        return proc

    def close(self) -> None:
        for proc in self.procs:
            proc.kill()
        self.domain.release()


def stamp_ns(msg) -> int:
    """Sim time of a stamped message or a Clock, ns."""
    return messages.to_ns(msg.clock if hasattr(msg, "clock") else msg.header.stamp)


def read_probe(path: Path) -> tuple[dict[str, list], dict[str, list[str]]]:
    """Deserialised messages per topic and the graph's topic types seen by the probe."""
    with open(path, "rb") as f:
        data = pickle.load(f)
    by_name = {t.name: t for t in topics.ALL}
    decoded = {name: [deserialize_message(raw, messages.message_type(by_name[name]))
                      for raw in raws] for name, raws in data["messages"].items()}
    return decoded, data["types"]


def assert_clean_exit(proc: Proc, code: int = 0, timeout: float = START_TIMEOUT) -> None:
    try:
        rc = proc.wait(timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"{proc.argv[0]} still running:\n{proc.stderr}") from None
    assert rc == code, f"{proc.argv[0]} exited {rc}, expected {code}:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr


def results(proc) -> dict[str, list[dict]]:
    """The control client's answers by operation, in order."""
    out: dict[str, list[dict]] = {}
    for line in proc.lines:
        if m := re.match(r"control: (\S+) -> (.*)$", line.strip()):
            out.setdefault(m.group(1).split(":")[0], []).append(json.loads(m.group(2)))
    return out


def runs(msgs) -> list[list]:
    """Messages split where the stamp goes back (a reset), as analyze splits a bag."""
    out, last = [], None
    for msg in msgs:
        t = stamp_ns(msg)
        if last is None or t < last:
            out.append([])
        out[-1].append(msg)
        last = t
    return out


def positions(msgs) -> np.ndarray:
    return np.array([list(m.position) for m in msgs])
