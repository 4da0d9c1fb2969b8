"""Retargeting of the avatar to a humanoid robot and the safe teleoperation bridge."""
