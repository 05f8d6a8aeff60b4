# Paper Fig. 11-12: elevation slew of 1 rad at 0.5 rad/s and 0.8 rad/s^2, static base.
gimbal_sim:
  ros__parameters:
    initial_position_rad: [0.0, 0.5]
    duration_s: 4.0
los_stabilizer:
  ros__parameters:
    # Commands act at their stamps (the commander sends each 0.5 s ahead): the step a
    # command acts on does not depend on when DDS delivered it, so runs are step-exact.
    command_timing: at_stamp
    # A joint-space experiment on a static base: no IMU compensation. With it, the hold before
    # the command follows gyro noise, and the slew starts from that noisy reference state at
    # whichever step the command lands on: identical runs then differed 15x in the idle
    # axis's error (0.03-0.46 mrad).
    stabilization: false
    trajectory.profile: trapezoid
    trajectory.max_velocity_rad_s: 0.5
    trajectory.max_acceleration_rad_s2: 0.8
scenario_commander:
  ros__parameters:
    lead_s: 0.5
    commands: ["0.2 /gimbal/joint_target 0.0 1.5"]
gimbal_controller:
  ros__parameters:
    # The controller's model is 30 % off in inertia (the standard condition of the tests).
    model.inertia_scale: 1.3
