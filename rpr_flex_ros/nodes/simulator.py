"""simulator_node: steps the model's flexible n-RPR DAE and publishes the state topics.

Sample k is computed at t_k = k / publish_rate from the command its drive source gives for
[t_k-1, t_k] (drive/: the built-in reference, the trajectory node's preview, or the efforts
of /rpr/effort_command, free or lockstep), so the result never depends on message timing.
Publishing is paced to real_time_factor (or as fast as the model runs). real_time_factor,
marker_rate, tf_rate and deflection_exaggeration are live (`ros2 param set`): they change what
the wall clock and the views see, never a sample's values. Beside the state topics it
publishes the robot for RViz and Foxglove (outputs.py: /robot_description, /tf_static, /tf,
/rpr/urdf_joint_states, /rpr/markers) and, with reference_source internal, its reference on
/rpr/reference_pose. The node holds no physics.

Play, pause, step and reset come through the simulation services (sim_services; the loop
takes them between two samples, sim_control.Control); the state is latched on
/rpr/simulation_state and the node's health is on /diagnostics once a second. While paused
nothing is integrated and /clock stands still. A reset starts again from the initial
state at t = 0: every topic's stamps, /clock included, go back to 0 (a backward clock
jump marks the restart for subscribers and in bags).
"""
from __future__ import annotations

import dataclasses
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from .. import topics
from ..control import loading
from ..errors import ParameterError
from ..model.solver import Result, Simulation
from . import (claim, diagnostics, drive, lookahead, messages, parameters, process, qos,
               sim_services)
from . import sim_control as ctl
from .outputs import SampleOutputs
from .pacing import Pacer
from .stop import Stop

NAME = claim.SIMULATOR
LATE_CHECK = 50     # samples between two looks for subscribers that joined after t = 0
VIEWS = ("marker_rate", "tf_rate", "deflection_exaggeration")  # live: how the views draw


