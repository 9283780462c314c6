"""What the views cost the simulator per 1 kHz sample (issue 19): nodes/outputs.py's publish of
every state topic for 1000 samples of a 3-RPR run, with no views (tf_rate 0, marker_rate 0),
the markers alone (50 Hz, their paths in every 10th array), /tf with the URDF joint state
alone (50 Hz), both at their defaults, and /tf on every sample as a bound; CPU time of the
publishing thread (time.thread_time), min and median of 7 trials taken in turn, in process
(a real rclpy node and publishers, no subscriber: DDS delivery is bench_topics'). The
difference to "no views" is what each view adds to the simulator's ~1 ms per sample budget.

/tf needs tf2_msgs (no wheel): run it with the Jazzy tools' Python, which has it, else /tf
is left out (the line says so):

    source "$(test/jazzy/venv.sh ../shared/jazzy)/jazzy_setup.bash"
    PYTHONPATH=$PWD:$PYTHONPATH python benchmarks/bench_views.py [--manipulator 3rpr]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import rclpy  # noqa: E402

from rpr_flex_ros.model import params, solver  # noqa: E402
from rpr_flex_ros.nodes.outputs import SampleOutputs  # noqa: E402
from rpr_flex_ros.nodes.tf import TfMessages  # noqa: E402

RATE = 1000.0  # Hz, the default publish rate
SAMPLES = 1000
TRIALS = 7
SETTINGS = {  # name: (marker_rate, tf_rate), Hz
    "no views": (0.0, 0.0), "markers 50 Hz": (50.0, 0.0), "/tf 50 Hz": (0.0, 50.0),
    "defaults (both 50 Hz)": (50.0, 50.0), "/tf 1000 Hz": (0.0, 1000.0)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--manipulator", default="3rpr")
    args = ap.parse_args()
    rclpy.init(args=[])
    node = rclpy.create_node("bench_views")
    m = params.load(args.manipulator)
    sim = solver.Simulation(m)
    rows = [sim.advance((k + 1) / RATE) for k in range(SAMPLES)]
    outs = {}
    for name, (markers, tf) in SETTINGS.items():
        outs[name] = SampleOutputs(node, m, RATE)
        outs[name].set_rates(markers, tf)
    cpu = {name: [] for name in SETTINGS}
    for _ in range(TRIALS):  # in turn: a change of load spreads over every setting
        for name, out in outs.items():
            start = time.thread_time()
            for k, res in enumerate(rows, 1):
                out.publish(k, res)
            cpu[name].append((time.thread_time() - start) / SAMPLES * 1e6)
    print(f"{args.manipulator}, {SAMPLES} samples at {RATE:g} Hz, "
          + ("/tf published" if TfMessages.available else "tf2_msgs missing: no /tf (the URDF "
             "joint state only)")
          + f"; us of CPU per sample to publish it, min / median of {TRIALS} (thread time)")
    base = min(cpu["no views"])
    for name, values in cpu.items():
        extra = "" if name == "no views" else f"   views: +{min(values) - base:6.1f} us"
        print(f"  {name:24s} {min(values):7.1f} / {statistics.median(values):7.1f}{extra}")
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
