"""Entry points of the node processes: the stop flag first, then the heavy imports.

Importing rclpy, numpy and the model takes ~0.4 s; a Ctrl-C in that time would otherwise
print a KeyboardInterrupt traceback (a SIGTERM kill the process). The console scripts
(simulator_node, trajectory_node, recorder_node, controller_node) and `python -m rpr_flex_ros.nodes.start
NODE [--ros-args ...]` install the SIGINT/SIGTERM handlers before importing anything else,
and a node whose stop came during start-up exits 0 without starting. `NODE --help` (-h)
before any --ros-args prints the node's parameters and exits 0 without starting it.
"""
from __future__ import annotations

import importlib
import sys

from .stop import Stop

NODES = ("simulator", "trajectory", "recorder", "controller")
# where each node's parameter specs are: (module of this package, attribute)
SPECS = {"simulator": ("parameters", "SIMULATOR"), "trajectory": ("parameters", "TRAJECTORY"),
         "recorder": ("recorder", "RECORDER"), "controller": ("parameters", "CONTROLLER")}


def _help(node: str) -> int:
    from .parameters import help_text
    module, attribute = SPECS[node]
    summary = importlib.import_module(f"{__package__}.{node}").__doc__.split("\n\n")[0]
    specs = getattr(importlib.import_module(f"{__package__}.{module}"), attribute)
    print(help_text(f"{node}_node", summary, specs))
    return 0


def _main(node: str, args=None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "--help" in own or "-h" in own:
        return _help(node)
    stop = Stop()
    try:
        return importlib.import_module(f"{__package__}.{node}").main(args, stop)
    finally:
        stop.ignore()


def simulator() -> int:
    """Console script simulator_node."""
    return _main("simulator")


def trajectory() -> int:
    """Console script trajectory_node."""
    return _main("trajectory")


def recorder() -> int:
    """Console script recorder_node."""
    return _main("recorder")


def controller() -> int:
    """Console script controller_node."""
    return _main("controller")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in NODES:
        sys.exit(f"usage: python -m {__spec__.name} {{{','.join(NODES)}}} [--ros-args ...]")
    sys.exit(_main(sys.argv.pop(1)))
