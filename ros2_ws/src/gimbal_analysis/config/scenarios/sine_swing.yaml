# Paper Fig. 19-20: sinusoidal LOS reference (scan) while the base swings randomly
# (band-limited, 0.02 rad RMS per axis up to 2 Hz, seeded).
gimbal_sim:
  ros__parameters:
    initial_position_rad: [0.3, 1.2]
    duration_s: 12.0
    base_motion.profile: random_swing
    base_motion.rms_rad: 0.02
    base_motion.bandwidth_hz: 2.0
    base_motion.seed: 3
los_stabilizer:
  ros__parameters:
    # Commands act at their stamps (the commander sends each 0.5 s ahead): the step a
    # command acts on does not depend on when DDS delivered it, so runs are step-exact.
    command_timing: at_stamp
    scan.enabled: true
    scan.amplitude_rad: [0.2, 0.1]
    scan.frequency_hz: [0.2, 0.3]
scenario_commander:
  ros__parameters:
    lead_s: 0.5
    commands: ["0.05 /los/target 0.3 1.2"]
gimbal_controller:
  ros__parameters:
    # The controller's model is 30 % off in inertia (the standard condition of the tests).
    model.inertia_scale: 1.3
