"""Axis values of a sweep and their Cartesian product.

An axis is a dotted parameter key with one of
  [v1, v2, ...]                       the values as written (any YAML value)
  {start: a, stop: b, step: h}        a, a + h, ..., b (inclusive, numbers)
  {workspace_spacing: h}              trajectory.centre only: centres on an h-spaced grid
                                      whose whole trajectory every manipulator reaches
"""
from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from ..errors import ParameterError, WorkspaceError, quote
from ..model.kinematics import reachable, workspace_grid
from ..model.params import Manipulator
from ..model.trajectory import check_trajectory, reference

CENTRE_KEY = "trajectory.centre"
RANGE_KEYS = {"start", "stop", "step"}
MAX_POINTS = 100_000  # points of one sweep, all manipulators (checked before expanding)


def _finite(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{what}: expected a finite number, got {quote(value)}")
    return float(value)


def number_range(key: str, raw: dict) -> list[float]:
    """start, start + step, ..., stop; values rounded to 12 digits so 2 + 0.1 k prints as
    written (the range must land on stop within 1e-9 of a step)."""
    start, stop, step = (_finite(raw[k], f"axis '{key}' {k}") for k in ("start", "stop", "step"))
    if step <= 0 or stop < start:
        raise ParameterError(f"axis '{key}': need step > 0 and stop >= start, got "
                             f"start {start:g}, stop {stop:g}, step {step:g}")
    count = (stop - start) / step
    if count + 1 > MAX_POINTS:
        raise ParameterError(f"axis '{key}': {count + 1:.3g} values exceed the limit of "
                             f"{MAX_POINTS} points of a sweep")
    if abs(count - round(count)) > 1e-9:
        raise ParameterError(f"axis '{key}': (stop - start) / step = {count:g} is not a whole "
                             f"number of steps")
    return [round(start + k * step, 12) for k in range(int(round(count)) + 1)]


def workspace_centres(key: str, spacing, bases: list[Manipulator],
                      duration: float) -> list[list[float]]:
    """Trajectory centres on a grid of the given spacing (m) such that every base manipulator
    reaches its whole trajectory (the common workspace): a sampled pre-filter, then the
    model's own check_trajectory on every survivor."""
    if key != CENTRE_KEY:
        raise ParameterError(f"axis '{key}': workspace_spacing applies to {CENTRE_KEY} only")
    h = _finite(spacing, f"axis '{key}' workspace_spacing")
    if h <= 0:
        raise ParameterError(f"axis '{key}': workspace_spacing = {h:g} m must be > 0")
    first = bases[0]
    extent, _, _, _ = workspace_grid(first, first.trajectory.orientation, h)
    cx, cy = first.trajectory.centre_xy  # the grid runs through the manipulators' own centre
    xs = cx + h * np.arange(np.ceil((extent[0] - cx) / h), np.floor((extent[-1] - cx) / h) + 1)
    ys = cy + h * np.arange(np.ceil((extent[0] - cy) / h), np.floor((extent[-1] - cy) / h) + 1)
    gx, gy = np.meshgrid(xs, ys)
    centres = np.stack([gx.ravel(), gy.ravel()], -1)
    # Necessary conditions first, cheapest first: a few then many samples of the path (it
    # translates with its centre, so it is sampled once about (0, 0)), most chains first.
    for samples in (12, 181):
        for m in sorted(bases, key=lambda b: -b.n):
            f = m.trajectory.frequency
            span = duration if not f else min(duration, 1 / f)
            path = reference(_with_centre(m, (0.0, 0.0)), np.linspace(0.0, span, samples))
            inside = reachable(m, centres[:, None, :] + path.pos[None, :, :2],
                               m.trajectory.orientation)
            centres = centres[np.all(inside, 1)]
    out = []
    for c in centres:
        centre = [round(float(v), 12) for v in c]
        try:
            for m in bases:
                check_trajectory(_with_centre(m, tuple(centre)), duration)
        except WorkspaceError:
            continue
        out.append(centre)
    if not out:
        raise ParameterError(f"axis '{key}': no centre on a {h:g} m grid keeps the trajectory "
                             f"inside the common workspace")
    return out


def _with_centre(m: Manipulator, centre) -> Manipulator:
    return m.replace(trajectory=dataclasses.replace(m.trajectory, centre=tuple(centre)))


def axis_values(key: str, raw, bases: list[Manipulator], duration: float) -> list:
    """The values of one axis (see the module docstring); never empty."""
    if isinstance(raw, list):
        if not raw:
            raise ParameterError(f"axis '{key}' is empty: give at least one value")
        return raw
    if isinstance(raw, dict) and set(raw) == RANGE_KEYS:
        return number_range(key, raw)
    if isinstance(raw, dict) and set(raw) == {"workspace_spacing"}:
        return workspace_centres(key, raw["workspace_spacing"], bases, duration)
    raise ParameterError(f"axis '{key}': expected a list of values, {{start, stop, step}} or "
                         f"{{workspace_spacing}}, got {quote(raw)}")


def check_size(manipulators: int, axes: dict[str, list]) -> int:
    """The number of points, refused above MAX_POINTS before anything is expanded."""
    size = manipulators * math.prod(len(v) for v in axes.values())
    if size > MAX_POINTS:
        shape = " x ".join([str(manipulators)] + [str(len(v)) for v in axes.values()])
        raise ParameterError(f"the sweep has {shape} = {size} points, above the limit of "
                             f"{MAX_POINTS}")
    return size


def product(axes: dict[str, list]) -> list[dict]:
    """Every combination of the axis values, the first axis varying slowest."""
    keys = list(axes)
    return [dict(zip(keys, combo)) for combo in itertools.product(*axes.values())]
