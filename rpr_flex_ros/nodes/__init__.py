"""Thin rclpy wrappers around the model (DESIGN.md): simulator and trajectory nodes, their
parameters, QoS, message conversion and a one-command launcher. No physics lives here."""
