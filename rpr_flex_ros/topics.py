"""The topic contract (DESIGN.md), defined once: names, message types, frames, joint names.

Plain data, no rclpy import: nodes, recorder and the offline bag analysis all read it.
"""
from __future__ import annotations

from dataclasses import dataclass

BASE_FRAME = "base"


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS 2 type name, pkg/msg/Type
    description: str


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "simulation time")
JOINT_STATES = Topic("/rpr/joint_states", "sensor_msgs/msg/JointState",
                     "rho_i (m, m/s), theta_i and the platform angle phi_p (rad, rad/s); "
                     "effort = the driving multipliers: force (N) on rho_d, torque (N m) on "
                     "theta_d and the torque (N m) holding phi_p, 0 on passive joints")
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
                         "a short preview horizon")
MARKERS = Topic("/rpr/markers", "visualization_msgs/msg/MarkerArray",
                "deformed links (line strips) and platform (triangle) for RViz / Foxglove")

SIMULATOR_TOPICS = (CLOCK, JOINT_STATES, MODAL_STATES, TIP_DEFLECTION, PLATFORM_POSE, MARKERS)
# The trajectory node's gate topic (/rpr/reference_pose) last, as the simulator's: a recorder
# subscribes in this order, so a gate matched means the other topics are matched too.
TRAJECTORY_TOPICS = (ACTUATOR_COMMAND, REFERENCE_POSE)
ALL = SIMULATOR_TOPICS + TRAJECTORY_TOPICS
# rclpy's own: every node announces its parameter changes here, so a bag of it records the
# live changes (`ros2 param set`) with their time; recorded by default, published by rclpy.
PARAMETER_EVENTS = Topic("/parameter_events", "rcl_interfaces/msg/ParameterEvent",
                         "parameters declared or changed by any node (rclpy), wall-clock stamps")
RECORDED = ALL + (PARAMETER_EVENTS,)


PLATFORM_JOINT = "phi_p"  # the platform angle, driven by Eq (25)


def joint_names(n: int) -> list[str]:
    """Names in /rpr/joint_states: rho_1..rho_n, theta_1..theta_n, phi_p."""
    return ([f"rho_{i}" for i in range(1, n + 1)] + [f"theta_{i}" for i in range(1, n + 1)]
            + [PLATFORM_JOINT])


def modal_names(n: int, r: int) -> list[str]:
    return [f"eta_{i}_{j}" for i in range(1, n + 1) for j in range(1, r + 1)]


def link_names(n: int) -> list[str]:
    return [f"link_{i}" for i in range(1, n + 1)]


def drive_names(driven_chain: int) -> list[str]:
    """Joint names of /rpr/actuator_command: the moving constraints of Eqs (23)-(25)."""
    return [f"rho_{driven_chain}", f"theta_{driven_chain}", PLATFORM_JOINT]
