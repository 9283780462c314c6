"""The topic contract (docs/architecture.md, docs/ros.md), defined once: names, message types,
QoS, frames, joints.

Plain data, no rclpy import: nodes, recorder, replay and the offline bag analysis all read
it (nodes/qos.py turns a Qos into an rclpy profile). Names are written as a bag and a
single user without a namespace see them (/rpr/..., /clock); the nodes create them
relative (Topic.relative), so a pipeline started in a namespace (`-r __ns:=/run1`, what the
launcher does) keeps all of its topics, its clock included, under that namespace.
"""
from __future__ import annotations

from dataclasses import dataclass

from .model.layout import BASE_FRAME, PLATFORM_JOINT  # noqa: F401 (BASE_FRAME: the contract's)


@dataclass(frozen=True)
class Qos:
    """A topic's QoS as plain data: KEEP_LAST history of `depth`, reliable or best effort,
    latched (transient local) or volatile; a subscriber keeps `subscriber_depth` (default
    depth) messages queued."""
    depth: int
    reliable: bool = True
    latched: bool = False
    subscriber_depth: int | None = None


# State topics and /clock: reliable, with one second of 1 kHz samples buffered so that a
# subscriber that falls briefly behind catches up instead of losing samples.
STATE_QOS = Qos(depth=1000)
# /rpr/actuator_command: the latest preview is latched (transient local), so a simulator that
# starts after the trajectory node still receives the preview that covers t = 0.
COMMAND_QOS = Qos(depth=1, latched=True, subscriber_depth=10)
# /rpr/effort_command: reliable, every command kept until taken (lockstep answers each state
# sample with one), volatile: a command is only meaningful for the run it answers. Its
# publisher keeps a second at 1 kHz as the state topics do (the simulator's in-process loop
# publishes each applied command at the state's pace: a recorder briefly behind catches up);
# a subscriber, the simulator's command inbox among them, holds 100 (a flood stays bounded).
EFFORT_QOS = Qos(depth=1000, subscriber_depth=100)
# The largest effort command decoded: a command of the three actuated joints is ~150 bytes;
# one of a million names was ~28 MB, and 100 of them queued ran a simulator out of memory.
MAX_COMMAND_BYTES = 65_536


@dataclass(frozen=True)
class Topic:
    """One topic of the contract: name, type, what it carries, QoS."""
    name: str
    type: str  # ROS 2 type name, pkg/msg/Type
    description: str
    qos: Qos = STATE_QOS
    max_bytes: int | None = None  # a subscriber decodes no larger message (serialised)

    @property
    def relative(self) -> str:
        """The name the nodes create: resolved in the node's namespace (/ without one)."""
        return self.name.lstrip("/")


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "simulation time")
JOINT_STATES = Topic("/rpr/joint_states", "sensor_msgs/msg/JointState",
                     "rho_i (m, m/s), theta_i and the platform angle phi_p (rad, rad/s); "
                     "effort: prescribed = the driving multipliers: force (N) on rho_d, torque "
                     "(N m) on theta_d and the torque (N m) holding phi_p; effort mode = the "
                     "applied (saturated) efforts, in lockstep those held over "
                     "[t_k-1, t_k]; 0 on passive joints")
MODAL_STATES = Topic("/rpr/modal_states", "sensor_msgs/msg/JointState",
                     "eta_i_j (m) and rates (m/s) of every link mode")
TIP_DEFLECTION = Topic("/rpr/tip_deflection", "sensor_msgs/msg/JointState",
                       "w_i(l) (m) as position and its rate (m/s) as velocity, one entry per "
                       "link named link_i")
PLATFORM_POSE = Topic("/rpr/platform_pose", "geometry_msgs/msg/PoseStamped",
                      "actual platform pose x_p, y_p (m), phi_p as yaw quaternion, frame base")
REFERENCE_POSE = Topic("/rpr/reference_pose", "geometry_msgs/msg/PoseStamped",
                       "desired platform pose (Eq 22), frame base")
ACTUATOR_COMMAND = Topic("/rpr/actuator_command", "trajectory_msgs/msg/JointTrajectory",
                         "rho_d, theta_d, phi_p: positions, velocities, accelerations over "
                         "a short preview horizon; header.frame_id names the pipeline "
                         "(manipulator and trajectory identity)", COMMAND_QOS)
EFFORT_COMMAND = Topic("/rpr/effort_command", "sensor_msgs/msg/JointState",
                       "effort mode: efforts (N on rho_i, N m on theta_i and phi_p) of the "
                       "actuated joints by name, any order; header.stamp = the sim time of "
                       "the state sample they answer (one answer per sample; a larger "
                       f"message than {MAX_COMMAND_BYTES} bytes is dropped undecoded)",
                       EFFORT_QOS, MAX_COMMAND_BYTES)
