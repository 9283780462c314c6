"""One command for the study pipeline: trajectory_node and simulator_node, same parameters.

    python -m rpr_flex_ros.nodes.launcher [--manipulator 2rpr] [--ros-args -p duration:=0.1 ...]

Both nodes get msg_config/pipeline.yaml, then the manipulator, then any --ros-args given
here (each node takes the parameters it declares). Ctrl-C / SIGTERM is passed on to them.
Exits with the simulator's code, or the trajectory node's if that one failed (e.g. a circle
outside the workspace). The ROS 2 launch file launch/pipeline.launch.py does the same in a
Jazzy workspace; nothing here needs it.
"""
from __future__ import annotations

import argparse
import signal
import subprocess
import sys

from ..model.params import config_dir

NODES = ("trajectory", "simulator")  # python -m rpr_flex_ros.nodes.start NODE
STOP_TIMEOUT = 10.0  # s for a node to exit after SIGINT


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    parser = argparse.ArgumentParser(prog="python -m rpr_flex_ros.nodes.launcher",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--manipulator", "-m", default=None,
                        help="1rpr | 2rpr | 3rpr or a manipulator YAML (default: params file)")
    parser.add_argument("--params-file", default=str(config_dir() / "pipeline.yaml"),
                        help="ROS params file for both nodes (default msg_config/pipeline.yaml)")
    args = parser.parse_args(argv[:split])
    ros = ["--ros-args", "--params-file", args.params_file]
    if args.manipulator:
        ros += ["-p", f"manipulator:={args.manipulator}"]
    ros += argv[split + 1:]
    procs = [subprocess.Popen([sys.executable, "-m", "rpr_flex_ros.nodes.start", node, *ros])
             for node in NODES]
    trajectory, simulator = procs

    def forward(signum, frame):
        for p in procs:
            if p.poll() is None:
                p.send_signal(signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, forward)
    while simulator.poll() is None and trajectory.poll() in (None, 0):
        try:
            simulator.wait(timeout=0.2)
        except subprocess.TimeoutExpired:
            pass
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=STOP_TIMEOUT))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(p.wait())
    return codes[0] if codes[0] else codes[1]


if __name__ == "__main__":
    sys.exit(main())
