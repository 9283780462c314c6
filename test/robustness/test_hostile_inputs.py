"""Class 2 of issue 11: hostile manipulator and SPEC files cost bounded memory and time and
fail with one line naming the file: YAML alias bombs refused before expansion, a size cap,
non-UTF-8 and binary files, values quoted in bounded length, type confusion in overrides.
The same cases go through the CLI (simulate, sweep), the nodes' loader (what simulator,
trajectory and recorder nodes call) and the sweep SPEC loader."""
import os
import random
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from rpr_flex_ros import cli, schema
from rpr_flex_ros.errors import ParameterError
from rpr_flex_ros.model import params

BASE = (params.config_dir() / "manipulators" / "1rpr.yaml").read_text()
SPEC = """manipulators: [1rpr]
duration: 0.01
rate: 1000
"""
LINE_LIMIT = 600  # chars: a refusal quotes at most errors.QUOTE_CHARS of any value


def _laughs(levels: int = 9, width: int = 9, indent: str = "  ") -> str:
    """A billion-laughs mapping block: level k holds `width` aliases of level k - 1."""
    rows = [f"{indent}l0: &l0 [" + ", ".join(['"lol"'] * width) + "]"]
    rows += [f"{indent}l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]"
             for k in range(1, levels)]
    return "\n".join(rows) + "\n"


def _without(text: str, key: str) -> str:
    """The manipulator text without the top-level block `key:`."""
    out, skip = [], False
    for line in text.splitlines():
        if line.startswith(f"{key}:"):
            skip = True
            continue
        if skip and (line.startswith(" ") or not line.strip()):
            continue
        skip = False
        out.append(line)
    return "\n".join(out) + "\n"


