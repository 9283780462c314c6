"""Thin rclpy nodes: simulator, trajectory, recorder, replay."""
