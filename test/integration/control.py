"""Test client of the simulator's control services, in its own process: runs a list of
operations in order and prints one line per operation on stderr,
`control: OP -> {json}`, then `control: done`.

Usage: control.py OP ...   (run with the project's python for the std_srvs services, with
a Jazzy venv's for ROS 2 Simulation Interfaces)
  std_srvs:               pause | play | step | reset
  simulation_interfaces:  features | state | set:playing|paused|stopped|quitting | sistep:N
                          | sireset[:SCOPE] | action:N[:CANCEL_AFTER_FEEDBACKS]
  both:                   param:NODE:NAME:FLOAT (a live parameter change)
                          | quiet:SECONDS[:AFTER_NS] (counts the /clock messages later than
                          AFTER_NS (default 0) that arrive in that much wall time) | diagnostics:LEVEL (waits for a /diagnostics status
                          of that level: OK, WARN, ERROR; prints its values)
"""
import json
import sys
import time
import uuid

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import messages, qos

SIMULATOR = "/simulator_node"
TIMEOUT = 60.0  # s, for a service to appear and for one call (a loaded 2-core machine)
FEEDBACK_REPAIR = 5.0  # s: more than one Fast DDS heartbeat period (3 s)


class Control(Node):
    def __init__(self, ops: list[str]) -> None:
        super().__init__("control_client")
        self.ops = ops
        self.clock_ns: list[int] = []
        self.diagnostics = []
        self.create_subscription(messages.message_type(topics.CLOCK), topics.CLOCK.name,
                                 lambda m: self.clock_ns.append(messages.to_ns(m.clock)),
                                 qos.subscriber(topics.CLOCK))
        self.create_subscription(messages.message_type(topics.DIAGNOSTICS),
                                 topics.DIAGNOSTICS.name, self.diagnostics.append,
                                 qos.subscriber(topics.DIAGNOSTICS))
        self.clients_ = {}

    def call(self, kind, name: str, request):
        client = self.clients_.get(name) or self.create_client(kind, f"{SIMULATOR}/{name}")
        self.clients_[name] = client
        if not client.wait_for_service(timeout_sec=TIMEOUT):
            raise SystemExit(f"control: no service {SIMULATOR}/{name}")
        future = client.call_async(request)
        self.ex.spin_until_future_complete(future, timeout_sec=TIMEOUT)
        if not future.done():
            raise SystemExit(f"control: {name} did not answer within {TIMEOUT} s")
        return future.result()

    def op(self, text: str) -> dict:
        name, *args = text.split(":")
        if name == "quiet":
            after = int(args[1]) if len(args) > 1 else 0
            start = len(self.clock_ns)
            deadline = time.monotonic() + float(args[0])
            while (left := deadline - time.monotonic()) > 0:
                self.ex.spin_once(timeout_sec=left)
            return {"clock_messages": sum(1 for t in self.clock_ns[start:] if t > after)}
        if name == "diagnostics":
            levels = {"OK": 0, "WARN": 1, "ERROR": 2}
            deadline = time.monotonic() + TIMEOUT
            while time.monotonic() < deadline:
                for array in self.diagnostics:
                    for status in array.status:
                        if ord(status.level) == levels[args[0]]:
                            return {"message": status.message,
                                    "values": {kv.key: kv.value for kv in status.values}}
                self.diagnostics.clear()
                self.ex.spin_once(timeout_sec=0.1)
            raise SystemExit(f"control: no {args[0]} on /diagnostics within {TIMEOUT} s")
        if name == "param":  # param:NODE:NAME:FLOAT, a live change as `ros2 param set`
            return self.set_param(*args)
        if name in ("pause", "play", "step", "reset"):
            from std_srvs.srv import SetBool, Trigger
            if name in ("pause", "play"):
                r = self.call(SetBool, "pause", SetBool.Request(data=name == "pause"))
            else:
                r = self.call(Trigger, name, Trigger.Request())
            return {"success": r.success, "message": r.message}
        return self.standard(name, args)

    def set_param(self, node: str, param: str, value: str) -> dict:
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self, node)
        if not client.wait_for_services(timeout_sec=TIMEOUT):
            raise SystemExit(f"control: no parameter services of {node}")
        future = client.set_parameters([Parameter(param, value=float(value))])
        self.ex.spin_until_future_complete(future, timeout_sec=TIMEOUT)
        if not future.done():
            raise SystemExit(f"control: {node} did not answer within {TIMEOUT} s")
        result = future.result().results[0]
        return {"successful": result.successful, "reason": result.reason}

    def standard(self, name: str, args: list[str]) -> dict:
        from simulation_interfaces.msg import SimulationState
        from simulation_interfaces.srv import (GetSimulationState, GetSimulatorFeatures,
                                               ResetSimulation, SetSimulationState,
                                               StepSimulation)
        if name == "features":
            f = self.call(GetSimulatorFeatures, "get_simulator_features",
                          GetSimulatorFeatures.Request()).features
            return {"features": list(f.features), "custom_info": f.custom_info}
        if name == "state":
            r = self.call(GetSimulationState, "get_simulation_state",
                          GetSimulationState.Request())
            return {"state": r.state.state, "result": r.result.result}
        if name == "set":
            state = getattr(SimulationState, f"STATE_{args[0].upper()}")
            r = self.call(SetSimulationState, "set_simulation_state",
                          SetSimulationState.Request(state=SimulationState(state=state)))
        elif name == "sistep":
            r = self.call(StepSimulation, "step_simulation",
                          StepSimulation.Request(steps=int(args[0])))
        elif name == "sireset":
            r = self.call(ResetSimulation, "reset_simulation",
                          ResetSimulation.Request(scope=int(args[0]) if args else 0))
        elif name == "action":
            return self.action(int(args[0]), int(args[1]) if len(args) > 1 else None)
        else:
            raise SystemExit(f"control: unknown operation {name}")
        return {"result": r.result.result, "message": r.result.error_message}

    def action(self, steps: int, cancel_after: int | None) -> dict:
        from rclpy.action import ActionClient
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from simulation_interfaces.action import SimulateSteps
        from unique_identifier_msgs.msg import UUID
        name = f"{SIMULATOR}/simulate_steps"
        client = ActionClient(self, SimulateSteps, name)
        # rclpy's ActionClient drops a goal's feedback that arrives after its result
        # (client.py, _remove_pending_result_request), and feedback and result travel on
        # different DDS entities: the feedback is read off its topic instead, where the
        # last one is delivered (reliable) however late.
        feedback, goal_id = [], uuid.uuid4().bytes
        wire = self.create_subscription(
            SimulateSteps.Impl.FeedbackMessage, f"{name}/_action/feedback",
            lambda m: feedback.append((m.feedback.completed_steps, m.feedback.remaining_steps))
            if bytes(m.goal_id.uuid) == goal_id else None,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + TIMEOUT
        while (not client.wait_for_server(timeout_sec=0.1) or wire.get_publisher_count() < 1) \
                and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.1)
        if wire.get_publisher_count() < 1:
            raise SystemExit("control: no action server simulate_steps")
        sent = client.send_goal_async(SimulateSteps.Goal(steps=steps),
                                      goal_uuid=UUID(uuid=list(goal_id)))
        self.ex.spin_until_future_complete(sent, timeout_sec=TIMEOUT)
        goal = sent.result()
        if cancel_after is not None:
            deadline = time.monotonic() + TIMEOUT
            while len(feedback) < cancel_after and time.monotonic() < deadline:
                self.ex.spin_once(timeout_sec=0.1)
            cancelled = goal.cancel_goal_async()
            self.ex.spin_until_future_complete(cancelled, timeout_sec=TIMEOUT)
        done = goal.get_result_async()
        self.ex.spin_until_future_complete(done, timeout_sec=TIMEOUT)
        out = done.result()
        # Feedback sent before the result may trail it, and a reliable sample lost on its
        # first send is resent only at the writer's next heartbeat (Fast DDS: every 3 s): a
        # goal that ran all its steps (no message) waits up to FEEDBACK_REPAIR s for its last
        # feedback (steps, 0), any other goal 1 s.
        complete = not out.result.result.error_message
        deadline = time.monotonic() + (FEEDBACK_REPAIR if complete else 1.0)
        while time.monotonic() < deadline and not (complete and feedback[-1:] == [(steps, 0)]):
            self.ex.spin_once(timeout_sec=0.1)
        self.destroy_subscription(wire)
        return {"accepted": goal.accepted, "status": out.status,
                "result": out.result.result.result, "message": out.result.result.error_message,
                "feedback": feedback}

    def run(self) -> None:
        for text in self.ops:
            print(f"control: {text} -> {json.dumps(self.op(text))}", file=sys.stderr,
                  flush=True)
        print("control: done", file=sys.stderr, flush=True)


if __name__ == "__main__":
    # A test tool, not a node of the package: plain rclpy, spun in its own calls; the
    # harness ends it with SIGTERM at the latest.
    rclpy.init()
    node = Control(sys.argv[1:])
    node.ex = SingleThreadedExecutor()
    node.ex.add_node(node)
    try:
        node.run()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
