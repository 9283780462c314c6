"""Do two checkouts publish the same messages? The simulator's drive sources run in each
(real processes, one DDS domain per run) and every message on the simulator's topics is
compared, topic by topic, bit for bit (and the trajectory node's /rpr/reference_pose where
it runs): the check that a refactor of the nodes changes no published value.

Payloads, not CDR bytes: the serialised padding is not initialised and differs from run to
run, so each message is decoded and its fields compared with their floats as IEEE bit
patterns (so -0.0 differs from 0.0, and a NaN from another NaN's payload).

    .venv/bin/python benchmarks/same_payloads.py CHECKOUT_A CHECKOUT_B [--duration 0.3]
        [--only internal topic ...]

Each CHECKOUT is a clone with its venv (`make setup`): its own console scripts run the
nodes. Prints one line per run and topic (messages in A and B, equal or where they differ
first) and exits 1 if any differ.
"""
from __future__ import annotations

import argparse
import array
import pickle
import signal
import struct
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # the test harness

from rclpy.serialization import deserialize_message  # noqa: E402

from rpr_flex_ros import topics  # noqa: E402
from rpr_flex_ros.nodes import messages  # noqa: E402
from rpr_flex_ros.ros_env import ros_env  # noqa: E402
from integration.harness import SCRIPTS, Proc, assert_clean_exit, ros_args  # noqa: E402

RECORDED = [t.name for t in topics.SIMULATOR_TOPICS]
FAST = {"real_time_factor": "0.0", "wait_for_subscribers": "1"}
EFFORT = {"actuation": "effort", **FAST}
# run name -> (simulator parameters, [(peer node, its parameters)], control service calls)
RUNS = {
    "internal": ({"manipulator": "3rpr", "reference_source": "internal", **FAST}, [], []),
    "topic": ({"manipulator": "3rpr", **FAST},
              [("trajectory_node", {"manipulator": "3rpr"})], []),
    # no controller: zero efforts, so the arm leaves its stroke at 0.057 s
    "effort_free": ({"manipulator": "3rpr_prismatic", "sync": "free", "duration": "0.05",
                     **EFFORT}, [], []),
    "lockstep_pd": ({"manipulator": "3rpr_prismatic", "sync": "lockstep", **EFFORT},
                    [("controller_node", {"manipulator": "3rpr_prismatic", "law": "pd"})], []),
    "lockstep_tip": ({"manipulator": "3rpr", "sync": "lockstep", **EFFORT},
                     [("controller_node", {"manipulator": "3rpr", "law": "tip"})], []),
    # paused at t = 0, three steps, a reset, then played to the end: the services' paths
    "services": ({"manipulator": "2rpr", "reference_source": "internal", "start_paused": "true",
                  **FAST}, [], ["step", "step", "step", "reset", "play"]),
    "services_topic": ({"manipulator": "1rpr", "start_paused": "true", **FAST},
                       [("trajectory_node", {"manipulator": "1rpr"})],
                       ["step", "step", "reset", "step", "play"]),
}
TIMEOUT = 120.0  # s for one run on a loaded machine


def canonical(value):
    """A message as nested tuples, floats as their IEEE bits: equal iff bit for bit equal."""
    if hasattr(value, "get_fields_and_field_types"):
        return tuple((f, canonical(getattr(value, f))) for f in value.get_fields_and_field_types())
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, array.array):
        return value.typecode, value.tobytes()
    if hasattr(value, "tobytes"):  # numpy arrays of the fixed-size fields
        return str(value.dtype), value.tobytes()
    if isinstance(value, (list, tuple)):
        return tuple(canonical(v) for v in value)
    return value


def recorded(name: str) -> list[str]:
    """The topics compared in a run: the simulator's, and the trajectory node's reference."""
    peers = [node for node, _ in RUNS[name][1]]
    return RECORDED + ([topics.REFERENCE_POSE.name] if "trajectory_node" in peers else [])


def run(checkout: Path, name: str, duration: float, work: Path) -> dict[str, list]:
    """The messages of one run with checkout's nodes: {topic: [canonical]}."""
    sim_params, peers, calls = RUNS[name]
    bin_dir = checkout / ".venv" / "bin"
    env = ros_env(log_dir=work / "roslog")  # a domain of its own (ros_env.Domain)
    out = work / f"{name}.pkl"
    started = []

    def start(argv):
        started.append(Proc([str(a) for a in argv], env))
        return started[-1]
    try:
        probe = start([bin_dir / "python", SCRIPTS["probe"], out]
                      + [f"{t}=0" for t in recorded(name)])
        probe.wait_for_line("probe: subscribed")
        for node, values in peers:
            start([bin_dir / node] + ros_args(**values))
        sim = start([bin_dir / "simulator_node"]
                    + ros_args(**{"duration": str(duration), **sim_params}))
        if calls:
            client = start([bin_dir / "python", SCRIPTS["control"], *calls])
            client.wait_for_line("control: done", TIMEOUT)
        assert_clean_exit(sim, timeout=TIMEOUT)
        probe.signal(signal.SIGINT)
        assert_clean_exit(probe, timeout=TIMEOUT)
    finally:
        for proc in started:
            proc.kill()
    with open(out, "rb") as f:
        raw = pickle.load(f)["messages"]
    return {t: [canonical(deserialize_message(b, messages.message_type(topics.BY_NAME[t])))
                for b in raw[t]] for t in recorded(name)}


def first_difference(a: list, b: list) -> str:
    if len(a) != len(b):
        return f"counts differ ({len(a)} vs {len(b)})"
    k = next(i for i, (x, y) in enumerate(zip(a, b)) if x != y)
    return f"message {k} differs"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--duration", type=float, default=0.3, help="s of sim time per run")
    ap.add_argument("--only", nargs="+", choices=tuple(RUNS), default=tuple(RUNS))
    args = ap.parse_args()
    differ = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            got = [run(c.resolve(), name, args.duration, Path(tmp) / f"{name}_{i}")
                   for i, c in enumerate((args.a, args.b))]
            for topic in recorded(name):
                a, b = got[0][topic], got[1][topic]
                same = a == b and len(a) > 0
                differ += not same
                print(f"{name:15s} {topic:22s} {len(a):6d} {len(b):6d}  "
                      + ("equal" if same else "EMPTY" if a == b else first_difference(a, b)),
                      flush=True)
    print("all equal" if not differ else f"{differ} topic(s) differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
