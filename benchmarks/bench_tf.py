"""CPU time of the TF side per sample (model/frames.py + nodes/tf.py): the /tf transforms and
the URDF joint state of one state, and the URDF itself, per manipulator; with the share of
one core they take at the default tf_rate (50 Hz, as marker_rate) against a 1 kHz pipeline.
CPU time (time.process_time), so a loaded machine inflates it little; no message is
serialised or published here (that is rclpy's, measured by bench_topics once /tf is wired in).

    .venv/bin/python benchmarks/bench_tf.py [--samples 2000] [--exaggeration 10]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from rpr_flex_ros.model import kinematics, params, trajectory  # noqa: E402
from rpr_flex_ros.model.frames import Frames  # noqa: E402
from rpr_flex_ros.model.urdf import urdf  # noqa: E402
from rpr_flex_ros.nodes.tf import TfMessages  # noqa: E402

TF_RATE = 50.0  # Hz: the default the issue sets for /tf (as marker_rate)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--exaggeration", type=float, default=10.0)
    args = parser.parse_args()
    for name in params.MANIPULATORS:
        m = params.load(name)
        frames, start = Frames(m), time.process_time()
        text = urdf(frames)
        urdf_s = time.process_time() - start
        tf = TfMessages(frames)
        eta = np.full((m.n, m.r), 1e-5)
        x = kinematics.coordinates_from_modes(m, trajectory.driving(m, 0.01)[0], eta)
        start = time.process_time()
        for k in range(args.samples):
            tf.fill(k * 1_000_000, x, args.exaggeration)
        per = (time.process_time() - start) / args.samples
        print(f"{name}: {len(frames.names)} frames, {len(frames.moving)} moving joints: "
              f"/tf transforms + URDF joint state {per * 1e6:.0f} us CPU per TF sample, "
              f"{per * TF_RATE * 100:.2f} % of a core at {TF_RATE:g} Hz "
              f"({per * TF_RATE / 1000 * 1e6:.1f} us per 1 kHz sample); URDF "
              f"{len(text)} characters in {urdf_s * 1e3:.1f} ms CPU, once per run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
