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

The file's own keys are a schema dataclass (File: types, ranges, choices, unknown keys), its
samples are bounded by solver.check_samples, every point's parameter set is loaded through
params.load (unknown keys and ranges) and its trajectory through trajectory.check_trajectory
(workspace) here, so a bad SPEC fails with one line naming the point before any work.
"""
from __future__ import annotations

import hashlib
import json
import typing
from dataclasses import dataclass
from pathlib import Path

from .. import inputs, schema
from ..errors import ParameterError, RprFlexError, quote
from ..model import params
from ..model.solver import check_samples
from ..model.trajectory import check_trajectory
from ..schema import field
from . import grid
from .task import METRICS, Task


@dataclass(frozen=True)
class File:
    """The keys of a SPEC file (see the module's docstring), before the grid is expanded."""
    manipulators: tuple[str, ...] = field("-", "names (1rpr, ...) or manipulator YAML paths, "
                                          "relative to the SPEC file", nonempty=True)
    duration: float = field("s", "simulated from t = 0", 0.0, lo_open=True)
    rate: float = field("Hz", "output samples per second (peaks are read on this grid)", 0.0,
                        lo_open=True)
    window: typing.Optional[float] = field("s", "metric window; null = duration", 0.0,
                                           lo_open=True, default=None)
    name: str = field("-", "study name (default: the file's stem)", default="")
    description: str = field("-", "free text for the report", default="")
    set: typing.Optional[dict] = field("-", "fixed overrides for every point (dotted keys)",
                                       default=None)
    axes: typing.Optional[dict] = field("-", "dotted parameter keys -> values (grid.py)",
                                        default=None)
    metrics: typing.Optional[tuple[str, ...]] = field(
        "-", "the metrics to record; null = all", default=None, choices=METRICS, nonempty=True)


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
    """A validated sweep: its settings, the expanded points and the SPEC as read."""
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


def task_key(task: Task) -> str:
    """The key of a task's result in the store: a hash of everything the task computes."""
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
    try:
        f = schema.build(File, data)
        duration, rate = f.duration, f.rate
        window = duration if f.window is None else f.window
        if window > duration:
            raise ParameterError(f"window = {window:g} s exceeds duration = {duration:g} s")
        if round(check_samples(duration, rate)) < 1:
            raise ParameterError(f"duration = {duration:g} s holds no sample at {rate:g} Hz")
    except RprFlexError as exc:
        raise type(exc)(f"{where}: {exc}") from None
    names = list(f.manipulators)
    if base_dir is not None:  # relative manipulator paths are relative to the SPEC file
        names = [n if n in params.NAMED or Path(n).is_absolute() else str(base_dir / n)
                 for n in names]
    fixed, axes_raw = f.set or {}, f.axes or {}
    metrics = list(f.metrics or METRICS)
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
    return Spec(f.name or where, f.description,
                tuple(_label(n) for n in names), duration, rate, window, dict(fixed), axes,
                tuple(metrics), tuple(points), data)


def load(path: str | Path) -> Spec:
    """Read and validate a SPEC YAML file (name defaults to the file's stem)."""
    path = Path(path)
    data = inputs.load_yaml(path, "SPEC")
    if isinstance(data, dict):
        data.setdefault("name", path.stem)
    return from_dict(data, str(path), path.parent)
