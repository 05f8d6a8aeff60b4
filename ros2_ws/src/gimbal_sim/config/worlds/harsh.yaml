# World "harsh": a consumer MEMS IMU (magnetometer heading), 2 g RMS vibration per axis, worn
# bearings (breakaway twice the controller's Coulomb level), a stiffer cable, a slower drive
# with a 10-bit DAC and a 16-bit encoder; an industrial payload gyro (direct/hybrid).
gimbal_sim:
  ros__parameters:
    world: harsh
    friction.model: lugre
    friction.coulomb_nm: [0.07, 0.065]
    friction.static_nm: [0.12, 0.11]
    friction.stribeck_velocity_rad_s: [0.01, 0.01]
    friction.viscous_nm_s_rad: [0.02, 0.018]
    friction.bristle_stiffness_nm_rad: [1500.0, 1500.0]
    friction.bristle_damping_nm_s_rad: [1.5, 1.5]
    cable.stiffness_nm_rad: 0.05
    cable.neutral_rad: 0.0
    cable.hysteresis_nm: 0.01
    cable.hysteresis_angle_rad: 0.02
    drive.current_loop_time_constant_s: 0.002
    drive.torque_constant_error: [0.06, -0.05]
    drive.ripple_amplitude_nm: [0.02, 0.016]
    drive.ripple_periods_per_rev: [24.0, 24.0]
    drive.ripple_phase_rad: [0.0, 0.5]
    drive.dac_bits: 10
    drive.current_limit_nm: [1.3, 1.3]
    base_motion.vibration_rms_m_s2: [19.6, 19.6, 19.6]
    base_motion.vibration_band_hz: [10.0, 200.0]
    imu.grade: consumer
    payload_imu.grade: industrial
    encoder.resolution_bits: 16
    encoder.velocity_filter_tau_s: 0.002
