"""ROS 2 launch file of the study pipeline (`ros2 launch rpr_flex_ros pipeline.launch.py`):
trajectory_node and simulator_node with msg_config/pipeline.yaml, optionally recorder_node;
with law:=pd or law:=tip (or an installed plugin's name, or module:Class) a closed loop: the
simulator runs that controller plugin in its own loop (parameter controller), or, with
loop:=lockstep, controller_node runs it beside the simulator (actuation effort, sync
lockstep), over topics.

The launch ends when the simulator does (after `duration`, on a fault, or on Ctrl-C), or
when the trajectory node fails (e.g. a circle outside the workspace), and `ros2 launch`
exits with that node's code: 0 done, 2 a rejected parameter, an unreachable circle or a
failed integration. Arguments left empty keep the params file's values, and what that file
leaves out the manipulator file's (no default is restated here). With record:=true the
recorder writes every topic to `output` and both nodes wait for it (wait_for_subscribers).

namespace:=NS puts every node, topic, /clock and frame of the pipeline under NS (default:
the bare names, /rpr/..., /clock, frame base); a second pipeline started with the names of
one that runs refuses to start, naming it and a namespace:= that separates them
(nodes/claim.py); a recorder records only its own launch's pipeline (it ends the launch
with one line where another runs under these names). overrides:= adds manipulator overrides to the params file's, gains:= sets
the law's gains (law:= only); both take KEY=VALUE items separated by spaces or a YAML list.
rviz:=true also starts rviz2 with the shipped view (rviz/pipeline.rviz, rewritten for NS)
where rviz2 is installed, and says so in one line where it is not.
Same as `python -m rpr_flex_ros.nodes.launcher`, which needs no launch package.
"""
import atexit
import logging
import os
import sys
import tempfile
import uuid

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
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
    "law": ("", "pd | tip | a plugin name | module:Class: close the loop with this "
                "controller plugin; '' = the paper's prescribed motion"),
    "loop": ("in-process", "with law:=, in-process = the simulator runs the plugin in its own "
                           "loop; lockstep = controller_node runs it, over topics"),
    "record": ("false", "true: also run recorder_node, writing `output`"),
    "output": ("", "bag file (.mcap) of the recorder ('' = rpr_<date>-<time>.mcap)"),
    "namespace": ("", "ROS namespace of every node, topic, /clock and frame ('' = none: "
                      "/rpr/..., /clock, frame base)"),
    "overrides": ("", "manipulator overrides added to the params file's: KEY=VALUE items "
                      "separated by spaces, or a YAML list, e.g. 'link.diameter=0.006'"),
    "gains": ("", "gains of law:= as KEY=VALUE items, e.g. 'kp_rho=2e4 kd_rho=200' "
                  "(the plugin's Gains, its parameters gains.NAME)"),
    "rviz": ("false", "true: also start rviz2 with the shipped view (where installed)"),
}
TRUE = ("true", "1", "yes")
EXIT_ERROR = 2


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


def _items(name: str, text: str) -> list[str]:
    """A list argument: KEY=VALUE items separated by spaces, or a YAML list of them."""
    text = text.strip()
    if not text.startswith("["):
        return text.split()
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError:
        items = None
    if not isinstance(items, list) or not all(isinstance(i, str) for i in items):
        _refuse(f"{name}:={text}: expected KEY=VALUE items separated by spaces or a YAML "
                "list of them, e.g. \"['link.diameter=0.006', 'trajectory.radius=0.02']\"")
    return items


def _refuse(message: str):
    """End the launch with one line and exit code 2 (bad input, as the nodes' own)."""
    _exit_with(EXIT_ERROR)
    raise RuntimeError(message)  # launch prints it in one line and shuts down


def _namespace(text: str) -> str:
    """The namespace argument as an absolute ROS namespace ('' = none, '/')."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace
    ns = "/" + text.strip().strip("/")
    try:
        validate_namespace(ns)
    except InvalidNamespaceException:
        _refuse(f"namespace:={text}: a ROS namespace holds letters, digits, _ and / only, "
                "and no part starts with a digit (e.g. run2)")
    return ns


def _overrides(value: dict) -> list[str]:
    """The params file's overrides and then the argument's (a later key wins)."""
    overrides = _params_file_value(value["params_file"], "overrides")
    overrides = overrides if isinstance(overrides, list) else []  # else the nodes refuse
    return [str(o) for o in overrides] + _items("overrides", value["overrides"])


def _rviz(namespace: str) -> list:
    """rviz2 with the shipped view for namespace (on sim time, its TF and clock there), or
    one line saying it is not installed."""
    try:
        get_package_share_directory("rviz2")
    except PackageNotFoundError:
        return [LogInfo(msg="rviz:=true: rviz2 is not installed here (a desktop ROS 2 Jazzy "
                            "install brings it); running without it")]
    from rpr_flex_ros import views
    config = tempfile.NamedTemporaryFile("w", suffix=".rviz", prefix="rpr_", delete=False)
    with config:
        config.write(views.view("rviz", namespace))
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    remaps = [(f"/{t}", f"{ns}/{t}") for t in ("tf", "tf_static", "clock")] if ns else []
    return [Node(package="rviz2", executable="rviz2", output="screen",
                 arguments=["-d", config.name], parameters=[{"use_sim_time": True}],
                 remappings=remaps)]


def _gain_parameters(gains: list[str]) -> dict:
    """gains:= KEY=VALUE items as the controller's parameters gains.KEY (a number written
    2e4, a string to YAML, as a float); the plugin's Gains check them."""
    from rpr_flex_ros.errors import ParameterError
    from rpr_flex_ros.schema import parse_override
    out = {}
    for item in gains:
        try:
            key, value = parse_override(item)
        except ParameterError as exc:
            _refuse(f"gains:=: {exc}")
        try:
            value = float(value) if isinstance(value, str) else value
        except ValueError:
            pass
        out[f"gains.{key}"] = value
    return out


