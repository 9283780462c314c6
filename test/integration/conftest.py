"""Fixtures of the integration tests: one DDS domain per test (harness.py)."""
from __future__ import annotations

import pytest
import rclpy

from rpr_flex_ros.ros_env import ros_env

from .harness import Launcher


@pytest.fixture
def ros(tmp_path, monkeypatch):
    """rclpy initialised in this process, on the test's own DDS domain."""
    for key, value in ros_env(log_dir=tmp_path / "roslog").items():
        monkeypatch.setenv(key, value)
    rclpy.init(args=[])
    yield
    rclpy.try_shutdown()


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
