"""The compiled kernel's boundary: what kernel.h exports is what Python uses, nothing else is
visible, and the tables Python reads by name are the ones the C files register."""
import re
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros.model import _clib, integrator, params, solver
from rpr_flex_ros.model.layout import Layout

ROOT = Path(__file__).resolve().parents[1]
HEADER = ROOT / "rpr_flex_ros" / "model" / "kernel" / "kernel.h"


def _declared(mark: str) -> set[str]:
    return set(re.findall(mark + r"\s+[\w\s\*]*?\b(rpr_\w+)\s*[\(\[]", HEADER.read_text()))


def test_every_export_is_used_and_nothing_else_is_visible():
    api, internal = _declared("RPR_API"), _declared("RPR_INTERNAL")
    assert {"rpr_run", "rpr_accelerations", "rpr_constraints"} <= api
    assert {"rpr_project", "rpr_cholesky", "rpr_integrators"} <= internal
    python = "\n".join(p.read_text() for p in [*(ROOT / "rpr_flex_ros").rglob("*.py"),
                                               *(ROOT / "test").rglob("*.py")])
    unused = {name for name in api if f'"{name}"' not in python}
    assert not unused, f"exported but never called from Python: {sorted(unused)}"
    for name in api:
        assert hasattr(_clib.lib, name), name
    for name in internal:  # -fvisibility=hidden: shared between the C files only
        with pytest.raises(AttributeError):
            getattr(_clib.lib, name)


def test_tables_are_read_from_the_kernel():
    assert list(_clib.STATUS)[:2] == ["ok", "singular"]
    assert "no_memory" in _clib.STATUS and "bad_option" in _clib.STATUS
    assert "dop853" in _clib.METHODS and "prescribed" in _clib.ACTUATIONS
    # the prescribed drive of Eqs 23-25: three rows after the 2n closure rows
    assert _clib.ACTUATION_ROWS["prescribed"] == Layout(3, 3).driving == 3
    assert set(integrator.STATUS_TEXT) == set(_clib.STATUS.values()) - {integrator.OK}


def test_an_unknown_method_is_refused():
    with pytest.raises(ValueError, match="unknown integration method 'euler'"):
        integrator.options(1e-6, 1e-6, 1e-9, 100, method="euler")


@pytest.mark.parametrize("name", ["1rpr", "3rpr"])
@pytest.mark.parametrize("actuation", list(_clib.ACTUATIONS))
@pytest.mark.parametrize("modes", [0, 1, 3, 5])
def test_the_kernels_layout_is_kinematics_layout(name, actuation, modes):
    # The C side's index arithmetic (kernel.h's rpr_rho .. rpr_eta, the constraint rows),
    # exported by rpr_layout, against the Python side's one place of it: equal, for rigid
    # links (r = 0, the inverse dynamics' model) up to five modes, and both actuation modes.
    from rpr_flex_ros.model.dynamics import Packed
    m = params.load(name, {"actuation.mode": actuation}, modes=modes)
    packed = Packed(m, actuation)
    c, lay = _clib.layout(packed.address), packed.layout
    assert c["coordinates"] == lay.size and c["constraints"] == lay.constraints
    assert c["closure_rows"] == lay.closure_rows.start
    assert (c["driving_rows"], c["driving"]) == (lay.driving_rows.start, lay.driving)
    assert c["platform"] == lay.platform.start
    for i in range(m.n):  # kernel.h: rho_i at RHO + i, theta_i at THETA + i, eta_ij at ETA + i r + j
        assert (c["rho"] + i, c["theta"] + i) == (lay.rho(i), lay.theta(i))
        assert c["eta"] + i * m.r == lay.eta(i).start


def test_counters_are_named_by_the_kernel():
    # Result.stats holds every counter the kernel names, and only those; which chain left its
    # stroke is a field of its own, not a counter.
    assert list(_clib.STATS)[:3] == ["accepted", "rejected", "evaluations"]
    assert "stroke_chain" not in _clib.STATS
    assert "stroke_chain" in dict(_clib.RunIO._fields_)
    res = solver.simulate(params.load("1rpr", {"solver.method": "radau"}), 0.005, 1000.0)
    assert set(res.stats) == set(_clib.STATS)
    assert res.stats["accepted"] >= 5 and res.stats["evaluations"] > res.stats["accepted"]
    assert res.stats["jacobians"] >= 1 and res.stats["factorisations"] >= 1


def test_a_bad_model_is_refused_by_every_entry_point():
    # An actuation id the kernel does not know (or sizes out of range): each exported function
    # fails cleanly instead of following a NULL actuation entry.
    from rpr_flex_ros.model import dynamics
    m = params.load("1rpr")
    p = dynamics.Packed(m)
    lay, y = p.layout, solver.Simulation(m).y
    ws = np.empty(dynamics.workspace_size(p))
    for field, value in [("actuation", len(_clib.ACTUATIONS)), ("n", 0), ("driven", 5)]:
        bad = dynamics.Packed(m)
        setattr(bad.struct, field, value)
        bad.layout = lay  # the wrappers size their arrays from it
        with pytest.raises(RuntimeError, match="status"):
            _clib.layout(bad.address)
        with pytest.raises(RuntimeError, match="status"):
            dynamics.constraints(bad, y[:lay.size], np.zeros((3, 3)), np.empty(lay.constraints),
                                 np.empty((lay.constraints, lay.size)))
        with pytest.raises(RuntimeError, match="status"):
            dynamics.gamma(bad, y[:lay.size], y[lay.size:], np.zeros((3, 3)),
                           np.empty(lay.constraints))
        assert not dynamics.accelerations(bad, y, 0.0, np.zeros((3, 3)), np.empty(2 * lay.size),
                                          np.empty(lay.constraints), ws)
        assert dynamics.workspace_size(bad) == -1
        opts = integrator.options(1e-6, 1e-6, 1e-9, 100)
        with pytest.raises(ValueError, match="unknown to the kernel"):
            integrator.Grid(bad, opts, 2, integrator.new_memory(p, opts))


def test_every_method_of_the_kernel_has_its_defaults():
    # solver.method accepts the kernel's integrators (and auto), each with default tolerances
    # per damping regime chosen by the error budget (test_accuracy holds them to it).
    assert set(params.METHOD_TOLERANCES) == set(_clib.METHODS)
    assert set(params.DEFAULT_METHOD) <= set(_clib.METHODS)
