"""Fixtures of the integration tests: one DDS domain per test (harness.py)."""
from __future__ import annotations

import pytest

from .harness import Launcher


@pytest.fixture
def launch(tmp_path):
    launcher = Launcher(tmp_path / "roslog")
    yield launcher.start
    launcher.close()
