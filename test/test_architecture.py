"""Architecture rules of DESIGN.md that a refactoring could silently break."""
import subprocess
import sys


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
