"""Gimbal plant simulator: base motion, IMU model (ROS-free) and the ROS 2 node."""
