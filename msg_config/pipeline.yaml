# ROS parameters of the study pipeline, one file for both nodes:
#   simulator_node --ros-args --params-file msg_config/pipeline.yaml
#   python -m rpr_flex_ros.nodes.launcher          (uses this file)
# Units SI; every parameter is documented in README.md ("ROS 2 nodes"). One /** section:
# each node takes the parameters it declares, and `-p name:=value` on the command line
# still overrides (a node-name section would win over -p, as everywhere in ROS 2).
/**:
  ros__parameters:
    manipulator: 3rpr          # 1rpr | 2rpr | 3rpr or a manipulator YAML path
    publish_rate: 1000.0       # Hz of sim time; samples and preview points at k / rate
    wait_for_subscribers: 0    # first wait for this many subscribers of /rpr/platform_pose
                               # (simulator) and /rpr/reference_pose (trajectory node)
    # simulator_node
    modes: 0                   # assumed modes per link; 0 = the manipulator file's (3)
    real_time_factor: 1.0      # 1 = paced to the wall clock; 0 = as fast as possible
    duration: 0.1              # s; the paper's window. 0 = until stopped
    reference_source: topic    # topic (/rpr/actuator_command) | internal
    marker_rate: 50.0          # Hz of sim time; 0 = no /rpr/markers
    # trajectory_node
    radius: 0.03               # m, Eq 22
    frequency: 10.0            # Hz, Eq 22
    orientation: 0.7853981633974483   # rad, phi_p = pi/4
    preview_horizon: 0.05      # s of sim time per /rpr/actuator_command
