"""The stabilizer node's parameters: one schema (:mod:`gimbal_ros.schema`), ROS-free, and
its mapping onto the outer loop's configs."""
from __future__ import annotations

from gimbal_ros.schema import (FROM_CONFIG, REALTIME_PRIORITY_PARAMETER, Schema,
                               min_subscribers_parameter, monitor_rate_parameter)

import math

from .attitude_source import ATTITUDE_SOURCES, AttitudeSourceConfig
from .outer_loop import OuterLoop, ScanConfig
from .payload_reference import STABILIZATION_ALIASES, STABILIZATION_MODES
from .pointing import AXIS_MODES, LOSS_ACTIONS, PointingConfig
from .stabilization import StabilizerConfig
from .trajectories import PROFILES, SlewLimits

STABILIZER_SCHEMA = Schema('los_stabilizer', {
    'stabilization': ('How LOS targets are held against the base motion: off (taken in the base '
                      'frame), indirect (the paper\'s: joint reference from the base IMU), direct '
                      '(LOS rate loop on the payload gyro /gimbal/payload_imu; the base IMU '
                      'unused), hybrid (direct, with the payload attitude held to the base IMU\'s '
                      'below 1/(2 pi hybrid.time_constant_s)). Switchable live (blended over '
                      'stabilization_transition_s); a payload mode runs indirect while no payload '
                      'sample is fresh', 'indirect',
                      {'choices': STABILIZATION_MODES, 'aliases': STABILIZATION_ALIASES}),
    'stabilization_transition_s': ('A change of stabilization blends the two references over '
                                   'this time (s; smoothstep): no torque jump', FROM_CONFIG,
                                   {'minimum': 1e-3, 'maximum': 10.0,
                                    'field': 'mode_transition_s'}),
    'hybrid.time_constant_s': ('hybrid: time constant of the payload attitude\'s correction '
                               'toward the base IMU attitude through the encoders (s); the '
                               'payload gyro rules above 1/(2 pi tau)', FROM_CONFIG,
                               {'minimum': 1e-3, 'maximum': 1e4,
                                'field': 'hybrid_time_constant_s'}),
    'payload_timeout_s': ('direct/hybrid: a payload gyro sample older than this (s, stamp time) '
                          'ends the payload mode; the loop runs indirect until samples come '
                          'back', FROM_CONFIG, {'minimum': 1e-3, 'maximum': 1.0}),
    'trajectory.profile': ('Slew profile: trapezoid (acceleration-limited) or scurve '
                           '(jerk-limited, Ruckig)', 'trapezoid', {'choices': PROFILES}),
    'trajectory.max_velocity_rad_s': ('Slew velocity limit per axis (rad/s)', FROM_CONFIG,
                                      {'minimum': 1e-3, 'maximum': 10.0}),
    'trajectory.max_acceleration_rad_s2': ('Slew acceleration limit per axis (rad/s^2)',
                                           FROM_CONFIG, {'minimum': 1e-3, 'maximum': 100.0}),
    'trajectory.max_jerk_rad_s3': ('Slew jerk limit per axis for scurve (rad/s^3)', FROM_CONFIG,
                                   {'minimum': 1e-3, 'maximum': 10000.0}),
    'scan.enabled': ('Add a sinusoidal LOS scan around the LOS target (Fig. 19-20)', FROM_CONFIG),
    'scan.amplitude_rad': ('Scan amplitude [az, el] (rad)', FROM_CONFIG),
    'scan.frequency_hz': ('Scan frequency [az, el] (Hz)', FROM_CONFIG),
    'max_rate_rad_s': ('Clip of the joint-rate reference (rad/s)', FROM_CONFIG,
                       {'minimum': 1e-3, 'maximum': 100.0}),
    'max_acceleration_rad_s2': ('Clip of the joint-acceleration reference (rad/s^2)', FROM_CONFIG,
                                {'minimum': 1e-3, 'maximum': 1e4}),
    'singularity_damping': ('Damping of the LOS-rate inverse at the singularity', FROM_CONFIG,
                            {'minimum': 1e-6, 'maximum': 1.0}),
    'singularity_region': ('|sin(elevation)| below which damping acts', FROM_CONFIG,
                           {'minimum': 1e-6, 'maximum': 1.0}),
    'accel_filter_time_constant_s': ('Gyro dirty-derivative time constant for the angular '
                                     'acceleration feedforward (s); delay about this', FROM_CONFIG,
                                     {'minimum': 1e-4, 'maximum': 1.0}),
    'attitude.source': ('Base attitude of the outer loop: imu (the orientation /gimbal/base_imu '
                        'carries) | estimate (its own complementary filter on the raw gyro and '
                        'accelerometer of those messages, no heading aid: an IMU with rates '
                        'only)', FROM_CONFIG, {'choices': ATTITUDE_SOURCES, 'read_only': True}),
    'attitude.kp_rad_s': ('attitude.source estimate: tilt-correction gain k_P (rad/s; the tilt '
                          'follows the accelerometer with time constant 1/k_P)', FROM_CONFIG,
                          {'minimum': 0.0, 'maximum': 100.0, 'read_only': True}),
    'attitude.ki_rad_s2': ('attitude.source estimate: gyro-bias estimation gain k_I (rad/s^2; '
                           '0: no bias estimate)', FROM_CONFIG,
                           {'minimum': 0.0, 'maximum': 10.0, 'read_only': True}),
    'attitude.initial_heading_rad': ('attitude.source estimate: yaw of the first estimate (rad): '
                                     'the frame world LOS targets are taken in',
                                     FROM_CONFIG,
                                     {'minimum': -math.pi, 'maximum': math.pi, 'read_only': True}),
    'pointing.yaw_mode': ('Gimbal manager: yaw lock (earth) or follow (vehicle heading) for '
                          'commands whose frame_id is empty and while holding; a command in '
                          'world locks, in base_link follows. Changing it keeps the current LOS',
                          FROM_CONFIG, {'choices': AXIS_MODES}),
    'pointing.pitch_mode': ('Gimbal manager: pitch lock (elevation above the horizon) or follow '
                            '(the vehicle body; needs yaw follow)', FROM_CONFIG,
                            {'choices': AXIS_MODES}),
    'pointing.max_rate_rad_s': ('Gimbal manager: setpoint rate limit per axis (rad/s); a rate '
                                'command above it is rejected', FROM_CONFIG,
                                {'minimum': 1e-3, 'maximum': 10.0}),
    'pointing.max_acceleration_rad_s2': ('Gimbal manager: setpoint acceleration limit per axis '
                                         '(rad/s^2)',
                                         FROM_CONFIG, {'minimum': 1e-3, 'maximum': 100.0}),
    'pointing.gain_per_s': ('Gimbal manager: goal follower gain near the goal (1/s; far from it '
                            'the square-root law decelerates at the acceleration limit)',
                            FROM_CONFIG, {'minimum': 0.01, 'maximum': 100.0}),
    'pointing.rate_command_timeout_s': ('A /gimbal/rate_command older than this (s, stamp '
                                        'time) decays to zero rate', FROM_CONFIG,
                                        {'minimum': 0.01, 'maximum': 60.0}),
    'pointing.command_loss_timeout_s': ('With no rate, attitude or ROI command for this long (s) '
                                        'the command_loss_action is taken; 0: never',
                                        FROM_CONFIG, {'minimum': 0.0, 'maximum': 3600.0}),
    'pointing.command_loss_action': ('What the gimbal does when commands stop: hold the LOS, '
                                     'or go to the neutral or retract pose', FROM_CONFIG,
                                     {'choices': LOSS_ACTIONS}),
    'pointing.neutral_joint_rad': ('Neutral pose [az, el] (rad, joint angles; within the URDF '
                                   'limits): /gimbal/neutral', FROM_CONFIG),
    'pointing.retract_joint_rad': ('Retract (stowed) pose [az, el] (rad, joint angles; within '
                                   'the URDF limits): /gimbal/retract', FROM_CONFIG),
    'command_timing': ('When a command takes effect: on_arrival (at the IMU sample after it '
                       'arrives; stamps ignored) or at_stamp (at the first IMU sample at or '
                       'after its time: header.stamp of the stamped commands, the stamp_s of a '
                       '3-value target [az, el, stamp_s]; a zero stamp, or one already past, '
                       'acts on arrival; a zero one before the first IMU sample, at that '
                       'sample). at_stamp makes a run step-exact: a command sent '
                       'ahead acts on the same step whenever it is delivered', 'on_arrival',
                       {'choices': ('on_arrival', 'at_stamp')}),
    'command_max_lead_s': ('command_timing at_stamp: a command stamped further ahead of the '
                           'loop\'s time than this (s) is rejected (a clock mix-up, e.g. a '
                           'wall-clock stamp on a sim-time run)', 60.0,
                           {'minimum': 1e-3, 'maximum': 3600.0}),
    'model.params_file': ('YAML overrides of the URDF (joint limits)', '', {'read_only': True}),
    'min_reference_subscribers': min_subscribers_parameter(
        '/gimbal/joint_reference', 'the controller, plus e.g. a bag recorder'),
    **REALTIME_PRIORITY_PARAMETER,
    'monitor_rate_hz': monitor_rate_parameter('/los/error'),
}, configs=(('', StabilizerConfig), ('trajectory.', SlewLimits), ('scan.', ScanConfig),
            ('attitude.', AttitudeSourceConfig), ('pointing.', PointingConfig)))


def make_outer_loop(values, joint_limits_rad, camera_rotation=None) -> OuterLoop:
    """The :class:`OuterLoop` of the flat parameter ``values`` (ValueError with the reason);
    ``joint_limits_rad`` ``((az_lo, az_hi), (el_lo, el_hi))`` and ``camera_rotation`` (the
    camera joint, default the URDF's) from the model."""
    s = STABILIZER_SCHEMA
    s.check(values)
    cfg = s.config(StabilizerConfig, values, elevation_limits_rad=tuple(joint_limits_rad[1]))
    return OuterLoop(cfg, values['trajectory.profile'],
                     s.config(SlewLimits, values, 'trajectory.'),
                     s.config(ScanConfig, values, 'scan.'),
                     s['stabilization'].normalize(values['stabilization']),
                     joint_limits_rad, s.config(AttitudeSourceConfig, values, 'attitude.'),
                     s.config(PointingConfig, values, 'pointing.'), camera_rotation)
