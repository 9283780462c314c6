"""The paper's study: 1-RPR, 2-RPR, 3-RPR on the Eq (22) circle, side by side with its figures."""
from __future__ import annotations

from .metrics import run_metrics
from .model import params
from .model.solver import Result, simulate

# Section 6 of the paper (mm): maximum and time-averaged deviation over the first 100 ms.
PAPER = {
    "1rpr": {"max_deviation_mm": 8.474, "mean_deviation_mm": 3.92},
    "2rpr": {"max_deviation_mm": 9.285, "mean_deviation_mm": 4.43},
    "3rpr": {"max_deviation_mm": 10.003, "mean_deviation_mm": 4.82},
}
STUDY_RATE = 10_000.0  # Hz: output grid of the offline study (peak under-read < 1e-4 mm)


def result_metrics(result: Result, window: float) -> dict:
    return run_metrics(result.t, result.deviation, result.tip_deflection, result.actuator,
                       result.residual, window)


def run(duration: float | None = None, rate: float = STUDY_RATE, overrides=None,
        modes: int | None = None, progress=None) -> dict[str, dict]:
    """Metrics per manipulator (keys 1rpr, 2rpr, 3rpr) over each manipulator's study window."""
    out = {}
    for name in params.MANIPULATORS:
        m = params.load(name, overrides, modes)
        span = duration if duration is not None else m.study.window
        res = simulate(m, span, rate)
        out[name] = result_metrics(res, min(span, m.study.window) if duration is None else span)
        if progress:
            progress(name, out[name])
    return out


def table(results: dict[str, dict]) -> str:
    """Plain-text table of the measured figures beside the paper's."""
    head = (f"{'manipulator':<12}{'max dev mm':>12}{'paper':>9}{'mean dev mm':>13}{'paper':>8}"
            f"{'max w1(l) mm':>14}{'residual m':>12}")
    lines = [head, "-" * len(head)]
    for name, r in results.items():
        p = PAPER.get(name, {})
        lines.append(
            f"{name:<12}{r['max_deviation_mm']:>12.4f}{p.get('max_deviation_mm', float('nan')):>9.3f}"
            f"{r['mean_deviation_mm']:>13.3f}{p.get('mean_deviation_mm', float('nan')):>8.2f}"
            f"{r['max_tip_deflection_mm']:>14.4f}{r['max_constraint_residual_m']:>12.1e}")
    return "\n".join(lines)
