# Paper Fig. 13-16: LOS held at azimuth 0.3 rad, polar angle 1.2 rad while the base is shaken
# for 12 s (0.05 rad at 1 Hz on roll, pitch, yaw; phases 0, 1, 2 rad; 0.5 s ramps), then released.
gimbal_sim:
  ros__parameters:
    initial_position_rad: [0.3, 1.2]
    duration_s: 15.0
    base_motion.profile: shake
    base_motion.amplitude_rad: [0.05, 0.05, 0.05]
    base_motion.frequency_hz: [1.0, 1.0, 1.0]
    base_motion.phase_rad: [0.0, 1.0, 2.0]
    base_motion.start_s: 1.0
    base_motion.stop_s: 13.0
    base_motion.ramp_s: 0.5
los_stabilizer:
  ros__parameters:
    # Commands act at their stamps (the commander sends each 0.5 s ahead): the step a
    # command acts on does not depend on when DDS delivered it, so runs are step-exact.
    command_timing: at_stamp
scenario_commander:
  ros__parameters:
    lead_s: 0.5
    commands: ["0.05 /los/target 0.3 1.2"]
gimbal_controller:
  ros__parameters:
    # The controller's model is 30 % off in inertia (the standard condition of the tests).
    model.inertia_scale: 1.3
