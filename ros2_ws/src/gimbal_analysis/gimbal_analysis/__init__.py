"""gimbal_analysis package."""
