"""Fixtures of the integration tests: one DDS domain per test (harness.py)."""
from __future__ import annotations

import pytest

from .harness import Launcher


@pytest.fixture
def launch(tmp_path):
    launcher = Launcher(tmp_path / "roslog")
    yield launcher.start
    launcher.close()


@pytest.fixture
def launch_jazzy(tmp_path):
    """launch, every process in the Jazzy venv (simulation_interfaces importable)."""
    try:
        launcher = Launcher(tmp_path / "roslog", jazzy=True)
    except LookupError as exc:
        pytest.skip(str(exc))
    yield launcher.start
    launcher.close()
