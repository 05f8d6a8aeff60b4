# Paper Fig. 17-18: slew the LOS to a new target while the base shakes (jerk-limited slew).
gimbal_sim:
  ros__parameters:
    initial_position_rad: [0.3, 1.2]
    duration_s: 10.0
    base_motion.profile: shake
    base_motion.amplitude_rad: [0.05, 0.05, 0.05]
    base_motion.frequency_hz: [1.0, 1.0, 1.0]
    base_motion.phase_rad: [0.0, 1.0, 2.0]
    base_motion.start_s: 0.5
    base_motion.stop_s: 9.5
    base_motion.ramp_s: 0.5
los_stabilizer:
  ros__parameters:
    # Commands act at their stamps (the commander sends each 0.5 s ahead): the step a
    # command acts on does not depend on when DDS delivered it, so runs are step-exact.
    command_timing: at_stamp
    trajectory.profile: scurve
    trajectory.max_velocity_rad_s: 0.5
    trajectory.max_acceleration_rad_s2: 0.8
    trajectory.max_jerk_rad_s3: 4.0
scenario_commander:
  ros__parameters:
    lead_s: 0.5
    commands: ["0.05 /los/target 0.3 1.2", "3.0 /los/target 0.9 0.9"]
gimbal_controller:
  ros__parameters:
    # The controller's model is 30 % off in inertia (the standard condition of the tests).
    model.inertia_scale: 1.3
