"""The drive-source interface of simulator_node: what moves the model from one sample to the
next, one implementation per source (reference.py: internal and topic; effort.py: free and
lockstep), so that the node's loop reads the same for all of them. No rclpy here.

A source is started (and restarted by a reset) at t = 0, gives the command of each interval
[t_k, t_k+1] when the loop asks for it (waiting for a peer if it must), sees every sample
before it goes out, and adds its figures to /diagnostics. Its peers (a trajectory node, a
controller) are its own business: it waits for them before t = 0 and checks them while the
run goes on. In the spirit of scipy's OdeSolver: the loop calls the interface, each method's
class implements it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...model.solver import Result
from ..stop import Stop

Halted = Callable[[], bool]  # true: a wait gives way (a stop; a reset or quit of the run)


@dataclass(frozen=True)
class Command:
    """The input of one interval, as Simulation.advance takes it: drive = the moving
    constraints (pos, vel, acc) at its end, None = the built-in reference; effort = the
    efforts (order m.actuated, N / N m) held over it (effort mode)."""
    drive: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    effort: np.ndarray | None = None


class DriveSource:
    """The interface, and what a source that needs none of it does."""

    # the source's peer runs on /clock: sample 0's /clock goes out before its command is
    # awaited (and not again with the sample)
    clock_first = False
    # the drive is the trajectory node's preview: a live change of its plan is integrated
    # ahead by the node first (nodes/lookahead.py)
    follows_preview = False

    def describe(self) -> str:
        """The source in the node's start-up line."""
        raise NotImplementedError

    def wait_for_peers(self, stop: Stop) -> bool:
        """Before t = 0: until the peers the source needs can hear t = 0; False if a stop came
        first."""
        return True

    def check_peers(self) -> None:
        """Before t = 0 once discovery settled, then every few samples: PeerError if the
        graph around the source is not one it can run with."""

    def restart(self, reset: bool) -> None:
        """The run (re)starts at t = 0 (reset: after a run before, whose commands are void)."""

    def initial(self, halted: Halted) -> Command | None:
        """The command at t = 0 (its drive: the start pose); None if halted first."""
        return Command()

    def command(self, k: int, halted: Halted) -> Command | None:
        """The command of [t_k, t_k+1] (waited for if need be); None if halted first."""
        raise NotImplementedError

    def observe(self, t_ns: int, res: Result) -> None:
        """The sample at t_ns, about to go out (nothing of it is published yet)."""

    def idle(self) -> None:
        """The loop waits between two samples (paused): take what must not pile up."""

    def diagnostics(self) -> dict[str, str]:
        """The source's key/values on /diagnostics (read from the executor's thread)."""
        return {}

    def close(self) -> None:
        """The node closes: what the source made outside the node's own entities goes."""
