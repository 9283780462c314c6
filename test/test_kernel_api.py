"""The compiled kernel's boundary: what kernel.h exports is what Python uses, nothing else is
visible, and the tables Python reads by name are the ones the C files register."""
import re
from pathlib import Path

import pytest

from rpr_flex_ros.model import _clib, integrator
from rpr_flex_ros.model.kinematics import Layout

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