def _recorder(value: dict, law: str, overrides: list[str], gains: list[str]) -> dict:
    """The recorder's parameters over the params file's: the manipulator the nodes run (the
    argument, else the params file's, else the nodes' own default; the recorder's default
    is none) and their overrides, so a bag's metadata names what was simulated; in a closed
    loop also effort mode (after those overrides), sync, law and gains."""
    from rpr_flex_ros.nodes.parameters import SHARED
    out = {"manipulator": value["manipulator"]
           or str(_params_file_value(value["params_file"], "manipulator") or "")
           or next(s.default for s in SHARED if s.name == "manipulator")}
    if overrides:
        out["overrides"] = overrides
    if law:
        out.update(overrides=overrides + ["actuation.mode=effort"], sync=value["loop"],
                   law=law, **({"gains": gains} if gains else {}))
    if value["output"]:
        out["output"] = value["output"]
    return out


def _nodes(context):
    from rpr_flex_ros.nodes.claim import LAUNCH_ENV
    from rpr_flex_ros.nodes.launcher import namespace_args
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    params = {k: (float(v) if k != "manipulator" else v)
              for k, v in value.items() if k in ("manipulator", "duration", "real_time_factor")
              and v != ""}
    record = value["record"].lower() in TRUE
    law = value["law"]
    from rpr_flex_ros.control import LOOPS
    if value["loop"] not in LOOPS:
        _refuse(f"loop:={value['loop']}: must be one of {', '.join(LOOPS)}")
    lockstep = bool(law) and value["loop"] == "lockstep"
    gains = _items("gains", value["gains"])
    if gains and not law:
        _refuse(f"gains:={value['gains']} needs a control law: law:=pd or law:=tip")
    overrides = _overrides(value) if value["overrides"].strip() else []
    common = [{"overrides": overrides}] if overrides else []
    ns = namespace_args(_namespace(value["namespace"]))
    gate = {"wait_for_subscribers": 1} if record else {}
    loop = {"actuation": "effort", "sync": "lockstep"} if lockstep else \
        {"controller": law, **_gain_parameters(gains)} if law else {}
    manipulator = {k: v for k, v in params.items() if k == "manipulator"}

    launch = {LAUNCH_ENV: uuid.uuid4().hex}  # the nodes' claims name their launch

    def node(executable: str, *extra: dict) -> Node:
        return Node(package="rpr_flex_ros", executable=executable, output="screen",
                    ros_arguments=ns or None, parameters=[value["params_file"], *extra],
                    additional_env=launch)
    trajectory = node("trajectory_node", manipulator, *common, gate)
    simulator = node("simulator_node", params, *common, gate, loop)
    actions = [trajectory, simulator,
               RegisterEventHandler(OnProcessExit(target_action=simulator,
                                                  on_exit=_ends_launch("simulator_node", False))),
               RegisterEventHandler(OnProcessExit(target_action=trajectory,
                                                  on_exit=_ends_launch("trajectory_node", True)))]
    if lockstep:
        controller = node("controller_node", manipulator, *common,
                          {"law": law, **_gain_parameters(gains)})
        actions += [controller, RegisterEventHandler(OnProcessExit(
            target_action=controller, on_exit=_ends_launch("controller_node", True)))]
    if record:
        recorder = node("recorder_node", _recorder(value, law, _overrides(value), gains))
        actions[:0] = [recorder, RegisterEventHandler(OnProcessExit(
            target_action=recorder, on_exit=_ends_launch("recorder_node", True)))]
    if value["rviz"].lower() in TRUE:
        actions += _rviz(value["namespace"])
    return actions


def generate_launch_description():
    """The pipeline's launch arguments and the nodes they start (ros2 launch's entry point)."""
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_nodes)])
