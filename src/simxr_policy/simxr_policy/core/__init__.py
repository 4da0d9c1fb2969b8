"""Pure computation: numpy/torch/mujoco, never rclpy."""
