# Gimbal manager (issue #17): an aircraft orbits at 25 m/s, radius 300 m, 150 m up, in a
# coordinated turn (facing along the path, banked 0.21 rad into it), while its base shakes
# (0.03 rad at 1 Hz on roll, pitch, yaw); the LOS tracks a region of interest at the orbit's
# centre, from the vehicle's pose (/sim/base_pose). The joints start pointing at it.
gimbal_sim:
  ros__parameters:
    initial_position_rad: [1.5707963267948966, 1.8251151114240824]
    duration_s: 12.0
    flight_path.profile: orbit
    flight_path.speed_m_s: 25.0
    flight_path.radius_m: 300.0
    flight_path.altitude_m: 150.0
    flight_path.center_m: [0.0, 0.0]
    flight_path.attitude: coordinated
    # A vehicle that flies an orbit has a GNSS-aided attitude: with imu.attitude estimated (the
    # realistic world) an unaided filter would take the turn's 2.1 m/s^2 centripetal
    # acceleration for gravity and drift towards the wrong level. No effect with a noisy-truth
    # attitude (ideal world).
    imu.acceleration_aiding_hz: 5.0
    # With imu.attitude estimated, that attitude is a GNSS/INS's (velocity and heading aiding,
    # gyro and accelerometer biases, gyro scale factor and misalignment), which has been
    # running: a 120 s ground alignment (finds the gyro biases), a 150 s calibration manoeuvre
    # (a turn the other way round, climbing and descending 10 m every 12 s: separates the gyro
    # misalignment from its bias, and a tilt from the accelerometer bias, which a level
    # coordinated turn alone cannot), then 150 s (two turns) on this orbit before t = 0
    # (imu.acceleration_aiding_hz then does not apply).
    imu.estimator: gnss_ins
    imu.ground_alignment_s: 120.0
    imu.calibration_s: 150.0
    imu.calibration_heave_m: 10.0
    imu.calibration_heave_period_s: 12.0
    imu.in_flight_s: 150.0
    base_motion.profile: shake
    base_motion.amplitude_rad: [0.03, 0.03, 0.03]
    base_motion.frequency_hz: [1.0, 1.0, 1.0]
    base_motion.phase_rad: [0.0, 1.0, 2.0]
    base_motion.start_s: 1.0
    base_motion.stop_s: 11.0
    base_motion.ramp_s: 0.5
los_stabilizer:
  ros__parameters:
    # Commands act at their stamps (the commander sends each 0.5 s ahead): the step a
    # command acts on does not depend on when DDS delivered it, so runs are step-exact.
    command_timing: at_stamp
scenario_commander:
  ros__parameters:
    lead_s: 0.5
    commands: ["0.05 /gimbal/roi 0.0 0.0 0.0"]
gimbal_controller:
  ros__parameters:
    model.inertia_scale: 1.3
