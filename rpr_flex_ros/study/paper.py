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


# Not compared with the paper's parameters: a label, the numerics (any method and
# tolerance within the error budget computes the same run) and the window (compared as the
# window the figures cover).
UNCOMPARED = ("name", "solver", "study")


def _flat(data: dict, prefix: str = "") -> dict:
    """{dotted key: value} of a nested parameter dict (lists as values)."""
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def differences(name: str, m: params.Manipulator, window: float) -> list[str]:
    """What keeps the run of m over [0, window] from being the paper's study of `name`:
    one 'key = value (the paper's value)' per differing parameter, in file order ([] for the
    paper's own; e.g. a closed loop differs in actuation.mode)."""
    if name not in PAPER:
        return [f"manipulator {name} (the paper's: {', '.join(PAPER)})"]
    ref = params.load(name)
    mine, paper = (_flat({k: v for k, v in x.to_dict().items() if k not in UNCOMPARED})
                   for x in (m, ref))
    out = [f"{key} = {mine.get(key)!r} (the paper's {paper.get(key)!r})"
           for key in dict.fromkeys([*paper, *mine]) if mine.get(key) != paper.get(key)]
    if window != ref.study.window:
        out.append(f"window = {window:g} s (the paper's {ref.study.window:g} s)")
    return out


def paper_figures(name: str, m: params.Manipulator, window: float) -> dict:
    """The paper's figures for `name` if m runs the paper's study (every parameter of that
    manipulator's file but the numerics, over its window: differences() is empty), else {}:
    other runs have no paper value."""
    return {} if differences(name, m, window) else PAPER[name]


def beside_paper(figures: dict, published: dict, differs: list[str] | None = None) -> dict:
    """figures with the paper's max and mean deviation beside them (paper_max_deviation_mm,
    paper_mean_deviation_mm; None where `published`, see paper_figures, has none) and, where
    it has none, why not (paper_differs: differences())."""
    out = {**figures, "paper_max_deviation_mm": published.get("max_deviation_mm"),
           "paper_mean_deviation_mm": published.get("mean_deviation_mm")}
    if differs:
        out["paper_differs"] = list(differs)
    return out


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
