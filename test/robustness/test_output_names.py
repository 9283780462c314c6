"""Issue 17, class 4: an output name the file system cannot hold, or a folder that cannot be
made, is one line, exit 2, before anything is written, and nothing is left behind. Every
output path goes through output.check_name (its parts within NAME_MAX bytes, the whole
within PATH_MAX) via the CLI's path type, output.target and output.make_dir; make_dir
checks every folder a command needs before it makes any (demo and closedloop: their output
folder and ./log)."""
import os
import shutil
from pathlib import Path

import pytest
import yaml
from cli_child import assert_refused, rpr_flex

from rpr_flex_ros import output
from rpr_flex_ros.errors import OutputError

REPO_BAGS = "bags/1rpr.mcap"
LONG = "n" * 300
WIDE = "é" * 150  # 150 characters, 300 bytes in UTF-8: over NAME_MAX too


def _spec(tmp_path, name=None):
    path = tmp_path / "spec.yaml"
    spec = {"manipulators": ["1rpr"], "duration": 0.01, "rate": 1000, "window": 0.01,
            "axes": {"trajectory.frequency": [5, 10]}}
    if name:
        spec["name"] = name
    path.write_text(yaml.safe_dump(spec, allow_unicode=True))
    return path


COMMANDS = {
    # the three, then every other command that writes
    "sweep -o": lambda tmp, n: ("sweep", _spec(tmp), "-o", n),
    "sweep-report": lambda tmp, n: ("sweep-report", n),
    "a SPEC's name:": lambda tmp, n: ("sweep", _spec(tmp, n)),
    "sweep-report -o": lambda tmp, n: ("sweep-report", tmp, "-o", n),
    "simulate -o": lambda tmp, n: ("simulate", "--duration", "0.01", "-o", f"{n}.csv"),
    "analyze --report": lambda tmp, n: ("analyze", REPO_BAGS, "--report", f"{n}/r.md"),
    "analyze --plots": lambda tmp, n: ("analyze", REPO_BAGS, "--plots", f"x/{n}"),
    "bag check -o": lambda tmp, n: ("bag", "check", REPO_BAGS, "-o", f"{n}.mcap"),
    "demo --output": lambda tmp, n: ("demo", "--output", n),
    "closedloop --output": lambda tmp, n: ("closedloop", "--output", n),
}


@pytest.mark.parametrize("name", [LONG, WIDE], ids=["300 characters", "300 UTF-8 bytes"])
@pytest.mark.parametrize("command", COMMANDS)
def test_a_name_too_long_is_one_line_and_leaves_nothing(tmp_path, command, name):
    cwd = tmp_path / "cwd"
    (cwd / "bags").mkdir(parents=True)
    shutil.copy(Path(__file__).parents[2] / REPO_BAGS, cwd / REPO_BAGS)
    args = COMMANDS[command](tmp_path, name)
    assert_refused(rpr_flex(*args, cwd=cwd), "bytes long, over the file system's limit of 255")
    assert sorted(x.name for x in cwd.iterdir()) == ["bags"]  # no out/, no log/


def test_a_path_over_path_max_is_refused(tmp_path):
    deep = "/".join(["d" * 200] * 25)  # each part fits, the whole does not (5000 bytes)
    with pytest.raises(OutputError, match="longer than the file system's limit"):
        output.check_name(tmp_path / deep)
    assert_refused(rpr_flex("simulate", "--duration", "0.01", "-o", f"{tmp_path}/{deep}.csv"),
                   "longer than the file system's limit")


@pytest.mark.parametrize("command", ["closedloop", "demo"])
@pytest.mark.parametrize("case", ["./log a file", "./log/NAME.log a directory",
                                  "./log/NAME.log a FIFO", "the output a file",
                                  "./log unwritable"])
def test_a_folder_that_cannot_be_made_leaves_nothing(tmp_path, command, case):
    # the issue's: ./log a regular file, closedloop and demo crashed (FileExistsError) and
    # left an empty output folder
    log = tmp_path / "log"
    if case == "./log a file":
        log.write_text("not a folder")
    elif case == "./log/NAME.log a directory":
        (log / f"{command}.log").mkdir(parents=True)
    elif case == "./log/NAME.log a FIFO":  # opened for writing, it would wait for a reader
        log.mkdir()
        os.mkfifo(log / f"{command}.log")
    elif case == "the output a file":
        (tmp_path / "out").write_text("not a folder")
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into any folder")
        log.mkdir(mode=0o500)
    before = sorted(x.name for x in tmp_path.iterdir())
    args = ["--manipulators", "1rpr", "--laws", "pd"] if command == "closedloop" else []
    p = rpr_flex(command, *args, "--output", "out/run", cwd=tmp_path)
    assert_refused(p, "log" if "log" in case else "out")
    assert sorted(x.name for x in tmp_path.iterdir()) == before
    if "NAME.log" in case:
        assert sorted(x.name for x in log.iterdir()) == [f"{command}.log"]


def test_make_dir_checks_every_folder_before_making_any(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="a part of it is a file"):
        output.make_dir(tmp_path / "a" / "b", tmp_path / "file" / "c")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["file"]
    assert output.make_dir(tmp_path / "a" / "b", tmp_path / "c") == tmp_path / "a" / "b"
    assert (tmp_path / "c").is_dir()


def test_a_manipulator_name_too_long_is_one_line():
    # simulate -m NAME looked the name up with Path.exists, which raises for a name too long
    p = rpr_flex("simulate", "-m", LONG, "--duration", "0.01")
    assert_refused(p, "neither one of")