BOMB_UNDER_NAME = "name:\n" + _laughs() + _without(BASE, "name")
FLOW_BOMB = "[" + ", ".join(
    [f"&a0 [{', '.join(['x'] * 9)}]"] +
    [f"&a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]) + "]"

MANIPULATOR_FILES = {
    # case: (file bytes, words the one line must contain)
    "billion laughs under name": (BOMB_UNDER_NAME.encode(), "aliases"),
    "billion laughs under link": (("link:\n" + _laughs() + _without(BASE, "link")).encode(),
                                  "aliases"),
    "recursive alias": (b"name: &a [*a]\n" + _without(BASE, "name").encode(), "recursive"),
    "10000 levels of nesting": (b"name: " + b"[" * 10000 + b"]" * 10000 + b"\n", "nested"),
    "2 MiB file": ((BASE + "#" * (2 << 20) + "\n").encode(), "KiB limit"),
    "random bytes": (random.Random(5).randbytes(3000), "not UTF-8"),
    "UTF-16 text": (BASE.encode("utf-16"), "not UTF-8"),
    "Latin-1 text": (BASE.replace("1-RPR", "1-RPR caf\u00e9").encode("latin-1"), "not UTF-8"),
    "NUL bytes in UTF-8": (BASE.replace("name:", "na\x00me:").encode(), "not valid YAML"),
    "empty file": (b"", "expected a mapping"),
    "a top-level list": (b"[1, 2, 3]\n", "expected a mapping"),
    "an unhashable key": (b"? [a, b]\n: 1\n" + BASE.encode(), "not valid YAML"),
    "a non-string key": (b"1: 2\n" + BASE.encode(), "unknown key"),
    "a 600 KB value": (BASE.replace("length: 0.2 ", "length: " + "9" * 600_000 + "x ", 1)
                       .encode(), "link.length"),
}


def _write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _check(line: str, path: Path, words: str) -> None:
    assert str(path) in line and words in line, line
    assert len(line) < LINE_LIMIT, f"{len(line)} chars"


def _cli_in_child(*args: str) -> subprocess.CompletedProcess:
    """rpr-flex in a child with 2 GiB of address space: an unbounded expansion dies of
    MemoryError there instead of taking the machine (main grew to 24 GB); the timeout is a
    watchdog for a regression, not a measurement."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
    return subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", *args],
                          capture_output=True, text=True, preexec_fn=limit, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})


@pytest.mark.parametrize("case", MANIPULATOR_FILES)
def test_hostile_manipulator_file_exits_2_with_one_line(tmp_path, case):
    data, words = MANIPULATOR_FILES[case]
    path = _write(tmp_path, "m.yaml", data)
    run = _cli_in_child("simulate", "-m", str(path), "--duration", "0.001")
    assert run.returncode == 2, run.stderr[-500:]
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    _check(lines[0], path, words)


@pytest.mark.parametrize("case", MANIPULATOR_FILES)
def test_nodes_loader_refuses_the_same_files(tmp_path, case):
    # simulator_node, trajectory_node and recorder_node load through parameters.manipulator
    from rpr_flex_ros.nodes import parameters
    data, words = MANIPULATOR_FILES[case]
    path = _write(tmp_path, "m.yaml", data)
    with pytest.raises(ParameterError) as err:
        parameters.manipulator({"manipulator": str(path), "overrides": None})
    _check(str(err.value), path, words)


def test_a_device_is_not_read_as_a_manipulator_file(one_line):
    # /dev/zero never ends: reading it whole would take all memory
    assert cli.main(["simulate", "-m", "/dev/zero"]) == 2
    _check(one_line(), Path("/dev/zero"), "not a regular file")


def test_a_directory_is_not_a_manipulator_file(tmp_path, one_line):
    assert cli.main(["simulate", "-m", str(tmp_path)]) == 2
    _check(one_line(), tmp_path, "directory")


OVERRIDE_TYPES = {
    # file change, override: the mapping the override goes through is not one
    "link: null": ("link: null", "link.diameter=0.01"),
    "link: 5": ("link: 5", "link.diameter=0.01"),
    "link: [1, 2]": ("link: [1, 2]", "link.diameter=0.01"),
    "trajectory: null": ("trajectory: null", "trajectory.frequency=5"),
    "load: text": ("load: text", "load.torque=1"),
}


@pytest.mark.parametrize("case", OVERRIDE_TYPES)
def test_override_through_a_non_mapping_is_a_parameter_error(tmp_path, case, one_line):
    block, override = OVERRIDE_TYPES[case]
    key = block.split(":")[0]
    path = _write(tmp_path, "m.yaml", (_without(BASE, key) + block + "\n").encode())
    assert cli.main(["simulate", "-m", str(path), "--set", override]) == 2
    line = one_line()
    assert f"'{key}'" in line and "not a mapping" in line, line


@pytest.mark.parametrize("value", [FLOW_BOMB, "&a [*a]", "[" * 5000 + "]" * 5000])
def test_hostile_set_value_is_refused_before_expansion(value):
    with pytest.raises(ParameterError, match="aliases|recursive|nested"):
        schema.parse_override(f"name={value}")


@pytest.mark.parametrize("key, words", [("1", "override key"), ("null", "override key"),
                                        ("[a]", "unhashable key")])
def test_spec_set_key_of_another_type_is_a_parameter_error(tmp_path, key, words, one_line):
    spec = _write(tmp_path, "s.yaml", (SPEC + f"set: {{{key}: 2}}\n").encode())
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    _check(one_line(), spec, words)


SPEC_FILES = {
    "billion laughs under name": (("name:\n" + _laughs() + SPEC).encode(), "aliases"),
    "billion laughs under description": (("description:\n" + _laughs() + SPEC).encode(),
                                         "aliases"),
    "billion laughs as axis values": (
        (SPEC + "axes:\n  platform.mass: " + FLOW_BOMB + "\n").encode(), "aliases"),
    "a name that is a list": ((SPEC + "name: [a, b]\n").encode(), "name: expected a string"),
    "2 MiB file": ((SPEC + "#" * (2 << 20) + "\n").encode(), "KiB limit"),
    "random bytes": (random.Random(6).randbytes(2000), "not UTF-8"),
    "Latin-1 text": ((SPEC + "description: caf\u00e9\n").encode("latin-1"), "not UTF-8"),
    "a 600 KB metric name": ((SPEC + "metrics: [" + "m" * 600_000 + "]\n").encode(),
                             "is not one of"),
    "keys of mixed types": ((SPEC + "1: 2\n").encode(), "unknown key"),
}


@pytest.mark.parametrize("case", SPEC_FILES)
def test_hostile_spec_exits_2_with_one_line(tmp_path, case):
    data, words = SPEC_FILES[case]
    spec = _write(tmp_path, "s.yaml", data)
    run = _cli_in_child("sweep", str(spec), "-o", str(tmp_path / "out"), "--quiet")
    assert run.returncode == 2, run.stderr[-500:]
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    _check(lines[0], spec, words)
    assert not (tmp_path / "out").exists()


def test_anchors_within_the_bound_still_load(tmp_path):
    # Aliases are not banned, only their expansion is bounded: a shared base joint works.
    text = BASE.replace("  - base_joint: [0.30000000000000004, -0.1732050807568877]",
                        "  - base_joint: &a1 [0.30000000000000004, -0.1732050807568877]")
    text = text.replace("  force: [0.0, 0.0]", "  force: &zero [0.0, 0.0]").replace(
        "  harmonic_force: [0.0, 0.0]", "  harmonic_force: *zero")
    path = _write(tmp_path, "m.yaml", text.encode())
    m = params.load(path)
    assert m.load.harmonic_force == m.load.force == (0.0, 0.0)
    assert m == params.load("1rpr").replace(name=m.name)


@pytest.mark.ros
@pytest.mark.parametrize("node, case", [("simulator", "billion laughs under name"),
                                        ("trajectory", "random bytes"),
                                        ("recorder", "Latin-1 text")])
def test_nodes_exit_2_with_one_error_line(tmp_path, node, case):
    # The reproduction: simulator_node -p manipulator:=bomb.yaml grew to 24 GB.
    from rpr_flex_ros.ros_env import ros_env
    data, words = MANIPULATOR_FILES[case]
    path = _write(tmp_path, "m.yaml", data)

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    args = [sys.executable, "-m", "rpr_flex_ros.nodes.start", node, "--ros-args", "-p",
            f"manipulator:={path}"]
    if node == "recorder":
        args += ["-p", f"output:={tmp_path / 'r.mcap'}"]
    run = subprocess.run(
        args, capture_output=True, text=True, preexec_fn=limit, timeout=120, cwd=tmp_path,
        env={**ros_env(log_dir=tmp_path / "log"), "PYTHONPATH": os.pathsep.join(sys.path)})
    assert run.returncode == 2, run.stderr[-500:]
    errors = [line for line in run.stderr.splitlines() if "[ERROR]" in line]
    assert len(errors) == 1 and "Traceback" not in run.stderr, run.stderr[-500:]
    _check(errors[0], path, words)
    assert _entries_without_log(tmp_path) == ["m.yaml"]  # the recorder made no bag


def _entries_without_log(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name != "log")
