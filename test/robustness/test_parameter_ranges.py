"""Issue 17, class 4: every numeric field of a manipulator has a range the model can
represent, checked where parameters are loaded (its lo/hi in model/params.py). Each field is
walked with huge and tiny values: either params.load refuses it (ParameterError, one line)
or the model runs with it, prescribed and in a closed loop, every feature that reads it on
(a stop-and-hold inside the run, a harmonic load), without an overflow, a numpy warning or
any error but a one-line RprFlexError, and with finite results.

The issue's: --set trajectory.stop_duration=1e200 (any value over ~1.3e154) raised
OverflowError in trajectory.py (T ** 2); closedloop --stop-duration 1e300 the same."""
import dataclasses
import math
import typing
import warnings

import numpy as np
import pytest
from cli_child import assert_refused, rpr_flex

from rpr_flex_ros.control.loop import closed_loop
from rpr_flex_ros.errors import ParameterError, RprFlexError
from rpr_flex_ros.model import params
from rpr_flex_ros.model.solver import simulate
from rpr_flex_ros.schema import apply_overrides

# Every feature on: a stop-and-hold at 2 ms of the 5 ms run, a harmonic load of 50 Hz.
BUSY = {"trajectory.stop_time": 0.002, "trajectory.stop_duration": 0.002,
        "load.harmonic_force": [0.5, 0.5], "load.harmonic_torque": 0.01,
        "load.harmonic_frequency": 50.0}
EXTREMES = (1e300, 1e200, 1e155, 1e100, 1e30, 1e12, -1e300, -1e30, 1e-12, 1e-300, 5e-324)
DURATION, RATE = 0.005, 1000.0


def numeric_fields(cls=params.Manipulator, prefix=""):
    """(dotted key, number type, tuple length or None) of every numeric field, nested."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if typing.get_origin(tp) is typing.Union:
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        args = typing.get_args(tp)
        if dataclasses.is_dataclass(tp):
            yield from numeric_fields(tp, f"{prefix}{f.name}.")
        elif typing.get_origin(tp) is tuple and args and dataclasses.is_dataclass(args[0]):
            yield from numeric_fields(args[0], f"{prefix}{f.name}.0.")  # the first chain
        elif tp in (int, float):
            yield f"{prefix}{f.name}", tp, None
        elif typing.get_origin(tp) is tuple and args and args[0] in (int, float):
            yield f"{prefix}{f.name}", args[0], len(args) if Ellipsis not in args else None


FIELDS = list(numeric_fields())


def _load(name: str, key: str, value):
    """The manipulator `name` with every BUSY feature on and `key` (dotted, a list index
    as a number) set to value, built from its dict as a file would be."""
    data = apply_overrides(params.Manipulator, params.load(name).to_dict(), BUSY)
    *path, last = key.split(".")
    node = data
    for part in path:
        node = node[int(part)] if part.isdigit() else node[part]
    node[last] = value
    return params.from_dict(data)


def _value(m, key: str, tp, size, x: float):
    if key == "actuation.limits":
        return [x] * len(m.actuated)
    if size:
        return [x] * size
    return int(x) if tp is int else x


def _finite(*arrays) -> bool:
    return all(np.isfinite(np.asarray(a, float)).all() for a in arrays)


def _runs(m) -> None:
    """The model with m: prescribed (simulate) and effort (the offline closed loop)."""
    res = simulate(m, DURATION, rate=RATE)
    assert _finite(res.x, res.xd, res.multipliers), "simulate gave non-finite results"
    effort = params.from_dict({**m.to_dict(), "actuation": {"mode": "effort"}})
    res = closed_loop(effort, "pd", DURATION, RATE)
    assert _finite(res.x, res.xd, res.effort), "the closed loop gave non-finite results"


@pytest.mark.parametrize("key, tp, size", FIELDS, ids=[f[0] for f in FIELDS])
@pytest.mark.parametrize("name", ["1rpr", "3rpr"])
def test_every_numeric_field_is_refused_at_load_or_represented(name, key, tp, size):
    base = params.load(name)
    if key.startswith("solver."):
        pytest.skip("the solver's settings are checked by their own tests (test_solver)")
    for x in EXTREMES:
        if tp is int and (abs(x) > 1e18 or x != int(x)):
            continue
        try:
            m = _load(name, key, _value(base, key, tp, size, x))
        except ParameterError as exc:
            assert "\n" not in str(exc)
            continue
        with warnings.catch_warnings(), np.errstate(over="raise", divide="raise",
                                                    invalid="raise"):
            warnings.simplefilter("error")
            try:
                _runs(m)
            except RprFlexError as exc:  # a refusal of the run, in one line
                assert "\n" not in str(exc)
            except Exception as exc:
                pytest.fail(f"{key} = {x:g} loads, then {type(exc).__name__}: {exc}")


@pytest.mark.parametrize("args, fragments", [
    (["simulate", "--set", "trajectory.stop_time=0.01", "--set",
      "trajectory.stop_duration=1e200"], ["trajectory.stop_duration = 1e+200 s"]),
    (["closedloop", "--manipulators", "1rpr", "--laws", "pd", "--duration", "0.03",
      "--stop-time", "0.01", "--stop-duration", "1e300"], ["stop_duration = 1e+300 s"]),
    (["simulate", "--set", "link.diameter=1e100"], ["link.diameter = 1e+100 m"]),
])
def test_the_issues_overflows_are_one_line_at_load(tmp_path, args, fragments):
    assert_refused(rpr_flex(*args, cwd=tmp_path), *fragments, "out of range")
    assert list(tmp_path.iterdir()) == []  # closedloop made no folder, no log


def test_every_unbounded_field_is_now_bounded():
    # each numeric field has a finite upper limit, so no value can overflow a power of it
    # (the model's highest, d ** 4 of the bending stiffness)
    missing = []
    for key, _, _ in numeric_fields():
        cls = params.Manipulator
        for part in key.split(".")[:-1]:
            if not part.isdigit():
                cls = typing.get_type_hints(cls)[part]
                cls = typing.get_args(cls)[0] if typing.get_origin(cls) is tuple else cls
        meta = next(f.metadata for f in dataclasses.fields(cls)
                    if f.name == key.split(".")[-1])
        if key == "driven_chain" or key.startswith("solver."):  # 1..n; the solver's own
            continue
        if not (meta.get("hi") is not None and math.isfinite(meta["hi"])):
            missing.append(key)
    assert missing == []
