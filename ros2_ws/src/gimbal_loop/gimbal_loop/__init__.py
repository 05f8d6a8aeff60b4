"""The closed loop wired once (plant, controller, outer loop, sensors: ``wiring``) and run
without DDS: the Python and compiled offline loops, the paper experiments, studies and Monte
Carlo (ROS-free)."""
