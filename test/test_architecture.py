"""Architecture rules of docs/architecture.md that a refactoring could silently break."""
import ast
import subprocess
import sys
from pathlib import Path


def test_model_and_study_never_import_rclpy():
    # "The model holds no ROS": importing and running the physics must not load rclpy.
    code = ("import sys; from rpr_flex_ros.study import analysis, metrics, paper, report; "
            "from rpr_flex_ros.model import params, solver, minimal; "
            "from rpr_flex_ros.control import command, laws, loop, reference; "
            "solver.simulate(params.load('1rpr'), 0.002, 1000.0); "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# Start-up: a command imports what it uses when it runs, not when the CLI is built.
_HEAVY = ("scipy", "matplotlib", "mcap", "mcap_ros2", "pyarrow", "dask", "rclpy", "sympy")


def test_command_modules_import_no_heavy_library():
    # Each command module in turn (cumulatively, so the first offender is the one named).
    from rpr_flex_ros.cli import COMMANDS
    code = ("import sys, importlib\n"
            f"for name in {COMMANDS!r}:\n"
            "    importlib.import_module('rpr_flex_ros.commands.' + name)\n"
            f"    heavy = sorted(m for m in {_HEAVY!r} if m in sys.modules)\n"
            "    print(name, *heavy)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.split("\n")[:len(COMMANDS)]
    assert lines == list(COMMANDS), out.stdout


def test_short_simulate_loads_only_its_own_command():
    # `rpr-flex simulate` builds the parser of simulate alone and runs without scipy & co.
    from rpr_flex_ros.cli import COMMANDS
    code = ("import sys; from rpr_flex_ros.cli import main; "
            "rc = main(['simulate', '-m', '1rpr', '--duration', '0.001']); "
            f"print('loaded:', rc, *sorted(m for m in {_HEAVY!r} if m in sys.modules), "
            f"*[c for c in {COMMANDS!r} if 'rpr_flex_ros.commands.' + c in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines()[-1].split() == ["loaded:", "0", "simulate"], out.stdout


def test_the_topic_contract_is_plain_data_and_every_profile_comes_from_it():
    # topics.py names each topic's QoS without rclpy; nodes/qos.py converts it (one truth):
    # the latched command is transient local in both, the state topics volatile.
    code = ("import sys; from rpr_flex_ros import topics; print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from rclpy.qos import DurabilityPolicy
    from rpr_flex_ros import topics
    from rpr_flex_ros.nodes import qos
    for t in topics.ALL:
        want = DurabilityPolicy.TRANSIENT_LOCAL if t.qos.latched else DurabilityPolicy.VOLATILE
        assert qos.publisher(t).durability == qos.subscriber(t).durability == want, t.name
    assert topics.ACTUATOR_COMMAND.qos.latched and not topics.PLATFORM_POSE.qos.latched


# Import rules read from the sources (every import, a deferred one inside a function too).
PACKAGE = Path(__file__).resolve().parents[1] / "rpr_flex_ros"


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(absolute module, imported names) of every import statement of one source file."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] \
                if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            names = [alias.name for alias in node.names]
            out.append((target, names))
            out += [(f"{target}.{n}", []) for n in names]  # `from . import x`: module x
    return out


def _sources(folder: str = "") -> dict[str, Path]:
    root = PACKAGE / folder
    return {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts): p
            for p in sorted(root.rglob("*.py"))}


def test_bag_imports_no_control_and_no_study():
    # bag/ is MCAP I/O: what a run means (laws, figures, reports) is for its callers
    bad = [(name, target) for name, path in _sources("bag").items()
           for target, _ in _imports(path)
           if target.startswith(("rpr_flex_ros.control", "rpr_flex_ros.study"))]
    assert not bad


def test_no_module_imports_a_private_name_of_another():
    # a `_name` is its module's own (params._p, params._build were imported by control/);
    # what others need has a public name (schema.field, schema.build). A private module
    # (model/_clib.py) is its package's: its siblings may import it.
    modules = _sources()
    bad = [(name, target, n) for name, path in modules.items()
           for target, names in _imports(path) if target.startswith("rpr_flex_ros")
           for n in names if n.startswith("_") and not n.startswith("__")
           and not (f"{target}.{n}" in modules and name.rpartition(".")[0] == target)]
    assert not bad


def test_model_has_no_import_circle():
    # model/ modules form a DAG (a deferred import would hide a circle, so those count too)
    sources = {name: path for name, path in _sources("model").items()
               if not name.endswith("__init__")}
    graph = {name: {t for t, _ in _imports(path) if t in sources and t != name}
             for name, path in sources.items()}
    state: dict[str, int] = {}

    def visit(node, trail):
        state[node] = 1
        for nxt in sorted(graph[node]):
            assert state.get(nxt) != 1, " -> ".join(trail + [node, nxt])
            if nxt not in state:
                visit(nxt, trail + [node])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert graph["rpr_flex_ros.model.trajectory"] and graph["rpr_flex_ros.model.kinematics"]
