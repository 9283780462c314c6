"""The process environment of every ROS process we start (demo, tests, benchmarks): one place.

Localhost-only DDS discovery with the fast-announce Fast DDS profile, a domain of its own,
logs out of $HOME, and the default RMW (anything else kills the wheels' rclpy; see
shared notes/ros2_wheels.md). Plain os.environ work: no rclpy import.
"""
from __future__ import annotations

import os
import random
from pathlib import Path


def ros_env(domain: int | None = None, log_dir=None) -> dict:
    """os.environ plus localhost DDS on `domain` (default: ROS_DOMAIN_ID if set, else a random
    one in 1..232), logs under log_dir (default: ROS_LOG_DIR, else ./log/ros)."""
    from .model.params import config_dir
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env["ROS_DOMAIN_ID"] = str(domain or env.get("ROS_DOMAIN_ID") or random.randint(1, 232))
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "fast_announce.xml"))
    env["ROS_LOG_DIR"] = str(log_dir or env.get("ROS_LOG_DIR") or Path("log", "ros").resolve())
    env.pop("RMW_IMPLEMENTATION", None)
    return env
