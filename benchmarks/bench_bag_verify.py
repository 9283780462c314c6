"""Cost of verifying a bag on every read (bag/verify.py): one pass over the file checking
every chunk CRC, the data section CRC and the summary CRC, before analyze/replay read it.

A bag of N /rpr/joint_states-sized messages (3-RPR: 7 joints; the pipeline records ~6
messages per sample) is written with the recorder's settings (zstd, 1 MiB chunks); then
timed: bag check's pass (records parsed and counted), opening a Bag (CRCs verified, chunks
not parsed, summary read), reading every message raw through it (what replay does) and
decoded (what analyze does).
Best of 3, CPU time of this process.

    .venv/bin/python benchmarks/bench_bag_verify.py [--messages 200000]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from rpr_flex_ros.bag.reader import Bag  # noqa: E402
from rpr_flex_ros.bag.verify import scan  # noqa: E402
from rpr_flex_ros.bag.writer import BagWriter  # noqa: E402


def best(action, repeat: int = 3) -> float:
    """Least CPU time (s, this process) of `repeat` runs: wall time on a shared machine
    measures the other processes."""
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        action()
        times.append(time.process_time() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=200_000)
    n = ap.parse_args().messages
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.mcap"
        payload = serialize_message(JointState(  # a 3-RPR joint state in CDR
            name=[f"joint_{i}" for i in range(7)], position=[0.1] * 7, velocity=[0.2] * 7,
            effort=[0.3] * 7))
        with BagWriter(path, flush_period=1e9) as bag:
            ch = bag.add_topic("/rpr/joint_states", "sensor_msgs/msg/JointState")
            for k in range(n):
                bag.write(ch, payload, log_time=k * 1_000_000, publish_time=k * 1_000_000)
        mib = path.stat().st_size / 2 ** 20
        verify = best(lambda: scan(path))
        open_ = best(lambda: Bag(path).close())

        def read_all():
            with Bag(path) as b:
                assert sum(1 for _ in b.raw()) == n

        read = best(read_all)

        def decode_all():
            with Bag(path) as b:
                assert sum(1 for _ in b.decoded()) == n

        decode = best(decode_all)
    print(f"{n} messages, {mib:.1f} MiB on disk ({n * len(payload) / 2 ** 20:.0f} MiB of "
          f"messages)")
    print(f"CPU s: bag check's pass (every record parsed and counted) {verify:.2f}; Bag() "
          f"open (CRCs verified, chunks not parsed) {open_:.2f}; open + read every message "
          f"(replay) {read:.2f}, the verification {100 * open_ / read:.0f} % of it; "
          f"per message read {1e6 * read / n:.2f} us; open + decode every message (analyze) "
          f"{decode:.2f}, per message {1e6 * decode / n:.2f} us")


if __name__ == "__main__":
    main()
