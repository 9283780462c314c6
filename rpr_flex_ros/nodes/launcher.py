"""One command for the study pipeline: trajectory_node and simulator_node, same parameters.

    python -m rpr_flex_ros.nodes.launcher [--manipulator 2rpr] [--namespace NS] [--law pd]
                                          [--loop lockstep] [--ros-args -p duration:=0.1 ...]

--law pd | tip (or a plugin's name, or module:Class) closes the loop: the simulator runs that
controller plugin in its own loop (parameter controller); with --loop lockstep controller_node
runs it beside the simulator (actuation effort, sync lockstep) and ends the run with its code
if it fails.

Both nodes get msg_config/pipeline.yaml, then the manipulator, then any --ros-args given
here (each node takes the parameters it declares). The pair runs in a namespace of its own
(default /rpr_<pid>; --namespace / = none): every topic, /clock included, lies under it, so
two launchers on one ROS domain never mix. Ctrl-C / SIGTERM is passed on to them. Exits with
the simulator's code, or the trajectory (or controller) node's if that one failed (e.g. a
circle outside the workspace); a node that died by a signal is named with it, and the exit
is 128 + signal.
The ROS 2 launch file launch/pipeline.launch.py does the same in a Jazzy workspace; nothing
here needs it.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys

from ..model.params import config_dir
from ..control import LOOPS

NODES = ("trajectory", "simulator")  # python -m rpr_flex_ros.nodes.start NODE
CONTROLLER = "controller"            # the third node of a closed loop (--law)
STOP_TIMEOUT = 10.0  # s for a node to exit after SIGINT
NAME = "launcher"


def namespace_args(namespace: str) -> list[str]:
    """Remaps putting a node and its /clock (sim time) into namespace ('/' = none)."""
    ns = "/" + namespace.strip("/")
    return [] if ns == "/" else ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]


def how(name: str, code: int) -> str:
    """How a node process ended, in words (exit code or the signal that killed it)."""
    if code < 0:
        return f"{name}_node was killed by {signal.Signals(-code).name}"
    return f"{name}_node exited {code}"


def main(argv: list[str] | None = None) -> int:
    """Start the pipeline's nodes as processes, supervise them, stop them together."""
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    parser = argparse.ArgumentParser(prog="python -m rpr_flex_ros.nodes.launcher",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--manipulator", "-m", default=None,
                        help="1rpr | 2rpr | 3rpr or a manipulator YAML (default: params file)")
    parser.add_argument("--params-file", default=str(config_dir() / "pipeline.yaml"),
                        help="ROS params file for both nodes (default msg_config/pipeline.yaml)")
    parser.add_argument("--namespace", default=f"/rpr_{os.getpid()}",
                        help="ROS namespace of this pipeline's nodes and topics "
                             "(default /rpr_<pid>; / = none, topics at /rpr/..., /clock)")
    parser.add_argument("--law", default=None,
                        help="pd | tip | a plugin name | module:Class: a closed loop with this "
                             "controller plugin; default: the prescribed motion")
    parser.add_argument("--loop", choices=LOOPS, default=LOOPS[0],
                        help=f"with --law: {LOOPS[0]} = the simulator runs the plugin in its "
                             "own loop (default); lockstep = controller_node runs it, over "
                             "topics")
    args = parser.parse_args(argv[:split])
    ros = ["--ros-args", "--params-file", args.params_file, *namespace_args(args.namespace)]
    if args.manipulator:
        ros += ["-p", f"manipulator:={args.manipulator}"]
    names, extra = NODES, {}
    if args.law and args.loop == "lockstep":  # each node is given only what it declares
        names += (CONTROLLER,)                  # (another name would be warned of)
        extra = {"simulator": ["-p", "actuation:=effort", "-p", "sync:=lockstep"],
                 CONTROLLER: ["-p", f"law:={args.law}"]}
    elif args.law:
        extra = {"simulator": ["-p", f"controller:={args.law}"]}
    print(f"[INFO] [{NAME}]: pipeline in namespace {'/' + args.namespace.strip('/')}",
          file=sys.stderr, flush=True)
    procs = [subprocess.Popen([sys.executable, "-m", "rpr_flex_ros.nodes.start", node, *ros,
                               *extra.get(node, ()), *argv[split + 1:]])
             for node in names]
    simulator = procs[names.index("simulator")]
    others = [p for name, p in zip(names, procs) if name != "simulator"]

    def forward(signum, frame):
        for p in procs:
            if p.poll() is None:
                p.send_signal(signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, forward)
    while simulator.poll() is None and all(p.poll() in (None, 0) for p in others):
        try:
            simulator.wait(timeout=0.2)
        except subprocess.TimeoutExpired:
            pass
    failed = [(n, p.returncode) for n, p in zip(names, procs) if p.returncode]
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
    for sig in (signal.SIGINT, signal.SIGTERM):  # the run is over: a late Ctrl-C changes
        signal.signal(sig, signal.SIG_IGN)       # nothing (and must not kill us by signal)
    failed = failed or [(n, c) for n, c in zip(names, codes) if c]
    for name, code in failed:
        print(f"[ERROR] [{NAME}]: {how(name, code)}", file=sys.stderr, flush=True)
    # the node that failed first decides; trajectory first as before (its error is the cause)
    code = failed[0][1] if failed else 0
    return 128 - code if code < 0 else code


if __name__ == "__main__":
    sys.exit(main())
