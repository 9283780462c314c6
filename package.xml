<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rpr_flex_ros</name>
  <version>0.1.0</version>
  <description>Flexible-link 1-RPR, 2-RPR and 3-RPR planar manipulators: Lagrange-multiplier DAE
    simulation (assumed modes), simulator/trajectory/recorder nodes, MCAP analysis.</description>
  <maintainer email="dev@rpr-flex.invalid">rpr_flex_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- optional: served as ROS 2 Simulation Interfaces where installed, else std_srvs -->
  <exec_depend>simulation_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip-only: rosdistro has no rosdep key for these runtime dependencies (bags: mcap,
       mcap-ros2-support; sweeps: pyarrow, dask + distributed). In a ROS workspace install
       them with `pip install -r requirements.txt` (pinned versions), as the README says. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-sympy</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
