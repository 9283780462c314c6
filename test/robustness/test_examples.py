"""Issue 11, class 6: the README's `rpr-flex` examples and every `--help` example run, as
written, from a folder that holds what a checkout holds (msg_config/, copies of bags/).

Commands are taken from the README's indented code blocks and from the 'examples:' epilog of
every subcommand's --help. The README's placeholders are filled in (and only they): SPEC.yaml
is a 2-point SPEC, HOST:8786 a Dask LocalCluster started here, NAME that SPEC's name, and
run.mcap a copy of the committed 3-RPR bag (what the recorder example writes). The fast
variant: the folder's msg_config/studies/ SPECs keep two values per axis (a 40 mm centre
grid), so the shipped studies' commands run as written in seconds, not minutes."""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rpr_flex_ros import cli
from rpr_flex_ros.ros_env import ros_env

pytestmark = pytest.mark.slow  # runs every README and --help example (sweeps, a Dask cluster)

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
TINY = {"name": "tiny", "manipulators": ["1rpr"], "duration": 0.02, "rate": 1000,
        "axes": {"trajectory.frequency": [5, 10]}}


def readme_commands() -> list[str]:
    """Indented code-block lines that call rpr-flex (as .venv/bin/rpr-flex or rpr-flex)."""
    out = []
    for line in (REPO / "README.md").read_text().splitlines():
        text = line.strip()
        if line.startswith("    ") and re.match(r"(\.venv/bin/)?rpr-flex ", text):
            out.append(text.split("  #")[0].strip())
    return out


def help_commands() -> list[str]:
    """Every 'examples:' line of every subcommand's --help (the bag verbs included)."""
    parser = cli.Parser(prog="rpr-flex")
    sub = parser.add_subparsers(dest="command")
    import importlib
    for name in cli.COMMANDS:
        importlib.import_module(f"rpr_flex_ros.commands.{name}").register(sub)
    texts, parsers = [], list(sub.choices.values())
    while parsers:
        p = parsers.pop(0)
        texts.append(p.epilog or "")
        for action in p._actions:  # nested verbs (bag check)
            if hasattr(action, "choices") and isinstance(action.choices, dict):
                parsers += list(action.choices.values())
    return [line.strip() for text in texts for line in text.splitlines()
            if line.strip().startswith("rpr-flex ")]


def _fast(data: dict) -> dict:
    """The same SPEC with at most two values per axis."""
    axes = {}
    for key, raw in data.get("axes", {}).items():
        if isinstance(raw, list):
            raw = raw[:2]
        elif "step" in raw:
            raw = {**raw, "stop": raw["start"] + raw["step"]}
        else:
            raw = {"workspace_spacing": 0.04}
        axes[key] = raw
    return {**data, "axes": axes}


def _checkout(root: Path) -> Path:
    """A folder like a fresh checkout: msg_config/ (read only here) and copies of the bags."""
    shutil.copytree(REPO / "msg_config", root / "msg_config")
    for spec in (root / "msg_config" / "studies").glob("*.yaml"):
        spec.write_text(yaml.safe_dump(_fast(yaml.safe_load(spec.read_text()))))
    (root / "bags").mkdir()
    for bag in (REPO / "bags").glob("*.mcap"):
        shutil.copy(bag, root / "bags" / bag.name)
    shutil.copy(REPO / "bags" / "3rpr.mcap", root / "run.mcap")
    (root / "SPEC.yaml").write_text(json.dumps(TINY))
    return root


@pytest.fixture(scope="module")
def readme_dir(tmp_path_factory):
    return _checkout(tmp_path_factory.mktemp("readme"))


@pytest.fixture(scope="module")
def help_dir(tmp_path_factory):
    return _checkout(tmp_path_factory.mktemp("help"))


@pytest.fixture(scope="module")
def scheduler():
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def run(command: str, cwd: Path, **fill) -> subprocess.CompletedProcess:
    for placeholder, value in fill.items():
        command = command.replace(placeholder, value)
    env = ros_env(log_dir=cwd / "log" / "ros")
    env["PATH"] = f"{BIN}{os.pathsep}{env['PATH']}"
    command = command.removeprefix(".venv/bin/")
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)


def test_readme_has_examples_of_every_documented_command():
    used = {shlex.split(c.removeprefix(".venv/bin/"))[1] for c in readme_commands()}
    assert {"compare", "simulate", "workspace", "sweep", "sweep-report", "modes", "analyze",
            "bag", "replay"} <= used


@pytest.mark.parametrize("command", readme_commands())
def test_readme_example_runs(command, readme_dir, scheduler):
    p = run(command, readme_dir, **{"tcp://HOST:8786": scheduler, "out/sweeps/NAME":
                                  "out/sweeps/tiny"})
    assert p.returncode == 0, f"{command}\n{p.stderr[-3000:]}"
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("command", help_commands())
def test_help_example_runs(command, help_dir):
    p = run(command, help_dir)
    assert p.returncode == 0, f"{command}\n{p.stderr[-3000:]}"
    assert "Traceback" not in p.stderr
