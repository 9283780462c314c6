# ROS parameters of the study pipeline, one file for both nodes:
#   simulator_node --ros-args --params-file msg_config/pipeline.yaml
#   ros2 launch rpr_flex_ros pipeline.launch.py      (uses this file)
#   python -m rpr_flex_ros.nodes.launcher            (uses this file)
# Only what the pipeline sets differently from the defaults is here: every node parameter's
# default, unit and range is declared once in rpr_flex_ros/nodes/parameters.py, and the
# trajectory and model ones (radius, frequency, orientation, centre, modes) default to the
# manipulator file's values (msg_config/manipulators). README.md "ROS 2 nodes" lists them.
# One /** section: each node takes the parameters it declares, and `-p name:=value` on the
# command line still overrides (a node-name section would win over -p, as everywhere in ROS 2).
/**:
  ros__parameters:
    duration: 0.1              # s of sim time; the paper's window (study.window). 0 = until stopped
