# World "realistic" (the main job's default): what a mid-size airborne EO gimbal on industrial
# parts sees. The controller's model (the URDF: Coulomb 0.04 N m, viscous 0.01 N m s/rad, 30 %
# inertia error in the scenarios) does not know any of it.
#  - friction: LuGre, sliding levels 25-40 % above the controller's, breakaway (stiction) 0.08 /
#    0.075 N m, Stribeck velocity 0.01 rad/s, bristles 2000 N m/rad;
#  - a cable harness across azimuth: 0.02 N m/rad about 0 rad, 5 mN m hysteresis over 0.02 rad;
#  - a 1 ms current loop, torque constants +3 % / -2 %, 24-pole cogging 10 / 8 mN m, a 12-bit
#    torque DAC, a 1.4 N m current limit under the 1.5 N m the controller assumes;
#  - 0.5 g RMS random vibration per axis, 10-200 Hz, on the gimbal centre;
#  - an industrial MEMS IMU (imu.grade industrial) whose attitude is estimated;
#  - a tactical-grade payload gyro (payload_imu.grade, read when payload_imu.enabled: direct
#    and hybrid stabilization);
#  - an 18-bit joint encoder, rates differenced through a 2 ms low-pass.
gimbal_sim:
  ros__parameters:
    world: realistic
    friction.model: lugre
    friction.coulomb_nm: [0.055, 0.05]
    friction.static_nm: [0.08, 0.075]
    friction.stribeck_velocity_rad_s: [0.01, 0.01]
    friction.viscous_nm_s_rad: [0.014, 0.0135]
    friction.bristle_stiffness_nm_rad: [2000.0, 2000.0]
    friction.bristle_damping_nm_s_rad: [2.0, 2.0]
    cable.stiffness_nm_rad: 0.02
    cable.neutral_rad: 0.0
    cable.hysteresis_nm: 0.005
    cable.hysteresis_angle_rad: 0.02
    drive.current_loop_time_constant_s: 0.001
    drive.torque_constant_error: [0.03, -0.02]
    drive.ripple_amplitude_nm: [0.01, 0.008]
    drive.ripple_periods_per_rev: [24.0, 24.0]
    drive.ripple_phase_rad: [0.0, 0.5]
    drive.dac_bits: 12
    drive.current_limit_nm: [1.4, 1.4]
    base_motion.vibration_rms_m_s2: [4.9, 4.9, 4.9]
    base_motion.vibration_band_hz: [10.0, 200.0]
    imu.grade: industrial
    payload_imu.grade: tactical
    encoder.resolution_bits: 18
    encoder.velocity_filter_tau_s: 0.002
