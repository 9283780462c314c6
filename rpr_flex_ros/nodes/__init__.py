"""Thin rclpy wrappers around the model (docs/architecture.md): the nodes, their parameters,
QoS, message conversion and a one-command launcher. No physics lives here."""
