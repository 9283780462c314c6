"""SPEC files: parse, expand and validate a sweep before any simulation runs.

    name: frequency                 # study name (default: the file's stem)
    description: ...                # free text for the report
    manipulators: [1rpr, 2rpr, 3rpr]  # names or manipulator YAML paths
    duration: 0.1                   # s simulated from t = 0
    rate: 10000                     # Hz output samples (peaks are read on this grid)
    window: 0.1                     # s metric window (default: duration)
    set: {model.modes: 3}           # fixed overrides for every point
    axes:                           # dotted parameter keys, see grid.py
      trajectory.frequency: {start: 2, stop: 30, step: 1}
    metrics: [max_deviation_mm, first_natural_frequency_Hz]   # default: all

Every point's parameter set is loaded through params.load (unknown keys and ranges) and its
trajectory through kinematics.check_trajectory (workspace) here, so a bad SPEC fails with
one line naming the point before any work.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from .. import inputs
from ..errors import ParameterError, RprFlexError, quote
from ..model import params
from ..model.kinematics import check_trajectory
from ..model.solver import MAX_SAMPLES
from . import grid
from .task import METRICS, Task

KEYS = {"name", "description", "manipulators", "duration", "rate", "window", "set", "axes",
        "metrics"}


@dataclass(frozen=True)
class Point:
    """One grid point: position in the grid, manipulator label, axis values, the task, and
    the key that identifies its result in the store (hash of everything the task computes)."""
    index: int
    manipulator: str
    values: dict
    task: Task
    key: str


@dataclass(frozen=True)
class Spec:
    name: str
    description: str
    manipulators: tuple[str, ...]
    duration: float
    rate: float
    window: float
    fixed: dict
    axes: dict[str, list]
    metrics: tuple[str, ...]
    points: tuple[Point, ...]
    source: dict  # the SPEC as read, for the report and the output directory


def _positive(data: dict, key: str, where: str, unit: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise ParameterError(f"{where}: '{key}' must be a number > 0 {unit}, got {quote(value)}")
    return float(value)


def task_key(task: Task) -> str:
    text = json.dumps([task.params, task.duration, task.rate, task.window, task.metrics],
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _label(manipulator: str) -> str:
    return manipulator if manipulator in params.MANIPULATORS else Path(manipulator).stem


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items()) or "no axis values"


def from_dict(data, where: str = "SPEC", base_dir: Path | None = None) -> Spec:
    """Validated Spec with every point expanded and checked (ParameterError/WorkspaceError)."""
    if not isinstance(data, dict):
        raise ParameterError(f"{where}: expected a mapping at the top level")
    unknown = [key for key in data if key not in KEYS]
    if unknown:
        raise ParameterError(f"{where}: unknown key {quote(unknown[0])} "
                             f"(known: {', '.join(sorted(KEYS))})")
    for key in ("name", "description"):
        if not isinstance(data.get(key, ""), str):
            raise ParameterError(f"{where}: '{key}' must be a string, got {quote(data[key])}")
    names = data.get("manipulators")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ParameterError(f"{where}: 'manipulators' must be a non-empty list of names or paths")
    if base_dir is not None:  # relative manipulator paths are relative to the SPEC file
        names = [n if n in params.NAMED or Path(n).is_absolute() else str(base_dir / n)
                 for n in names]
    duration = _positive(data, "duration", where, "s")
    rate = _positive(data, "rate", where, "Hz")
    window = _positive(data, "window", where, "s") if "window" in data else duration
    if window > duration:
        raise ParameterError(f"{where}: window = {window:g} s exceeds duration = {duration:g} s")
    if duration * rate > MAX_SAMPLES:
        raise ParameterError(f"{where}: duration x rate = {duration * rate:g} samples per point "
                             f"exceeds the limit of {MAX_SAMPLES:g} held in memory")
    if round(duration * rate) < 1:
        raise ParameterError(f"{where}: duration = {duration:g} s holds no sample at {rate:g} Hz")
    fixed = data.get("set") or {}
    axes_raw = data.get("axes") or {}
    for key, value in (("set", fixed), ("axes", axes_raw)):
        if not isinstance(value, dict):
            raise ParameterError(f"{where}: '{key}' must be a mapping of dotted keys")
    metrics = data.get("metrics", list(METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise ParameterError(f"{where}: 'metrics' must be a non-empty list")
    for name in metrics:
        if name not in METRICS:
            raise ParameterError(f"{where}: unknown metric {quote(name)} "
                                 f"(known: {', '.join(METRICS)})")
    overlap = [key for key in fixed if key in axes_raw]
    if overlap:
        raise ParameterError(f"{where}: {quote(overlap[0])} is both in 'set' and in 'axes'")
    try:
        bases = [params.load(n, fixed) for n in names]
    except RprFlexError as exc:
        raise type(exc)(f"{where}: set: {exc}") from None
    axes = {key: grid.axis_values(key, raw, bases, duration) for key, raw in axes_raw.items()}
    try:
        grid.check_size(len(names), axes)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    points, seen = [], {}
    for name in names:
        for values in grid.product(axes):
            label = _label(name)
            try:
                m = params.load(name, {**fixed, **values})
                check_trajectory(m, duration)
            except RprFlexError as exc:
                raise type(exc)(f"{where}: {label} at {_describe(values)}: {exc}") from None
            task = Task(m.to_dict(), duration, rate, window, tuple(metrics))
            key = task_key(task)
            if key in seen:
                raise ParameterError(f"{where}: {label} at {_describe(values)} repeats the point "
                                     f"{_describe(seen[key])}")
            seen[key] = values
            points.append(Point(len(points), label, values, task, key))
    return Spec(str(data.get("name") or where), str(data.get("description") or ""),
                tuple(_label(n) for n in names), duration, rate, window, dict(fixed), axes,
                tuple(metrics), tuple(points), data)


def load(path: str | Path) -> Spec:
    """Read and validate a SPEC YAML file (name defaults to the file's stem)."""
    path = Path(path)
    data = inputs.load_yaml(path, "SPEC")
    if isinstance(data, dict):
        data.setdefault("name", path.stem)
    return from_dict(data, str(path), path.parent)
