"""Architecture rules of DESIGN.md that a refactoring could silently break."""
import subprocess
import sys


def test_model_and_study_never_import_rclpy():
    # "The model holds no ROS": importing and running the physics must not load rclpy.
    code = ("import sys; from rpr_flex_ros import study, metrics; "
            "from rpr_flex_ros.model import params, solver, minimal; "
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
    code = ("import sys; from rpr_flex_ros.cli import main; "
            "rc = main(['simulate', '-m', '1rpr', '--duration', '0.001']); "
            f"print(rc, *sorted(m for m in {_HEAVY!r} if m in sys.modules), "
            "*sorted(m for m in sys.modules if m.startswith('rpr_flex_ros.commands.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0", "rpr_flex_ros.commands.simulate"]
