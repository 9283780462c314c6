"""The paper's study: 1-RPR, 2-RPR, 3-RPR on the Eq (22) circle, side by side with its figures."""
from __future__ import annotations

from ..errors import RprFlexError
from ..model import params
from ..model.solver import Result, simulate
from .metrics import run_metrics

# Section 6 of the paper (mm): maximum and time-averaged deviation over the first 100 ms.
PAPER = {
    "1rpr": {"max_deviation_mm": 8.474, "mean_deviation_mm": 3.92},
    "2rpr": {"max_deviation_mm": 9.285, "mean_deviation_mm": 4.43},
    "3rpr": {"max_deviation_mm": 10.003, "mean_deviation_mm": 4.82},
}
STUDY_RATE = 10_000.0  # Hz: output grid of the offline study (peak under-read < 1e-4 mm)


def result_metrics(result: Result, window: float) -> dict:
    """The figures of a solver Result over 0 <= t <= window (metrics.run_metrics)."""
    return run_metrics(result.t, result.deviation, result.tip_deflection, result.actuator,
                       result.residual, window)


def paper_figures(name: str, m: params.Manipulator, window: float) -> dict:
    """The paper's figures for `name` if m runs the paper's study (the default trajectory of
    that manipulator over its default window), else {}: other figures have no paper value."""
    if name not in PAPER:
        return {}
    ref = params.load(name)
    return PAPER[name] if (m.trajectory == ref.trajectory and window == ref.study.window) else {}


def beside_paper(figures: dict, published: dict) -> dict:
    """figures with the paper's max and mean deviation beside them (paper_max_deviation_mm,
    paper_mean_deviation_mm; None where `published`, see paper_figures, has none)."""
    return {**figures, "paper_max_deviation_mm": published.get("max_deviation_mm"),
            "paper_mean_deviation_mm": published.get("mean_deviation_mm")}


def describe_trajectory(m: params.Manipulator) -> str:
    """'circle R = 30 mm at 10 Hz about (-30, 0) mm, phi_p = 0.7854 rad' (the actual one)."""
    tr = m.trajectory
    cx, cy = tr.centre_xy
    return (f"circle R = {tr.radius * 1e3:g} mm at {tr.frequency:g} Hz about "
            f"({cx * 1e3:g}, {cy * 1e3:g}) mm, phi_p = {tr.orientation:.4f} rad")


def run(duration: float | None = None, rate: float = STUDY_RATE, overrides=None,
        modes: int | None = None, progress=None) -> dict[str, dict]:
    """Metrics per manipulator (keys 1rpr, 2rpr, 3rpr) over each manipulator's study window.
    Errors name the manipulator they come from."""
    out = {}
    for name in params.MANIPULATORS:
        try:
            m = params.load(name, overrides, modes)
            span = duration if duration is not None else m.study.window
            res = simulate(m, span, rate)
        except RprFlexError as exc:
            raise type(exc)(f"{name}: {exc}") from None
        out[name] = result_metrics(res, min(span, m.study.window) if duration is None else span)
        if progress:
            progress(name, out[name])
    return out