class SimulatorNode(Node):
    """simulator_node: the model stepped on the sample grid by a drive source, its state
    published."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.created = time.monotonic()
        plugin = []  # the class of the in-process controller, if any

        def gains(values):  # its gains.NAME parameters, declared after controller
            if values["controller"]:
                plugin.append(loading.find(values["controller"], self.get_logger()))
                return parameters.gain_specs(plugin[0], live=True)
            return ()

        v = parameters.declare(self, parameters.SIMULATOR, self._on_set, then=gains)
        m = parameters.manipulator(v, parameters.model_values(parameters.SIMULATOR, v))
        # the node's actuation parameter overrides the file's mode; a controller drives efforts
        mode = "effort" if plugin else v["actuation"]
        self.m = m.replace(actuation=dataclasses.replace(m.actuation, mode=mode))
        self.rate = v["publish_rate"]
        self.pacer = Pacer(self.rate, v["real_time_factor"])
        self.last_k = round(v["duration"] * self.rate) if v["duration"] > 0 else None
        if self.last_k == 0:
            raise ParameterError(f"parameter duration = {v['duration']} s holds no sample at "
                                 f"publish_rate = {self.rate:g} Hz")
        self.subscribers, self.peer_timeout = v["wait_for_subscribers"], v["peer_timeout"]
        if v["reference_source"] == "internal" or self.m.effort_mode:
            parameters.check_reachable(self.m)
        own_reference = not self.m.effort_mode and v["reference_source"] == "internal"
        self.outputs = SampleOutputs(self, self.m, self.rate, own_reference)
        self.pub = self.outputs.pub  # the state topics' publishers
        self._on_set({name: v[name] for name in VIEWS})
        self.source = drive.make(self, v, *plugin)
        # a live trajectory change is integrated ahead here first, where the preview drives
        self.checker = lookahead.Checker(self) if self.source.follows_preview else None
        self.state_pub, self.diag_pub = (
            self.create_publisher(messages.message_type(t), t.relative, qos.publisher(t))
            for t in (topics.SIMULATION_STATE, topics.DIAGNOSTICS))
        self.monitor = diagnostics.Monitor(NAME, self.pacer.rtf)
        self.control = ctl.Control(v["start_paused"], self._on_state)
        self.control_services = sim_services.Services(self, self.control)
        self.create_timer(diagnostics.PERIOD, self._diagnose,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_state(self, state: int) -> None:
        self.state_pub.publish(messages.message_type(topics.SIMULATION_STATE)(data=state))
        self.monitor.rebase()
        self.get_logger().info(f"simulation {ctl.NAMES[state]}")

    def _diagnose(self) -> None:
        self.diag_pub.publish(self.monitor.status(self.control.state,
                                                  self.get_clock().now().to_msg(),
                                                  self.source.diagnostics()))

    def fault(self, message: str) -> None:
        """Called by process.run on an error before exit: ERROR on /diagnostics."""
        self.diag_pub.publish(self.monitor.fault(message, self.get_clock().now().to_msg()))

    def _on_set(self, live: dict) -> str | None:
        """Live parameters (ranges already checked by their descriptors): accepted but for
        gains the in-process controller refuses (None, else the reason); step_count is read
        when ~/step is called (sim_services)."""
        gains = {k: v for k, v in live.items() if k.startswith("gains.")}
        if gains:
            reason = self.source.retune(gains)
            if reason is not None:
                return reason
        if "real_time_factor" in live:
            self.pacer.rtf = self.monitor.target = live["real_time_factor"]
            self.monitor.rebase()  # a window at the old target is no real-time miss
        self.outputs.set_rates(live.get("marker_rate"), live.get("tf_rate"))
        if "deflection_exaggeration" in live:
            self.outputs.set_exaggeration(live["deflection_exaggeration"])
        return None

    # ------------------------------------------------------------------ main loop

    def run(self, stop: Stop, spinner: process.Spinner) -> None:
        """The sample loop: step, publish, pace, serve the control requests until stop."""
        m = self.m
        spinner.start()
        self.control_services.start()
        self.get_logger().info(
            f"{m.name}: n = {m.n}, r = {m.r}, {self.rate:g} Hz, real-time factor "
            f"{self.pacer.rtf:g}, {self.source.describe()}, "
            + (f"until t = {self.last_k / self.rate:g} s" if self.last_k else "until stopped")
            + f"; {ctl.NAMES[self.control.state]}, services: {self.control_services.kind}")
        try:
            self._loop(stop, spinner)
        finally:
            self.control.end()

    def _loop(self, stop: Stop, spinner: process.Spinner) -> None:
        source = self.source
        if not process.wait_for_subscribers(self, self.pub[topics.PLATFORM_POSE],
                                            self.subscribers, stop):
            return
        if not source.wait_for_peers(stop):
            return
        process.settle_discovery(self, list(self.pub.values()), self.created, stop)
        source.check_peers()
        wall_start = time.monotonic()
        sim, k = self._start(stop, reset=False), 0
        if sim is None:
            return
        self.get_logger().info("publishing from t = 0")
        matched = {t: p.get_subscription_count() for t, p in self.pub.items()}

        def halted() -> bool:  # a wait for the next command gives way to a reset or quit
            return stop.requested or self.control.interrupted
        while self.last_k is None or k < self.last_k:
            spinner.check()
            todo, paced = self.control.take(lambda: stop.requested, source.idle)
            if todo is None:
                break
            if todo == ctl.RESET:
                sim, k = self._start(stop, reset=k > 0), 0
                self.pacer.release()
                self.control.restarted()
                if sim is None:
                    break
                self.get_logger().info("reset: publishing from t = 0 again")
                continue
            command = source.command(k, halted)
            if command is None or stop.requested:
                continue  # a reset, quit or stop came while waiting: take() does it
            k += 1
            cpu = time.thread_time()
            res = sim.advance(k / self.rate, command.drive, effort=command.effort)
            cpu = time.thread_time() - cpu
            if paced:
                self.pacer.wait(k, stop)
            else:
                self.pacer.release()
            if self.checker:  # before /clock says t_k: a check asked from then starts there
                self.checker.share(k, sim)
            self._publish(k, res, cpu, sim.last_call)
            self.control.advanced()
            if k % LATE_CHECK == 0:
                self._report_late_subscribers(k, matched)
                source.check_peers()
        wall = time.monotonic() - wall_start
        self.get_logger().info(
            f"stopped at t = {k / self.rate:g} s after {k + 1} samples in {wall:.3f} s wall: "
            f"real-time factor {k / self.rate / wall if wall > 0 else float('inf'):.3f}")
        # The run is over: once its last tick is delivered, /clock's publisher leaves the
        # graph at once, so a trajectory node tells this end from a stall (peer_timeout)
        # however long the other topics take to be acknowledged.
        self.control.end()  # latched "quitting" first: peers tell this end from a stall
        clock = self.pub.pop(topics.CLOCK)
        clock.wait_for_all_acked(process.ACK_TIMEOUT)
        self.destroy_publisher(clock)

    def _report_late_subscribers(self, k: int, matched: dict) -> None:
        """A subscriber that matched after t = 0 missed the samples before: say so (the
        subscriber itself cannot tell a late start from a run that began late)."""
        for topic, pub in self.pub.items():
            now = pub.get_subscription_count()
            if now > matched[topic]:
                self.get_logger().warning(
                    f"{now - matched[topic]} subscriber(s) of {pub.topic_name} joined between "
                    f"t = {(k - LATE_CHECK) / self.rate:g} and {k / self.rate:g} s and missed "
                    "the samples before (wait_for_subscribers makes a run wait for them)")
            matched[topic] = now

    def _start(self, stop: Stop, reset: bool):
        """Sample 0 from the initial state (the first start and every reset; reset: from
        t > 0); None if a stop came first."""
        self.source.restart(reset)
        if self.source.clock_first:
            self.outputs.clock(0)
        first = self.source.initial(lambda: stop.requested)
        if first is None:
            return None
        sim = Simulation(self.m, drive0=first.drive)
        if self.checker:
            self.checker.share(0, sim)
        self._publish(0, sim.current(), None, clock=not self.source.clock_first)
        return sim

    def _publish(self, k: int, res: Result, cpu: float | None, call: dict | None = None,
                 clock: bool = True) -> None:
        """Sample k on every state topic, seen by the source first; cpu: integrator CPU
        time (s) of its step, None at a start."""
        self.outputs.check(k, res)
        self.source.observe(messages.sample_ns(k, self.rate), res)
        self.outputs.publish(k, res, clock)
        self.monitor.sample(k / self.rate, float(res.residual[0]), cpu, call)

    def close(self) -> None:
        """Stop serving the control requests and the look-ahead check; destroy the node."""
        self.control_services.close()
        self.source.close()
        if self.checker:
            self.checker.close()
        self.destroy_node()


def main(args=None, stop=None) -> int:
    """Run the node (console script: nodes.start.simulator, which makes stop first)."""
    return process.run(NAME, SimulatorNode, args, stop)
