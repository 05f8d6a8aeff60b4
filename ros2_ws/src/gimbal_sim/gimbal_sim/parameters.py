"""The simulator node's parameters: one schema (:mod:`gimbal_ros.schema`), ROS-free.

The node declares it, the shared set-parameters callback enforces it, and
:func:`simulator_config` maps it onto :class:`gimbal_sim.simulator.SimulatorConfig`.
"""
from __future__ import annotations

from gimbal_ros.schema import (FROM_CONFIG, REALTIME_PRIORITY_PARAMETER, Schema,
                               monitor_rate_parameter)

from .base_motion import PROFILES, BaseMotionConfig
from .encoder import EncoderConfig
from .flight_path import FLIGHT_PATHS, ORBIT_DIRECTIONS, PATH_ATTITUDES, FlightPathConfig
from .imu_config import ATTITUDE_OUTPUTS, ESTIMATORS, IMU_GRADES, ImuConfig
from .payload_imu import PayloadImuConfig
from .joint_world import FRICTION_MODELS, CableConfig, DriveConfig, FrictionConfig
from .simulator import PLANT_BACKENDS, SimulatorConfig

READ_ONLY = {'read_only': True}
SIM_SCHEMA = Schema('gimbal_sim', {
    'mode': ('Timing: realtime (wall-clock steps) or lockstep (/clock, waits for each torque)',
             'realtime', {'read_only': True, 'choices': ('realtime', 'lockstep')}),
    'rate_hz': ('Integration and joint-state rate (Hz)', FROM_CONFIG,
                {'read_only': True, 'minimum': 10.0, 'maximum': 10000.0}),
    'substeps': ('RK4 substeps per step',
                 FROM_CONFIG, {'read_only': True, 'minimum': 1, 'maximum': 100}),
    'plant_backend': ('Truth dynamics: closed_form (Newton-Euler kernels, numba-compiled; equal '
                      'to Pinocchio to 1e-10) or pinocchio (rigid-body library, about 10x the '
                      'CPU per step)', FROM_CONFIG,
                      {'read_only': True, 'choices': PLANT_BACKENDS}),
    'command_timeout_s': ('No torque command for this long (s, sim time) -> zero torque',
                          FROM_CONFIG, {'minimum': 1e-3, 'maximum': 10.0}),
    'lockstep_timeout_s': ('Lockstep: step anyway if no torque answers within this (s, wall)',
                           1.0, {'minimum': 1e-3, 'maximum': 60.0}),
    'lockstep_first_timeout_s': ('Lockstep: the same for the torque of step 0 (s, wall): the '
                                 'first torque needs every path of the loop matched, including '
                                 'the stabilizer-to-controller reference the simulator cannot '
                                 'see (a start-up allowance; it does not recover a first '
                                 'reference that is lost)', 10.0,
                                 {'minimum': 1e-3, 'maximum': 600.0}),
    'start_delay_s': ('Wall time to wait, once /gimbal/joint_states has min_subscribers, before '
                      'the first step (s): lets every peer (recorder, stabilizer) be discovered',
                      0.5, {'minimum': 0.0, 'maximum': 60.0}),
    **REALTIME_PRIORITY_PARAMETER,
    'monitor_rate_hz': monitor_rate_parameter(
        '/sim/base_truth (the truth, for analysis)', read_only=True,
        rule=' (checked here: rate_hz / monitor_rate_hz a whole number)', default=FROM_CONFIG),
    'min_subscribers': ('Subscribers /gimbal/joint_states must have before the first step (the '
                        'controller, plus e.g. a recorder or a test probe that needs state 0)',
                        1, {'read_only': True, 'minimum': 1, 'maximum': 64}),
    'lockstep_window_steps': ('Lockstep: the most steps the simulator may run ahead of a bag '
                              'recorder (its /bag_recorder/progress); bounds every queue on the '
                              'way, so the bag loses nothing', 100,
                              {'read_only': True, 'minimum': 1, 'maximum': 900}),
    'recorder_timeout_s': ('Lockstep: stop waiting for a bag recorder that has taken no joint '
                           'state for this long (s, wall; an error, counted, and the run\'s '
                           'stream counts show the loss) instead of waiting for ever', 10.0,
                           {'minimum': 0.1, 'maximum': 600.0}),
    'realtime_max_invalid_fraction': ('Real time: a run whose late + stale steps exceed this '
                                      'fraction of its steps is flagged invalid '
                                      '(valid_realtime: false, diagnostics ERROR)', 0.001,
                                      {'minimum': 0.0, 'maximum': 1.0}),
    'realtime_stepping': ('Real time: step from a thread of its own (thread: sleeps to each '
                          'deadline) or from a 1 ms steady timer in the node\'s executor '
                          '(executor: no second Python thread; what the composed gimbal_stack '
                          'uses)', 'thread',
                          {'read_only': True, 'choices': ('thread', 'executor')}),
    'min_imu_subscribers': ('Subscribers /gimbal/base_imu must have before the first step (the '
                            'stabilizer, a recorder, the controller when its gravity term comes '
                            'from the IMU): an IMU sample 0 that the stabilizer never '
                            'got left the first reference, and so the first lockstep torque, '
                            'missing on a loaded machine', 0,
                            {'read_only': True, 'minimum': 0, 'maximum': 64}),
    'duration_s': ('Stop stepping after this much sim time (s); 0 = run forever', 0.0,
                   {'read_only': True, 'minimum': 0.0}),
    'exit_when_done': ('Shut the node down once duration_s of sim time is done (scripts)', False,
                       {'read_only': True}),
    'initial_position_rad': ('Initial joint angles [azimuth, elevation] (rad)', FROM_CONFIG,
                             READ_ONLY),
    'initial_velocity_rad_s': ('Initial joint rates [azimuth, elevation] (rad/s)', FROM_CONFIG,
                               READ_ONLY),
    'world': ('Name of the world preset the truth-side parameters come from (set by the world '
              'files, run_stack.sh --world; informational: reported in /diagnostics and by the '
              'analysis)', 'ideal', READ_ONLY),
    'model.params_file': ('YAML overrides of the truth model on the URDF (empty: URDF as is)', '',
                          READ_ONLY),
    'base_motion.profile': ('Base motion: ' + ' | '.join(PROFILES), FROM_CONFIG,
                            {'read_only': True, 'choices': PROFILES}),
    'base_motion.amplitude_rad': ('sinusoid/shake amplitude [roll, pitch, yaw] (rad)',
                                  FROM_CONFIG, READ_ONLY),
    'base_motion.frequency_hz': ('sinusoid/shake frequency [roll, pitch, yaw] (Hz)',
                                 FROM_CONFIG, READ_ONLY),
    'base_motion.phase_rad': ('sinusoid/shake phase [roll, pitch, yaw] (rad)', FROM_CONFIG,
                              READ_ONLY),
    'base_motion.start_s': ('shake: start (s)', FROM_CONFIG, READ_ONLY),
    'base_motion.stop_s': ('shake: stop (s)', FROM_CONFIG, READ_ONLY),
    'base_motion.ramp_s': ('shake: on/off ramp (s)', FROM_CONFIG, READ_ONLY),
    'base_motion.rms_rad': ('random_swing/aircraft: RMS attitude per axis (rad)', FROM_CONFIG,
                            READ_ONLY),
    'base_motion.bandwidth_hz': ('random_swing/aircraft: bandwidth (Hz)', FROM_CONFIG, READ_ONLY),
    'base_motion.bank_rad': ('aircraft: bank angle of the manoeuvre (rad)',
                             FROM_CONFIG, READ_ONLY),
    'base_motion.heading_change_rad': ('aircraft: heading change (rad)', FROM_CONFIG, READ_ONLY),
    'base_motion.seed': ('random_swing/aircraft: seed', FROM_CONFIG, READ_ONLY),
    'base_motion.bag': ('recorded: the rosbag2 folder whose attitude record drives the base '
                        '(resampled with a rotation spline; starts at its first sample)',
                        FROM_CONFIG, READ_ONLY),
    'base_motion.topic': ('recorded: the sensor_msgs/Imu topic of base_motion.bag with the '
                          'attitude (and, where set, the specific force)', FROM_CONFIG,
                          READ_ONLY),
    'base_motion.vibration_rms_m_s2': ('Translational vibration of the gimbal centre, RMS per '
                                       'base axis [x, y, z] (m/s^2), with any profile; acts on '
                                       'the mass imbalance and is measured by the accelerometer',
                                       FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'base_motion.vibration_band_hz': ('Vibration band [low, high] (Hz): sines log-uniform in it',
                                      FROM_CONFIG, {'read_only': True, 'minimum': 1e-3}),
    'base_motion.vibration_seed': ('Vibration seed', FROM_CONFIG, READ_ONLY),
    'flight_path.profile': ('Where the vehicle flies (world ENU): none (at the origin) | '
                            'straight (straight and level) | orbit (a circle about center_m, '
                            'either way: flight_path.direction; its centripetal acceleration '
                            'acts on the base); published as /sim/base_pose', FROM_CONFIG,
                            {'read_only': True, 'choices': FLIGHT_PATHS}),
    'flight_path.speed_m_s': ('Ground speed (m/s)', FROM_CONFIG,
                              {'read_only': True, 'minimum': 0.0, 'maximum': 1000.0}),
    'flight_path.altitude_m': ('Height above the world origin (m)', FROM_CONFIG,
                               {'read_only': True, 'minimum': -1e5, 'maximum': 1e5}),
    'flight_path.radius_m': ('orbit: radius (m)', FROM_CONFIG,
                             {'read_only': True, 'minimum': 1.0, 'maximum': 1e6}),
    'flight_path.center_m': ('orbit: centre [x, y] (m, world)', FROM_CONFIG, READ_ONLY),
    'flight_path.heading_rad': ('straight: course (rad, from east, counter-clockwise); orbit: '
                                'start angle about the centre', FROM_CONFIG,
                                {'read_only': True, 'minimum': -10.0, 'maximum': 10.0}),
    'flight_path.attitude': ('level: the base attitude is the base_motion profile\'s (a '
                             'vehicle holding its heading) | coordinated: an aircraft facing '
                             'along the path, banked into the orbit (the profile rides on it)',
                             FROM_CONFIG, {'read_only': True, 'choices': PATH_ATTITUDES}),
    'flight_path.direction': ('orbit: ccw (counter-clockwise seen from above, a left turn) | '
                              'cw', FROM_CONFIG, {'read_only': True, 'choices': ORBIT_DIRECTIONS}),
    'flight_path.heave_amplitude_m': ('A vertical oscillation of the path, z += A sin(2 pi t / '
                                      'T) (m; the attitude does not pitch with it); 0 = level',
                                      FROM_CONFIG,
                                      {'read_only': True, 'minimum': 0.0, 'maximum': 1000.0}),
    'flight_path.heave_period_s': ('Its period T (s)', FROM_CONFIG,
                                   {'read_only': True, 'minimum': 0.1, 'maximum': 3600.0}),
    'flight_path.pose_rate_hz': ('Rate of /sim/base_pose (Hz; divides rate_hz)', FROM_CONFIG,
                                 {'read_only': True, 'minimum': 1.0, 'maximum': 10000.0}),
    'imu.rate_hz': ('IMU sample rate (Hz); must divide rate_hz', FROM_CONFIG, READ_ONLY),
    'imu.grade': ('IMU grade preset: custom (the imu.* error parameters below) | ideal (their '
                  'defaults) | tactical | industrial | consumer (datasheet-class error models '
                  'with the estimated attitude; they replace the error parameters, not rate, '
                  'latency or seed)', FROM_CONFIG, {'read_only': True, 'choices': IMU_GRADES}),
    'imu.gyro_noise_density': ('Gyro white-noise density (rad/s/sqrt(Hz))', FROM_CONFIG,
                               {'read_only': True, 'minimum': 0.0,
                                'field': 'gyro_noise_density_rad_s_sqrt_hz'}),
    'imu.gyro_bias_rad_s': ('Constant gyro bias [x, y, z] in the base frame (rad/s)',
                            FROM_CONFIG, READ_ONLY),
    'imu.gyro_bias_random_walk': ('Gyro bias random-walk density (rad/s^2/sqrt(Hz))', FROM_CONFIG,
                                  {'read_only': True, 'minimum': 0.0,
                                   'field': 'gyro_bias_random_walk_rad_s2_sqrt_hz'}),
    'imu.gyro_bias_instability': ('Gyro bias instability: floor of the Allan deviation (rad/s)',
                                  FROM_CONFIG, {'read_only': True, 'minimum': 0.0,
                                                'field': 'gyro_bias_instability_rad_s'}),
    'imu.gyro_turn_on_bias': ('Std of the gyro turn-on bias drawn per run, per axis (rad/s)',
                              FROM_CONFIG, {'read_only': True, 'minimum': 0.0,
                                            'field': 'gyro_turn_on_bias_rad_s'}),
    'imu.gyro_scale_factor_error': ('Std of the gyro scale-factor error drawn per run, per axis '
                                    '(fraction)',
                                    FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.gyro_misalignment_rad': ('Std of each gyro cross-axis term drawn per run (rad)',
                                  FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.bandwidth_hz': ('First-order bandwidth of gyro and accelerometer (Hz); 0 = none',
                         FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.accel_noise_density': ('Accelerometer noise density (m/s^2/sqrt(Hz))', FROM_CONFIG,
                                {'read_only': True, 'minimum': 0.0,
                                 'field': 'accel_noise_density_m_s2_sqrt_hz'}),
    'imu.accel_bias': ('Std of the accelerometer bias drawn per run, per axis (m/s^2)',
                       FROM_CONFIG,
                       {'read_only': True, 'minimum': 0.0, 'field': 'accel_bias_m_s2'}),
    'imu.attitude': ('Attitude on /gimbal/base_imu: noisy_truth (truth plus '
                     'imu.orientation_noise_rad) | estimated (complementary filter on the '
                     'measured gyro and accelerometer, heading aid)', FROM_CONFIG,
                     {'read_only': True, 'choices': ATTITUDE_OUTPUTS}),
    'imu.orientation_noise_rad': ('noisy_truth: attitude output error std per axis (rad)',
                                  FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.estimator_kp_rad_s': ('estimated: proportional gain of the attitude filter (1/s)',
                               FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.estimator_ki_rad_s2': ('estimated: integral (gyro bias) gain of the filter (1/s^2)',
                                FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'imu.heading_gain_rad_s': ('estimated: gain of the heading aid (1/s)', FROM_CONFIG,
                               {'read_only': True, 'minimum': 0.0}),
    'imu.heading_noise_rad': ('estimated: white noise of the heading aid (rad)', FROM_CONFIG,
                              {'read_only': True, 'minimum': 0.0}),
    'imu.acceleration_aiding_hz': ('estimated: 0 = an unaided filter (a sustained acceleration, '
                                   'e.g. an orbit, tilts it); > 0 = GNSS-aided, the vehicle\'s '
                                   'kinematic acceleration (the truth through a low-pass of this '
                                   'bandwidth, Hz) removed before the tilt correction',
                                   FROM_CONFIG,
                                   {'read_only': True, 'minimum': 0.0, 'maximum': 100.0}),
    'imu.estimator': ('estimated: complementary (the complementary filter, gains above) | '
                      'gnss_ins (a loosely coupled GNSS/INS: strapdown, error-state Kalman filter '
                      'with gyro and accelerometer biases, GNSS velocity and heading updates)',
                      FROM_CONFIG, {'read_only': True, 'choices': ESTIMATORS}),
    'imu.gnss_rate_hz': ('gnss_ins: rate of the GNSS velocity and heading updates (Hz; divides '
                         'imu.rate_hz)',
                         FROM_CONFIG, {'read_only': True, 'minimum': 0.1, 'maximum': 1000.0}),
    'imu.gnss_velocity_noise_m_s': ('gnss_ins: GNSS velocity white noise per axis (m/s)',
                                    FROM_CONFIG,
                                    {'read_only': True, 'minimum': 1e-4, 'maximum': 10.0}),
    'imu.ground_alignment_s': ('estimated: a static ground alignment this long (s) before the '
                               'in-flight history (finds the gyro biases); 0 = none', FROM_CONFIG,
                               {'read_only': True, 'minimum': 0.0, 'maximum': 3600.0}),
    'imu.calibration_s': ('estimated: a calibration manoeuvre this long (s) between the '
                          'ground alignment and the in-flight history: the orbit the other way '
                          'round (a figure-eight) while climbing and descending; turns both '
                          'ways and a changing specific force separate the gyro misalignment '
                          'from its bias and a tilt from the accelerometer bias; '
                          'flight_path.profile orbit only; 0 = none', FROM_CONFIG,
                          {'read_only': True, 'minimum': 0.0, 'maximum': 3600.0}),
    'imu.calibration_heave_m': ('The calibration manoeuvre\'s climb and descent amplitude (m)',
                                FROM_CONFIG,
                                {'read_only': True, 'minimum': 0.0, 'maximum': 1000.0}),
    'imu.calibration_heave_period_s': ('Its period (s)', FROM_CONFIG,
                                       {'read_only': True, 'minimum': 0.1, 'maximum': 3600.0}),
    'imu.in_flight_s': ('estimated: the filter has run this long (s) on the flight path and '
                        'base motion before t = 0 (a vehicle already flying); 0 = it starts at '
                        't = 0 from a level alignment', FROM_CONFIG,
                        {'read_only': True, 'minimum': 0.0, 'maximum': 3600.0}),
    'imu.latency_s': ('IMU sample latency (s)', FROM_CONFIG, READ_ONLY),
    'imu.seed': ('IMU noise seed', FROM_CONFIG, READ_ONLY),
    'payload_imu.enabled': ('Simulate and publish /gimbal/payload_imu: a rate gyro and '
                            'accelerometer on the camera (frame camera_link), for direct '
                            'stabilization', FROM_CONFIG, READ_ONLY),
    'payload_imu.grade': ('Payload IMU grade preset (datasheet-class, see imu.grade)', FROM_CONFIG,
                          {'read_only': True, 'choices': IMU_GRADES[1:]}),
    'payload_imu.rate_hz': ('Payload IMU sample rate (Hz); must divide rate_hz', FROM_CONFIG,
                            {'read_only': True, 'minimum': 1.0, 'maximum': 10000.0}),
    'payload_imu.seed': ('Payload IMU noise seed', FROM_CONFIG, READ_ONLY),
    'encoder.resolution_bits': ('Joint encoder counts per revolution 2^bits; 0 = ideal (true '
                                'angles and rates in the joint states)', FROM_CONFIG,
                                {'read_only': True, 'minimum': 0, 'maximum': 32}),
    'encoder.velocity_filter_tau_s': ('Low-pass time constant of the rate differenced from the '
                                      'quantized angle (s); 0 = raw difference', FROM_CONFIG,
                                      {'read_only': True, 'minimum': 0.0, 'maximum': 1.0}),
    'friction.model': ('Truth joint friction: nominal (the URDF\'s Coulomb + viscous, what the '
                       'controller assumes) | stribeck (breakaway above Coulomb) | lugre (bristle '
                       'state: presliding, stick-slip; steady state the Stribeck curve)',
                       FROM_CONFIG, {'read_only': True, 'choices': FRICTION_MODELS}),
    'friction.coulomb_nm': ('stribeck/lugre: Coulomb (sliding) level [az, el] (N m)',
                            FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'friction.static_nm': ('stribeck/lugre: breakaway (static) level [az, el] (N m), >= Coulomb',
                           FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'friction.stribeck_velocity_rad_s': ('stribeck/lugre: Stribeck velocity [az, el] (rad/s)',
                                         FROM_CONFIG, {'read_only': True, 'minimum': 1e-6}),
    'friction.viscous_nm_s_rad': ('stribeck/lugre: viscous coefficient [az, el] (N m s/rad)',
                                  FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'friction.bristle_stiffness_nm_rad': ('lugre: bristle stiffness sigma0 [az, el] (N m/rad)',
                                          FROM_CONFIG, {'read_only': True, 'minimum': 1e-3}),
    'friction.bristle_damping_nm_s_rad': ('lugre: bristle damping sigma1 [az, el] (N m s/rad)',
                                          FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'cable.stiffness_nm_rad': ('Cable harness across azimuth: torsional stiffness (N m/rad)',
                               FROM_CONFIG, {'read_only': True, 'minimum': 0.0}),
    'cable.neutral_rad': ('Cable harness: azimuth angle of zero spring torque (rad)', FROM_CONFIG,
                          READ_ONLY),
    'cable.hysteresis_nm': ('Cable harness: hysteresis torque level (N m)', FROM_CONFIG,
                            {'read_only': True, 'minimum': 0.0}),
    'cable.hysteresis_angle_rad': ('Cable harness: travel over which the hysteresis torque '
                                   'builds up (rad)',
                                   FROM_CONFIG, {'read_only': True, 'minimum': 1e-6}),
    'drive.current_loop_time_constant_s': ('Current loop: first-order lag from command to '
                                           'torque (s); 0 = ideal', FROM_CONFIG,
                                           {'read_only': True, 'minimum': 0.0, 'maximum': 1.0}),
    'drive.torque_constant_error': ('Torque-constant error [az, el] (fraction: 0.05 = 5 % more '
                                    'torque than commanded)', FROM_CONFIG,
                                    {'read_only': True, 'minimum': -0.9, 'maximum': 1.0}),
    'drive.ripple_amplitude_nm': ('Cogging/torque ripple amplitude [az, el] (N m)', FROM_CONFIG,
                                  {'read_only': True, 'minimum': 0.0}),
    'drive.ripple_periods_per_rev': ('Cogging/torque ripple periods per motor revolution '
                                     '[az, el] (direct drive: per joint revolution)', FROM_CONFIG,
                                     {'read_only': True, 'minimum': 0.0}),
    'drive.ripple_phase_rad': ('Cogging/torque ripple phase [az, el] (rad)', FROM_CONFIG,
                               READ_ONLY),
    'drive.dac_bits': ('Torque command DAC resolution over [-effort limit, effort limit] (bits); '
                       '0 = ideal', FROM_CONFIG, {'read_only': True, 'minimum': 0, 'maximum': 32}),
    'drive.current_limit_nm': ('Current limit of the amplifier [az, el] (N m of torque); 0 = '
                               'none (the effort limit only)', FROM_CONFIG,
                               {'read_only': True, 'minimum': 0.0}),
}, configs=(('', SimulatorConfig), ('base_motion.', BaseMotionConfig),
            ('flight_path.', FlightPathConfig), ('imu.', ImuConfig),
            ('payload_imu.', PayloadImuConfig), ('encoder.', EncoderConfig),
            ('friction.', FrictionConfig), ('cable.', CableConfig), ('drive.', DriveConfig)))


#: The parameters that may change while the node runs (the rest are read-only).
LIVE_PARAMETERS = tuple(p.name for p in SIM_SCHEMA if not p.read_only)


def simulator_config(values) -> SimulatorConfig:
    """:class:`SimulatorConfig` from the node's flat parameter values (defaults for missing)."""
    s = SIM_SCHEMA
    return s.config(SimulatorConfig, values,
                    base_motion=s.config(BaseMotionConfig, values, 'base_motion.'),
                    flight_path=s.config(FlightPathConfig, values, 'flight_path.'),
                    imu=s.config(ImuConfig, values, 'imu.'),
                    payload_imu=s.config(PayloadImuConfig, values, 'payload_imu.'),
                    encoder=s.config(EncoderConfig, values, 'encoder.'),
                    friction=s.config(FrictionConfig, values, 'friction.'),
                    cable=s.config(CableConfig, values, 'cable.'),
                    drive=s.config(DriveConfig, values, 'drive.'))
