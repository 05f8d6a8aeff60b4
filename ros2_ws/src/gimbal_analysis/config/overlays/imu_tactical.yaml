# Overlay (run_stack.sh --overlay imu_tactical): a tactical-grade IMU (imu.grade tactical)
# instead of the world's. For pointing at an absolute place (a region of interest) the IMU's
# absolute tilt matters: the industrial grade of the realistic world carries about 7 mrad of it
# (its accelerometer bias, b_a / g, which a level alignment cannot observe); the tactical one
# well under 1 mrad.
gimbal_sim:
  ros__parameters:
    imu.grade: tactical
