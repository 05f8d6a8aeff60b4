"""MAVLink gimbal protocol v2 endpoint in front of the stack: the ROS-free protocol
(``protocol``) and the ROS 2 node (``mavlink_node``)."""
