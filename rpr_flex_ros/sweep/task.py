"""The work of one grid point: what a pool process or a Dask worker runs.

A task carries the validated parameter set itself (Manipulator.to_dict()), not a file name,
so a remote worker computes exactly what the SPEC check accepted. Failures the model
raises on purpose (a chain leaves its stroke, drift) become a failed row with the reason.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import RprFlexError
from ..study.metrics import run_metrics
from ..model import params

NATURAL_FREQUENCY = "first_natural_frequency_Hz"


def _run_metric_names() -> tuple[str, ...]:
    """The keys run_metrics returns (asked of run_metrics itself, so there is one list)."""
    t = np.array([0.0, 1.0])
    return tuple(run_metrics(t, t * 0, np.zeros((2, 1)), np.zeros((2, 3)), t * 0, 1.0))


RUN_METRICS = _run_metric_names()
METRICS = RUN_METRICS + (NATURAL_FREQUENCY,)


@dataclass(frozen=True)
class Task:
    """One simulation: parameters, simulated duration (s), output rate (Hz), metric window
    (s) and the metric names to record."""
    params: dict
    duration: float
    rate: float
    window: float
    metrics: tuple[str, ...]


def evaluate(task: Task) -> dict:
    """Metrics of one point: {'status': 'ok' | 'failed', 'reason': text or None, metric: value}.
    Deterministic: the same task gives the same numbers on any worker."""
    from ..model.minimal import natural_frequencies
    from ..model.solver import simulate
    from ..study.paper import result_metrics
    out = {"status": "ok", "reason": None, **{name: None for name in task.metrics}}
    m = params.from_dict(task.params)
    try:
        if NATURAL_FREQUENCY in task.metrics:
            out[NATURAL_FREQUENCY] = float(natural_frequencies(m)[0])
        wanted = [name for name in task.metrics if name in RUN_METRICS]
        if wanted:
            figures = result_metrics(simulate(m, task.duration, task.rate), task.window)
            out.update({name: figures[name] for name in wanted})
    except RprFlexError as exc:
        out.update({"status": "failed", "reason": str(exc)})  # metrics not reached stay None
    return out


