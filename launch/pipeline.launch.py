"""ROS 2 launch file of the study pipeline (`ros2 launch rpr_flex_ros pipeline.launch.py`):
trajectory_node and simulator_node with msg_config/pipeline.yaml, optionally recorder_node;
with law:=pd or law:=tip a closed loop: controller_node with that law drives the simulator
(actuation effort, sync lockstep).

The launch ends when the simulator does (after `duration`, on a fault, or on Ctrl-C), or
when the trajectory node fails (e.g. a circle outside the workspace), and `ros2 launch`
exits with that node's code: 0 done, 2 a rejected parameter, an unreachable circle or a
failed integration. Arguments left empty keep the params file's values, and what that file
leaves out the manipulator file's (no default is restated here). With record:=true the
recorder writes every topic to `output` and both nodes wait for it (wait_for_subscribers).
Same as `python -m rpr_flex_ros.nodes.launcher`, which needs no launch package.
"""
import atexit
import logging
import os
import sys

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction,
                            RegisterEventHandler)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {  # name: (default, description)
    "params_file": (os.path.join(get_package_share_directory("rpr_flex_ros"), "msg_config",
                                 "pipeline.yaml"), "ROS params file of both nodes"),
    "manipulator": ("", "1rpr | 2rpr | 3rpr or a manipulator YAML path ('' = params file's)"),
    "duration": ("", "s of sim time, e.g. 0.5; 0 = until stopped ('' = params file's)"),
    "real_time_factor": ("", "sim seconds per wall second ('' = params file's)"),
    "law": ("", "pd | tip: close the loop, controller_node with this law driving the "
                "simulator (effort, lockstep); '' = the paper's prescribed motion"),
    "record": ("false", "true: also run recorder_node, writing `output`"),
    "output": ("", "bag file (.mcap) of the recorder ('' = rpr_<date>-<time>.mcap)"),
}


def _exit_with(code: int) -> None:
    """Make `ros2 launch` exit with code (launch itself only knows 0 and 1): after launch
    has shut down and returned, at interpreter exit, with the logs flushed first."""
    def finish():
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    atexit.register(finish)


def _ends_launch(name: str, only_on_failure: bool):
    def on_exit(event, _context):
        code = event.returncode
        if only_on_failure and code == 0:
            return None
        if code:
            _exit_with(code)
        return [LogInfo(msg=f"{name} exited with code {code}: shutting the launch down"),
                EmitEvent(event=Shutdown(reason=f"{name} exited with code {code}"))]
    return on_exit


def _params_file_value(params_file: str, name: str):
    """The value of parameter `name` in the params file (its first section that sets it),
    None where none does (or the file is unreadable: the nodes say why, in one line)."""
    try:
        with open(params_file, encoding="utf-8") as f:
            sections = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError):
        sections = {}
    for section in sections.values() if isinstance(sections, dict) else ():
        values = section.get("ros__parameters") if isinstance(section, dict) else None
        if isinstance(values, dict) and values.get(name) is not None:
            return values[name]
    return None


def _recorder(value: dict, law: str) -> dict:
    """The recorder's parameters over the params file's: the manipulator the nodes run (the
    argument, else the params file's, else the nodes' own default; the recorder's default
    is none), so a bag's metadata names what was simulated; in a closed loop also effort
    mode (after the file's overrides), sync and law."""
    from rpr_flex_ros.nodes.parameters import SHARED
    out = {"manipulator": value["manipulator"]
           or str(_params_file_value(value["params_file"], "manipulator") or "")
           or next(s.default for s in SHARED if s.name == "manipulator")}
    if law:
        overrides = _params_file_value(value["params_file"], "overrides")
        overrides = overrides if isinstance(overrides, list) else []  # else the nodes refuse
        out.update(overrides=[str(o) for o in overrides] + ["actuation.mode=effort"],
                   sync="lockstep", law=law)
    if value["output"]:
        out["output"] = value["output"]
    return out


def _nodes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    params = {k: (float(v) if k != "manipulator" else v)
              for k, v in value.items() if k in ("manipulator", "duration", "real_time_factor")
              and v != ""}
    record = value["record"].lower() in ("true", "1", "yes")
    law = value["law"]
    gate = {"wait_for_subscribers": 1} if record else {}
    loop = {"actuation": "effort", "sync": "lockstep"} if law else {}
    manipulator = {k: v for k, v in params.items() if k == "manipulator"}
    trajectory = Node(package="rpr_flex_ros", executable="trajectory_node", output="screen",
                      parameters=[value["params_file"], manipulator, gate])
    simulator = Node(package="rpr_flex_ros", executable="simulator_node", output="screen",
                     parameters=[value["params_file"], params, gate, loop])
    actions = [trajectory, simulator,
               RegisterEventHandler(OnProcessExit(target_action=simulator,
                                                  on_exit=_ends_launch("simulator_node", False))),
               RegisterEventHandler(OnProcessExit(target_action=trajectory,
                                                  on_exit=_ends_launch("trajectory_node", True)))]
    if law:
        controller = Node(package="rpr_flex_ros", executable="controller_node", output="screen",
                          parameters=[value["params_file"], manipulator, {"law": law}])
        actions += [controller, RegisterEventHandler(OnProcessExit(
            target_action=controller, on_exit=_ends_launch("controller_node", True)))]
    if record:
        actions.insert(0, Node(package="rpr_flex_ros", executable="recorder_node",
                               output="screen",
                               parameters=[value["params_file"], _recorder(value, law)]))
    return actions


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_nodes)])
