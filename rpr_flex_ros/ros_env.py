"""The process environment of every ROS process we start (demo, tests, benchmarks): one place.

Localhost-only DDS discovery with the fast-announce Fast DDS profile, a domain of its own,
logs out of $HOME, and the default RMW (anything else kills the wheels' rclpy; see
shared notes/ros2_wheels.md). Plain os.environ work: no rclpy import.

A domain of its own: a Domain is claimed by an exclusive lock on a file per domain id in
the temp folder, so two runs on one machine (two demos, test suites side by side) never
pick the same id, as a random pick could.
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

DOMAIN_IDS = range(1, 233)  # ROS_DOMAIN_ID values whose DDS ports fit on Linux
LOCK_DIR = Path(tempfile.gettempdir()) / "rpr_flex_ros-domains"


class Domain:
    """A ROS domain id that no other process holds through this class on this machine:
    an flock on LOCK_DIR/<id>.lock, released by release() or when the process exits. Where
    the lock folder cannot be used, a random id (as before the locks)."""

    def __init__(self) -> None:
        self._fd: int | None = None
        ids = list(DOMAIN_IDS)
        start = random.randrange(len(ids))
        try:
            LOCK_DIR.mkdir(mode=0o777, exist_ok=True)
            for candidate in ids[start:] + ids[:start]:
                fd = os.open(LOCK_DIR / f"{candidate}.lock", os.O_CREAT | os.O_RDONLY, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:  # held by another process
                    os.close(fd)
                    continue
                self.id, self._fd = candidate, fd
                return
        except OSError:
            pass  # no usable lock folder: unguarded, as a random pick is
        self.id = ids[start]

    @property
    def held(self) -> bool:
        """Whether this process holds the id's lock (False: the unguarded fallback)."""
        return self._fd is not None

    def release(self) -> None:
        """Let the id go (another process may claim it from now)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


_HELD: list[Domain] = []  # the domains ros_env claimed for this process, held until it exits


def ros_env(domain: int | None = None, log_dir=None) -> dict:
    """os.environ plus localhost DDS on `domain` (default: ROS_DOMAIN_ID if set, else a
    Domain claimed for the rest of this process), logs under log_dir (default: ROS_LOG_DIR,
    else ./log/ros)."""
    from .model.params import config_dir
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    if domain is None and not env.get("ROS_DOMAIN_ID"):
        _HELD.append(Domain())
        domain = _HELD[-1].id
    env["ROS_DOMAIN_ID"] = str(domain or env["ROS_DOMAIN_ID"])
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "fast_announce.xml"))
    env["ROS_LOG_DIR"] = str(log_dir or env.get("ROS_LOG_DIR") or Path("log", "ros").resolve())
    env.pop("RMW_IMPLEMENTATION", None)
    return env
