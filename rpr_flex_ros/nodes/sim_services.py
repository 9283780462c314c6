"""The simulator's control services, under the node's name (like Gazebo's /gzserver/...).

Where simulation_interfaces is installed (a Jazzy install; ROS 2 Simulation Interfaces
1.5.1): ~/get_simulator_features, ~/get_simulation_state, ~/set_simulation_state,
~/step_simulation, ~/reset_simulation and the action ~/simulate_steps. Elsewhere (the PyPI
wheels have no simulation_interfaces) the same operations with std_srvs: ~/pause (SetBool:
true pauses, false plays), ~/step (Trigger: parameter step_count samples) and ~/reset
(Trigger). One step is one sample, 1 / publish_rate of sim time. A request is answered once
the simulation loop has done what it asks (sim_control), and no thread waits meanwhile: the
services' requests are taken by a thread of their own (nodes.taker.Requests) and answered
from the loop; the action's execute callback awaits the loop's answer, so the node's
executor is never held either.
"""
from __future__ import annotations

import threading

from . import sim_control as ctl
from .stop import POLL
from .taker import Requests

INTERFACES = "simulation_interfaces"
STD_SRVS = "std_srvs"


class Services:
    """The services of one node, served from start() until close()."""

    def __init__(self, node, control: ctl.Control) -> None:
        self.requests = Requests(node)
        try:
            import simulation_interfaces.srv  # noqa: F401  (a Jazzy install only)
        except ImportError:
            _std_srvs(node, control, self.requests)
            self.kind = STD_SRVS
        else:
            _simulation_interfaces(node, control, self.requests)
            self.kind = INTERFACES
        self._closing = False
        self._thread = threading.Thread(target=self._serve, name="services", daemon=True)

    def start(self) -> None:
        """Serve requests from now on (the loop answers them)."""
        self._thread.start()

    def _serve(self) -> None:
        while not self._closing:
            self.requests.serve(POLL)

    def close(self) -> None:
        """Stop serving; the services go."""
        self._closing = True
        if self._thread.is_alive():
            self._thread.join()
        self.requests.destroy()


def _answer(response, outcome):
    """A std_srvs response of an outcome (code, message, ...)."""
    code, message = outcome[:2]
    response.success = code in (ctl.OK, ctl.ALREADY)
    response.message = message or "done"
    return response


def _std_srvs(node, control, requests) -> None:
    from std_srvs.srv import SetBool, Trigger

    def pause(request, reply):
        control.set_state(ctl.PAUSED if request.data else ctl.PLAYING,
                          lambda outcome: reply(_answer(SetBool.Response(), outcome)))

    def step(_request, reply):
        control.step(node.get_parameter("step_count").value,
                     lambda outcome: reply(_answer(Trigger.Response(), outcome)))

    def reset(_request, reply):
        control.reset(lambda outcome: reply(_answer(Trigger.Response(), outcome)))

    requests.add(SetBool, "~/pause", pause)
    requests.add(Trigger, "~/step", step)
    requests.add(Trigger, "~/reset", reset)


def _simulation_interfaces(node, control, requests) -> None:
    from rclpy.action import ActionServer, CancelResponse
    from rclpy.task import Future
    from simulation_interfaces.action import SimulateSteps
    from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
    from simulation_interfaces.srv import (GetSimulationState, GetSimulatorFeatures,
                                           ResetSimulation, SetSimulationState,
                                           StepSimulation)
    assert (SimulationState.STATE_STOPPED, SimulationState.STATE_PLAYING,
            SimulationState.STATE_PAUSED, SimulationState.STATE_QUITTING) == \
        (ctl.STOPPED, ctl.PLAYING, ctl.PAUSED, ctl.QUITTING)
    codes = {ctl.OK: Result.RESULT_OK, ctl.FAILED: Result.RESULT_OPERATION_FAILED,
             ctl.UNSUPPORTED: Result.RESULT_FEATURE_UNSUPPORTED,
             ctl.INCORRECT: Result.RESULT_INCORRECT_STATE}
    transition = {ctl.ALREADY: SetSimulationState.Response.ALREADY_IN_TARGET_STATE,
                  ctl.INCORRECT: SetSimulationState.Response.INCORRECT_TRANSITION}
    both = ResetSimulation.Request.SCOPE_TIME | ResetSimulation.Request.SCOPE_STATE
    f = SimulatorFeatures
    features = [f.SIMULATION_RESET, f.SIMULATION_STATE_GETTING, f.SIMULATION_STATE_SETTING,
                f.SIMULATION_STATE_PAUSE, f.STEP_SIMULATION_SINGLE,
                f.STEP_SIMULATION_MULTIPLE, f.STEP_SIMULATION_ACTION]

    def result(code, message, table=codes):
        return Result(result=table.get(code, codes.get(code, Result.RESULT_OPERATION_FAILED)),
                      error_message=message)

    def answer(kind, reply, table=codes):
        """done() of a request: its outcome as kind's response, sent."""
        def done(outcome):
            reply(kind.Response(result=result(*outcome[:2], table)))
        return done

    def get_features(_request, reply):
        reply(GetSimulatorFeatures.Response(features=SimulatorFeatures(
            features=features, spawn_formats=[],
            custom_info="rpr_flex_ros simulator_node: one step is one sample (1 / "
                        "publish_rate of sim time); reset restores time and state together "
                        "(scope default, all, or time | state); no entities or worlds")))

    def get_state(_request, reply):
        reply(GetSimulationState.Response(state=SimulationState(state=control.state),
                                          result=result(ctl.OK, "")))

    def set_state(request, reply):
        control.set_state(request.state.state,
                          answer(SetSimulationState, reply, {**codes, **transition}))

    def step(request, reply):
        control.step(request.steps, answer(StepSimulation, reply))

    def reset(request, reply):
        scope = request.scope
        if scope == ResetSimulation.Request.SCOPE_DEFAULT or scope & both == both:
            control.reset(answer(ResetSimulation, reply))
        else:
            answer(ResetSimulation, reply)((ctl.UNSUPPORTED, f"scope {scope}: time and state "
                                            "are reset together only (scope default, all or 3)"))

    async def simulate(goal):
        """Awaits the loop's answer: the executor's thread is free meanwhile."""
        n = goal.request.steps
        feedback = SimulateSteps.Feedback()

        def progress(done):
            feedback.completed_steps, feedback.remaining_steps = done, n - done
            goal.publish_feedback(feedback)

        finished = Future()
        control.step(n, finished.set_result, progress, lambda: goal.is_cancel_requested)
        code, message, done = await finished
        if goal.is_cancel_requested and done < n:
            goal.canceled()
        elif code == ctl.OK:
            goal.succeed()
        else:
            goal.abort()
        return SimulateSteps.Result(result=result(code, message))

    for kind, name, handler in (
            (GetSimulatorFeatures, "get_simulator_features", get_features),
            (GetSimulationState, "get_simulation_state", get_state),
            (SetSimulationState, "set_simulation_state", set_state),
            (StepSimulation, "step_simulation", step),
            (ResetSimulation, "reset_simulation", reset)):
        requests.add(kind, f"~/{name}", handler)
    node.simulate_steps = ActionServer(  # held by the node; the name spelled out in full
        node, SimulateSteps, f"{node.get_fully_qualified_name()}/simulate_steps", simulate,
        cancel_callback=lambda _goal: CancelResponse.ACCEPT)
