"""Controllers for effort actuation (rclpy-free): references through the rigid inverse
kinematics, rigid-model feedforward, the control laws and the offline closed loop."""
