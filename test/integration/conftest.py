"""Fixtures of the integration tests: warm kernels, one DDS domain per test (harness.py)."""
from __future__ import annotations

import pytest

from rpr_flex_ros.model import params, solver

from .harness import Launcher


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Compile (or load from the numba cache) the model kernels once, before any node starts,
    so node start-up in the tests is not a 15 s compilation."""
    solver.simulate(params.load("1rpr"), 0.002, 1000.0)


@pytest.fixture
def launch(tmp_path):
    launcher = Launcher(tmp_path / "roslog")
    yield launcher.start
    launcher.close()
