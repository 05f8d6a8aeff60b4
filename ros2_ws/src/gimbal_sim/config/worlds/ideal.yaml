# World "ideal" (run_stack.sh --world ideal; gimbal_loop offline loops: world='ideal'): the world
# of the analytic tests and of the paper's comparison as first reproduced. The truth's friction
# is the URDF's Coulomb + viscous model (the controller's own form, the same numbers), the drive
# and the joints are ideal, the base only rotates, the IMU attitude is the truth plus 10 urad of
# white noise, the encoder is ideal; the payload gyro (direct/hybrid) is the simulator's default,
# tactical grade. Every value here is the simulator's default.
gimbal_sim:
  ros__parameters:
    world: ideal
    friction.model: nominal
    cable.stiffness_nm_rad: 0.0
    cable.hysteresis_nm: 0.0
    drive.current_loop_time_constant_s: 0.0
    drive.dac_bits: 0
    base_motion.vibration_rms_m_s2: [0.0, 0.0, 0.0]
    imu.grade: custom
    imu.attitude: noisy_truth
    encoder.resolution_bits: 0