MARKERS = Topic("/rpr/markers", "visualization_msgs/msg/MarkerArray",
                "deformed links (line strips) and platform (triangle) for RViz / Foxglove")

# The simulator's status topics, outside the recorded contract (ALL).
SIMULATION_STATE = Topic("/rpr/simulation_state", "std_msgs/msg/UInt8",
                         "the simulation state, latched: 0 stopped, 1 playing, 2 paused, "
                         "3 quitting (the numbers of simulation_interfaces/SimulationState)",
                         Qos(depth=1, latched=True))
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                    "the simulator's status at 1 Hz of wall time (ROS diagnostics convention)",
                    Qos(depth=10))

# The robot's description for RViz and Foxglove (issue 19), published by the simulator
# (nodes/outputs.py) and recorded by default, outside the contract the analysis reads (ALL).
# Frame names carry the prefix of the pipeline's namespace (model/frames.frame_prefix); the
# topics are relative, so they follow the namespace as well.
TF = Topic("/tf", "tf2_msgs/msg/TFMessage", "every moving frame of the URDF (model/frames.py) "
           "in its parent's, stamped like the state", Qos(depth=100))
TF_STATIC = Topic("/tf_static", "tf2_msgs/msg/TFMessage", "the URDF's fixed frames (the "
                  "platform's corners), latched", Qos(depth=1, latched=True))
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/msg/String",
                          "the URDF of the manipulator (model/urdf.py), latched",
                          Qos(depth=1, latched=True))
URDF_JOINT_STATES = Topic("/rpr/urdf_joint_states", "sensor_msgs/msg/JointState",
                          "the URDF's joint values (rad, m), segment bends included: what a "
                          "robot_state_publisher turns into the same TF", Qos(depth=100))
DESCRIPTION_TOPICS = (TF, TF_STATIC, ROBOT_DESCRIPTION, URDF_JOINT_STATES)

# Every node's claim on its name (nodes/claim.py), private to the node (~ = its fully
# qualified name), so only nodes of one name meet there.
CLAIM = Topic("~/claim", "std_msgs/msg/String", "who runs under this node name, since when: "
              "JSON {node, pid, host, started_ns, token}, latched", Qos(depth=1, latched=True),
              max_bytes=4096)

# The trajectory node's plan, outside the recorded contract too (the reference pose a bag
# records already follows it): latched, so a controller that starts later gets it.
TRAJECTORY_CHANGES = Topic("/rpr/trajectory_changes", "std_msgs/msg/String",
                           "the trajectory node's accepted live changes, all of them in order, "
                           "as JSON: {trajectory: digest of the starting circle, changes: "
                           "[{start_s, blend_time_s, radius_m, frequency_hz, orientation_rad, "
                           "centre_m}]} (the new circle of each); a controller tracks the same "
                           "reference from it", Qos(depth=1, latched=True))

SIMULATOR_TOPICS = (CLOCK, JOINT_STATES, MODAL_STATES, TIP_DEFLECTION, PLATFORM_POSE, MARKERS)
# The trajectory node's gate topic (/rpr/reference_pose) last, as the simulator's: a recorder
# subscribes in this order, so a gate matched means the other topics are matched too.
TRAJECTORY_TOPICS = (ACTUATOR_COMMAND, REFERENCE_POSE)
# Published by a controller, so only in effort mode: a recorder waits for them before its
# gate only when the manipulator it records is in effort mode.
CONTROLLER_TOPICS = (EFFORT_COMMAND,)
ALL = SIMULATOR_TOPICS + TRAJECTORY_TOPICS + CONTROLLER_TOPICS
# every topic a bag may hold by default, by name: a replay publishes each with its QoS
# (the robot's description and /tf_static latched again)
BY_NAME = {t.name: t for t in ALL + DESCRIPTION_TOPICS}
# rclpy's own: every node announces its parameter changes here, so a bag of it records the
# live changes (`ros2 param set`) with their time; recorded by default, published by rclpy.
# Absolute: rclpy publishes it at /parameter_events whatever the node's namespace.
PARAMETER_EVENTS = Topic("/parameter_events", "rcl_interfaces/msg/ParameterEvent",
                         "parameters declared or changed by any node (rclpy), wall-clock stamps")


def link_names(n: int) -> list[str]:
    """Names in /rpr/tip_deflection: link_1..link_n."""
    return [f"link_{i}" for i in range(1, n + 1)]


def drive_names(driven_chain: int) -> list[str]:
    """Joint names of /rpr/actuator_command: the moving constraints of Eqs (23)-(25)."""
    return [f"rho_{driven_chain}", f"theta_{driven_chain}", PLATFORM_JOINT]
