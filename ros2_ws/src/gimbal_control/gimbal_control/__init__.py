"""Inner-loop torque control of the gimbal: ROS-free laws (``laws``) and the ROS 2 node."""
