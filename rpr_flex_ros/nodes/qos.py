"""QoS of every topic, defined once (publishers, subscribers, tests and the benchmark)."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# State topics and /clock: reliable, with one second of 1 kHz samples buffered so that a
# subscriber that falls briefly behind catches up instead of losing samples.
STATE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                   reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# /rpr/actuator_command: the latest preview is latched (transient local), so a simulator that
# starts after the trajectory node still receives the preview that covers t = 0.
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /rpr/simulation_state: the last state latched, so a peer that starts later (or a paused
# simulation's peer) reads it at once. /diagnostics: a few reliable messages at 1 Hz.
LATCHED = COMMAND
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
COMMAND_SUBSCRIPTION = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
