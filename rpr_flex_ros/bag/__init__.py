"""MCAP bags of the pipeline: schema texts, writing, reading, check and recovery (MCAP I/O only;
the analysis of what a bag holds is the study package).

Reading needs no rclpy; writing a new bag needs only the installed .msg files
(share/<pkg>/msg/), which any ROS 2 install and the project's venv both have.
"""
