"""simulator_node's drive sources (source.py: the interface), one class per source."""
from __future__ import annotations

from .effort import Free, Lockstep
from .inprocess import InProcess
from .reference import Internal, TopicPreview
from .. import parameters
from .source import Command, DriveSource


def make(node, values: dict, plugin=None) -> DriveSource:
    """The source the node's parameters name (controller: plugin, its class; actuation,
    sync, reference_source)."""
    if plugin is not None:
        return InProcess(node, values["controller"], parameters.gains_of(plugin, values),
                         values["update_timeout"])
    if node.m.effort_mode:
        return (Lockstep(node) if values["sync"] == "lockstep"
                else Free(node, values["effort_timeout"]))
    return TopicPreview(node) if values["reference_source"] == "topic" else Internal()


__all__ = ["Command", "DriveSource", "make"]
