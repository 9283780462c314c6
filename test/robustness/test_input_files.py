"""Issue 17, class 4: an input that is not a regular file is refused before it is opened.
Every input file (manipulator and SPEC YAML, bags) is opened by inputs.open_regular: a FIFO,
whose open() waits for a writer with SIGINT and SIGTERM retried past, a socket or a device
is named in one line, exit 2, at once; a node refuses it the same way and exits."""
import os
import socket
import subprocess
import sys
import time

import pytest
import yaml
from cli_child import assert_refused, rpr_flex

from rpr_flex_ros import inputs
from rpr_flex_ros.errors import ParameterError

TIMEOUT = 30  # s: a blocked open() never returns


def _fifo(tmp_path, name="F"):
    path = tmp_path / name
    os.mkfifo(path)
    return path


def _socket(tmp_path):
    path = tmp_path / "S"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    return path, s


def _spec(tmp_path, manipulator) -> str:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({"manipulators": [str(manipulator)], "duration": 0.01,
                                    "rate": 1000, "window": 0.01,
                                    "axes": {"trajectory.frequency": [5, 10]}}))
    return path


COMMANDS = {
    # the five, then the other commands that take a manipulator or a bag
    "simulate -m": lambda p, tmp: ("simulate", "-m", p),
    "sweep with manipulators: [FIFO]": lambda p, tmp: ("sweep", _spec(tmp, p), "-o",
                                                       tmp / "out"),
    "sweep FIFO": lambda p, tmp: ("sweep", p, "-o", tmp / "out"),
    "analyze": lambda p, tmp: ("analyze", p),
    "bag check": lambda p, tmp: ("bag", "check", p),
    "replay": lambda p, tmp: ("replay", p),
    "modes -m": lambda p, tmp: ("modes", "-m", p),
    "workspace -m": lambda p, tmp: ("workspace", "-m", p),
}


@pytest.mark.parametrize("command", COMMANDS)
def test_a_fifo_input_is_refused_at_once(tmp_path, command):
    fifo = _fifo(tmp_path)
    p = rpr_flex(*COMMANDS[command](fifo, tmp_path), timeout=TIMEOUT)
    assert_refused(p, str(fifo), "is a FIFO (named pipe), not a regular file")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["simulate -m", "analyze", "bag check"])
def test_a_link_to_a_fifo_a_socket_and_a_device_are_refused(tmp_path, command):
    fifo = _fifo(tmp_path)
    (tmp_path / "link").symlink_to(fifo)
    sock, keep = _socket(tmp_path)
    with keep:
        for path, named, kind in ((tmp_path / "link", fifo, "a FIFO"),
                                  (sock, sock, "a socket"),
                                  ("/dev/null", "/dev/null", "a character device")):
            p = rpr_flex(*COMMANDS[command](path, tmp_path), timeout=TIMEOUT)
            assert_refused(p, kind)
            assert str(path) in p.stderr or str(named) in p.stderr


def test_a_path_swapped_for_a_fifo_after_its_check_cannot_block(tmp_path, monkeypatch):
    # the kind is checked again on the descriptor, opened without blocking: a FIFO put in
    # place between the stat and the open is refused, not waited on
    path = tmp_path / "m.yaml"
    path.write_text("name: x\n")
    real = os.open

    def swap(p, flags, *a):
        if str(p) == str(path):
            path.unlink()
            os.mkfifo(path)
        return real(p, flags, *a)

    monkeypatch.setattr(os, "open", swap)
    t0 = time.monotonic()
    with pytest.raises(ParameterError, match="is a FIFO"):
        inputs.read_text(path, "manipulator file")
    assert time.monotonic() - t0 < TIMEOUT


@pytest.mark.parametrize("node", ["simulator", "trajectory", "controller", "recorder"])
def test_a_node_given_a_fifo_exits_2_with_one_line(tmp_path, node):
    # the issue's: simulator_node -p manipulator:=FIFO blocked in open(), where SIGINT and
    # SIGTERM could not end it; now refused at start-up
    from rpr_flex_ros.ros_env import ros_env
    fifo = _fifo(tmp_path)
    args = [sys.executable, "-m", "rpr_flex_ros.nodes.start", node, "--ros-args", "-p",
            f"manipulator:={fifo}"]
    if node == "recorder":
        args += ["-p", f"output:={tmp_path / 'r.mcap'}"]
    env = {**ros_env(log_dir=tmp_path / "log"), "PYTHONPATH": os.pathsep.join(sys.path)}
    run = subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path,
                         env=env)
    assert run.returncode == 2, run.stderr[-500:]
    errors = [line for line in run.stderr.splitlines() if "[ERROR]" in line]
    assert len(errors) == 1 and "Traceback" not in run.stderr, run.stderr[-500:]
    assert str(fifo) in errors[0] and "is a FIFO" in errors[0]
    assert not (tmp_path / "r.mcap").exists()
