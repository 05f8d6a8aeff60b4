"""Shared ROS 2 adapter helpers for the gimbal nodes (the only place they live)."""
