"""ROS 2 launch file (Jazzy workspace, `ros2 launch rpr_flex_ros pipeline.launch.py`):
trajectory_node and simulator_node with msg_config/pipeline.yaml. Same as
`python -m rpr_flex_ros.nodes.launcher`, which needs no launch package; nothing in this
repository uses this file."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("rpr_flex_ros")
    params_file = LaunchConfiguration("params_file")
    overrides = {"manipulator": LaunchConfiguration("manipulator"),
                 "duration": LaunchConfiguration("duration")}
    return LaunchDescription([
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "msg_config", "pipeline.yaml")),
        DeclareLaunchArgument("manipulator", default_value="3rpr",
                              description="1rpr | 2rpr | 3rpr or a manipulator YAML path"),
        DeclareLaunchArgument("duration", default_value="0.1",
                              description="s of sim time; 0 = until stopped"),
        Node(package="rpr_flex_ros", executable="trajectory_node", output="screen",
             parameters=[params_file, {"manipulator": overrides["manipulator"]}]),
        Node(package="rpr_flex_ros", executable="simulator_node", output="screen",
             parameters=[params_file, overrides]),
    ])
