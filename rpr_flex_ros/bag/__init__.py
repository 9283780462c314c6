"""MCAP bags of the pipeline: schema texts, writing, reading, check/recovery, analysis, report.

Reading and analysis need no rclpy; writing a new bag needs only the installed .msg files
(share/<pkg>/msg/), which any ROS 2 install and the project's venv both have.
"""
