"""The simulator's control services, under the node's name (like Gazebo's /gzserver/...).

Where simulation_interfaces is installed (a Jazzy install; ROS 2 Simulation Interfaces
1.5.1): ~/get_simulator_features, ~/get_simulation_state, ~/set_simulation_state,
~/step_simulation, ~/reset_simulation and the action ~/simulate_steps. Elsewhere (the PyPI
wheels have no simulation_interfaces) the same operations with std_srvs: ~/pause (SetBool:
true pauses, false plays), ~/step (Trigger: parameter step_count samples) and ~/reset
(Trigger). One step is one sample, 1 / publish_rate of sim time. The callbacks block until
the simulation loop has done what they ask, so they sit in a reentrant callback group of
a multi-threaded executor.
"""
from __future__ import annotations

from rclpy.callback_groups import ReentrantCallbackGroup

from . import sim_control as ctl

INTERFACES = "simulation_interfaces"
STD_SRVS = "std_srvs"


def serve(node, control: ctl.Control) -> str:
    """Create the services on node; -> which set it got (INTERFACES or STD_SRVS)."""
    group = ReentrantCallbackGroup()
    try:
        import simulation_interfaces.srv  # noqa: F401  (a Jazzy install only)
    except ImportError:
        _std_srvs(node, control, group)
        return STD_SRVS
    _simulation_interfaces(node, control, group)
    return INTERFACES


def _std_srvs(node, control, group) -> None:
    from std_srvs.srv import SetBool, Trigger

    def reply(response, outcome):
        code, message = outcome[:2]
        response.success = code in (ctl.OK, ctl.ALREADY)
        response.message = message or "done"
        return response

    def pause(request, response):
        return reply(response, control.set_state(ctl.PAUSED if request.data else ctl.PLAYING))

    def step(_request, response):
        steps = node.get_parameter("step_count").value
        return reply(response, control.step(steps))

    def reset(_request, response):
        return reply(response, control.reset())

    node.create_service(SetBool, "~/pause", pause, callback_group=group)
    node.create_service(Trigger, "~/step", step, callback_group=group)
    node.create_service(Trigger, "~/reset", reset, callback_group=group)


def _simulation_interfaces(node, control, group) -> None:
    from rclpy.action import ActionServer, CancelResponse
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

    def get_features(_request, response):
        response.features = SimulatorFeatures(
            features=features, spawn_formats=[],
            custom_info="rpr_flex_ros simulator_node: one step is one sample (1 / "
                        "publish_rate of sim time); reset restores time and state together "
                        "(scope default, all, or time | state); no entities or worlds")
        return response

    def get_state(_request, response):
        response.state = SimulationState(state=control.state)
        response.result = result(ctl.OK, "")
        return response

    def set_state(request, response):
        code, message = control.set_state(request.state.state)
        response.result = result(code, message, {**codes, **transition})
        return response

    def step(request, response):
        code, message, _ = control.step(request.steps)
        response.result = result(code, message)
        return response

    def reset(request, response):
        scope = request.scope
        if scope == ResetSimulation.Request.SCOPE_DEFAULT or scope & both == both:
            response.result = result(*control.reset())
        else:
            response.result = result(ctl.UNSUPPORTED, f"scope {scope}: time and state are "
                                     "reset together only (scope default, all or 3)")
        return response

    def simulate(goal):
        n = goal.request.steps
        feedback = SimulateSteps.Feedback()

        def progress(done):
            feedback.completed_steps, feedback.remaining_steps = done, n - done
            goal.publish_feedback(feedback)

        code, message, done = control.step(n, progress, lambda: goal.is_cancel_requested)
        if goal.is_cancel_requested and done < n:
            goal.canceled()
        elif code == ctl.OK:
            goal.succeed()
        else:
            goal.abort()
        return SimulateSteps.Result(result=result(code, message))

    for kind, name, callback in (
            (GetSimulatorFeatures, "get_simulator_features", get_features),
            (GetSimulationState, "get_simulation_state", get_state),
            (SetSimulationState, "set_simulation_state", set_state),
            (StepSimulation, "step_simulation", step),
            (ResetSimulation, "reset_simulation", reset)):
        node.create_service(kind, f"~/{name}", callback, callback_group=group)
    node.simulate_steps = ActionServer(  # held by the node; the name spelled out in full
        node, SimulateSteps, f"{node.get_fully_qualified_name()}/simulate_steps", simulate,
        callback_group=group,
        cancel_callback=lambda _goal: CancelResponse.ACCEPT)
