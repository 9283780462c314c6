"""The simulator's latched state (/rpr/simulation_state) as a peer node sees it.

A peer that stops hearing the simulator can tell "paused" (the latched state says so; /clock
stands still by design) from "gone" (no state, or quitting): every peer timeout
(`peer_timeout`, wall clock) is suspended while `paused` is true.
"""
from __future__ import annotations

from .. import topics
from . import sim_control as ctl
from . import messages, qos


class SimulationStateWatch:
    """The latest /rpr/simulation_state heard, and whether it says paused."""
    def __init__(self, node) -> None:
        self.state: int | None = None  # None: nothing heard from a simulator yet
        self._log = node.get_logger()
        node.create_subscription(messages.message_type(topics.SIMULATION_STATE),
                                 topics.SIMULATION_STATE.relative, self._on_state,
                                 qos.subscriber(topics.SIMULATION_STATE))

    def _on_state(self, msg) -> None:
        if msg.data != self.state:
            self._log.info(f"simulator {ctl.NAMES.get(msg.data, msg.data)}")
        self.state = msg.data

    @property
    def paused(self) -> bool:
        """The simulator is paused or stopped: no /clock is due, peer timeouts wait."""
        return self.state in (ctl.PAUSED, ctl.STOPPED)

    @property
    def ended(self) -> bool:
        """The simulator said its run is over (quitting): a silent /clock is its end, not a
        stall, however long its publisher takes to leave the graph."""
        return self.state == ctl.QUITTING
