"""Recorder throughput: messages/s that recorder_node sustains without losing one.

A publisher process (test/bag/publisher.py) sends /clock, /rpr/platform_pose and
/rpr/joint_states at R samples/s (3 R messages/s, reliable, depth 1000) for SECONDS; the bag
is counted. R rises until messages are missing. Then the real thing: the demo's recording
(recorder, trajectory and simulator processes) of the 3-RPR paced at real time for
--pipeline seconds of sim time (default 10), every topic counted against the samples run.

    .venv/bin/python benchmarks/bench_recorder.py [--pipeline 10]
"""
from __future__ import annotations

import argparse
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from rpr_flex_ros import topics  # noqa: E402
from rpr_flex_ros.bag.reader import Bag  # noqa: E402
from rpr_flex_ros.commands import demo  # noqa: E402
from rpr_flex_ros.ros_env import ros_env  # noqa: E402

PUBLISHER = ROOT / "test" / "bag" / "publisher.py"
SECONDS = 4.0
# the topics of one message per sample (the rest: the preview, markers, the views)
PER_SAMPLE = {t.name for t in (topics.CLOCK, topics.JOINT_STATES, topics.MODAL_STATES,
                               topics.TIP_DEFLECTION, topics.PLATFORM_POSE,
                               topics.REFERENCE_POSE)}
RATES = (1000, 2000, 3000, 4000, 5000, 6000)  # samples/s; 3 messages each


def trial(rate: int, folder: Path) -> tuple[int, int, float]:
    """(messages sent, messages recorded, publishing wall time s) at `rate` samples/s."""
    env = ros_env(log_dir=folder / "roslog")
    bag = folder / f"bench_{rate}.mcap"
    count = int(rate * SECONDS)
    rec = subprocess.Popen([sys.executable, "-m", "rpr_flex_ros.nodes.start", "recorder",
                            "--ros-args",
                            "-p", f"output:={bag}",
                            "-p", "topics:=[/clock,/rpr/platform_pose,/rpr/joint_states]"],
                           env=env, stderr=subprocess.DEVNULL)
    pub = subprocess.Popen([sys.executable, str(PUBLISHER), str(count), str(rate)], env=env,
                           stderr=subprocess.PIPE, text=True)
    pub.stderr.readline()  # "started": its subscriber matched
    t0 = time.monotonic()
    pub.wait(timeout=120)  # it ends once the recorder acknowledged every message
    wall = time.monotonic() - t0
    time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    with Bag(bag) as b:
        got = sum(b.counts.values())
    return 3 * count, got, wall


def pipeline(seconds: float, folder: Path) -> None:
    """Record the 3-RPR pipeline at real_time_factor 1 and count what the bag holds."""
    bag, log_path = folder / "pipeline.mcap", folder / "pipeline.log"
    with open(log_path, "w") as log:
        demo.record("3rpr", bag, seconds, 1.0, ros_env(log_dir=folder / "roslog"), log)
    achieved = re.search(r"wall: real-time factor ([0-9.]+)", log_path.read_text()).group(1)
    samples = round(seconds * demo.RATE) + 1
    with Bag(bag) as b:
        counts = b.counts
    print(f"3-RPR pipeline recorded for {seconds:g} s of sim time at real-time factor 1 "
          f"(achieved {achieved}): {sum(counts.values())} messages")
    for topic, count in counts.items():
        expected = samples if topic in PER_SAMPLE else None
        lost = "" if expected is None else f"  lost {expected - count}"
        print(f"  {topic:24s}{count:>8}{lost}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pipeline", type=float, default=10.0,
                    help="s of sim time of the recorded 3-RPR pipeline run (0 = skip)")
    ap.add_argument("--page-rows", action="store_true",
                    help="end with the throughput as a performance page row (page_rows.py)")
    args = ap.parse_args()
    best = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'samples/s':>10}{'sent msg':>10}{'recorded':>10}{'lost':>7}{'msg/s':>9}")
        for rate in RATES:
            sent, got, wall = trial(rate, Path(tmp))
            achieved = sent / wall
            print(f"{rate:>10}{sent:>10}{got:>10}{sent - got:>7}{achieved:>9.0f}", flush=True)
            if got != sent:
                break
            best = max(best, achieved)
    print(f"recorder throughput without loss: {best:.0f} messages/s sustained over "
          f"{SECONDS:.0f} s (3 topics, 2 cores shared with the publisher)")
    if args.pipeline > 0:
        with tempfile.TemporaryDirectory() as tmp:
            pipeline(args.pipeline, Path(tmp))
    if args.page_rows:
        from page_rows import emit, row
        emit([row("Recorder", "messages/s recorded without loss (3 topics, publisher process)",
                  f"{best:.0f}", "", "", "benchmarks/bench_recorder.py")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
