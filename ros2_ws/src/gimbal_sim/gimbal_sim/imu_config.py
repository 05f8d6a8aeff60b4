"""The base IMU's settings (ROS-free): :class:`ImuConfig`, the simulator's ``imu.*``
parameters, with the datasheet-class grade presets (:data:`IMU_PRESETS`) and the choices of its
string settings. The error model and the attitude output they set are :mod:`gimbal_sim.imu`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from gimbal_model.checks import require_finite_values, require_one_of, require_positive

#: ``imu.attitude`` choices.
ATTITUDE_OUTPUTS = ('noisy_truth', 'estimated')
#: ``imu.estimator`` choices (``attitude: estimated``).
ESTIMATORS = ('complementary', 'gnss_ins')
#: ``imu.grade`` choices: ``custom`` takes the individual ``imu.*`` error parameters.
IMU_GRADES = ('custom', 'ideal', 'tactical', 'industrial', 'consumer')
#: Correlation times (s) of the Gauss-Markov processes of the bias instability.
BIAS_INSTABILITY_TIMES_S = (1.0, 10.0, 100.0, 1000.0, 10000.0)

DEG = math.pi / 180.0
DEG_PER_SQRT_H = DEG / 60.0          # angle random walk: deg/sqrt(h) in rad/sqrt(s)
DEG_PER_H = DEG / 3600.0             # bias: deg/h in rad/s
MICRO_G = 9.80665e-6                 # m/s^2


class ImuConfigError(ValueError):
    """Invalid IMU settings (the message names the setting)."""


@dataclass(frozen=True)
class ImuConfig:
    """IMU error model and attitude output (the simulator's ``imu.*`` parameters).

    Attributes
    ----------
    rate_hz : float
        Sample rate (Hz).
    grade : str
        One of :data:`IMU_GRADES`; any but ``custom`` replaces the error-model fields below by
        the preset of :data:`IMU_PRESETS` (rate, seed and latency stay).
    gyro_noise_density_rad_s_sqrt_hz : float
        Gyro white noise, the angle random walk ``N`` (rad/s/sqrt(Hz)); per-sample std
        ``N sqrt(rate_hz)``.
    gyro_bias_rad_s : tuple (3,)
        Constant gyro bias in the base frame (rad/s).
    gyro_bias_random_walk_rad_s2_sqrt_hz : float
        Bias random-walk density (rad/s^2/sqrt(Hz)).
    gyro_bias_instability_rad_s : float
        Bias instability: the floor of the Allan deviation of the bias (rad/s).
    gyro_turn_on_bias_rad_s : float
        Std of the turn-on bias drawn once per run, per axis (rad/s; what remains after the
        power-up calibration).
    gyro_scale_factor_error : float
        Std of the per-axis scale-factor error drawn once per run (fraction).
    gyro_misalignment_rad : float
        Std of each of the six cross-axis terms drawn once per run (rad).
    bandwidth_hz : float
        First-order low-pass of gyro and accelerometer (Hz); 0 = none.
    accel_noise_density_m_s2_sqrt_hz : float
        Accelerometer white-noise density (m/s^2/sqrt(Hz)).
    accel_bias_m_s2 : float
        Std of the accelerometer bias drawn once per run, per axis (m/s^2).
    attitude : str
        One of :data:`ATTITUDE_OUTPUTS`.
    orientation_noise_rad : float
        ``noisy_truth``: std of the small-angle error of the attitude output (rad, per axis).
    estimator_kp_rad_s, estimator_ki_rad_s2 : float
        ``estimated``: proportional (1/s) and integral (1/s^2) gains of the filter.
    heading_gain_rad_s : float
        ``estimated``: gain of the heading aid (1/s).
    heading_noise_rad : float
        ``estimated``: white noise of the heading aid (rad).
    estimator : str
        ``estimated``: one of :data:`ESTIMATORS`: the complementary filter, or the GNSS/INS of
        :mod:`gimbal_model.gnss_ins`.
    gnss_rate_hz : float
        ``gnss_ins``: rate of the GNSS velocity and heading updates (Hz; divides ``rate_hz``).
    gnss_velocity_noise_m_s : float
        ``gnss_ins``: white noise of the GNSS velocity, per axis (m/s).
    ground_alignment_s, calibration_s, in_flight_s : float
        ``estimated``: the history before t = 0 (:mod:`gimbal_sim.imu`): a static ground alignment
        of this length (s), a calibration manoeuvre this long (s; an orbit only: the orbit the
        other way round, heaving), then this long on the flight path (s); 0 = none.
    calibration_heave_m, calibration_heave_period_s : float
        The calibration manoeuvre's vertical oscillation (m, s; :mod:`gimbal_sim.flight_path`).
    acceleration_aiding_hz : float
        ``estimated``, ``complementary``: 0 for an unaided filter (it takes every sustained
        acceleration, e.g. an orbit's centripetal one, for gravity and tilts); > 0 for an aided
        one, as a GNSS-aided AHRS removes the vehicle's kinematic acceleration (from GNSS
        velocity) from the specific force before the tilt correction: modelled as the true
        acceleration of the base through a first-order low-pass of this bandwidth (Hz; GNSS
        sees no vibration), with no GNSS error model.
    latency_s : float
        Delay between a sample's time of validity and its output (s), >= 0.
    seed : int
        Random seed (the per-run draws use ``seed + 1``).
    """

    rate_hz: float = 1000.0
    grade: str = 'custom'
    gyro_noise_density_rad_s_sqrt_hz: float = 1e-4
    gyro_bias_rad_s: tuple = (0.0, 0.0, 0.0)
    gyro_bias_random_walk_rad_s2_sqrt_hz: float = 0.0
    gyro_bias_instability_rad_s: float = 0.0
    gyro_turn_on_bias_rad_s: float = 0.0
    gyro_scale_factor_error: float = 0.0
    gyro_misalignment_rad: float = 0.0
    bandwidth_hz: float = 0.0
    accel_noise_density_m_s2_sqrt_hz: float = 1e-3
    accel_bias_m_s2: float = 0.0
    attitude: str = 'noisy_truth'
    orientation_noise_rad: float = 1e-5
    estimator_kp_rad_s: float = 0.05
    estimator_ki_rad_s2: float = 0.001
    heading_gain_rad_s: float = 0.1
    heading_noise_rad: float = 1e-3
    acceleration_aiding_hz: float = 0.0
    estimator: str = 'complementary'
    gnss_rate_hz: float = 10.0
    gnss_velocity_noise_m_s: float = 0.05
    ground_alignment_s: float = 0.0
    calibration_s: float = 0.0
    calibration_heave_m: float = 10.0
    calibration_heave_period_s: float = 12.0
    in_flight_s: float = 0.0
    latency_s: float = 0.0
    seed: int = 7

    def __post_init__(self):
        require_one_of('imu.grade', self.grade, IMU_GRADES, ImuConfigError)
        if self.grade != 'custom':
            for name, value in IMU_PRESETS[self.grade].items():
                object.__setattr__(self, name, value)
        require_positive(self, ('rate_hz',), ImuConfigError, prefix='imu.')
        require_one_of('imu.attitude', self.attitude, ATTITUDE_OUTPUTS, ImuConfigError)
        require_one_of('imu.estimator', self.estimator, ESTIMATORS, ImuConfigError)
        require_positive(self, [f.name for f in fields(self)
                                if isinstance(getattr(self, f.name), float)],
                         ImuConfigError, allow_zero=True, prefix='imu.')
        require_finite_values(self, ('gyro_bias_rad_s',), 3, ImuConfigError,
                              labels='[x, y, z] (rad/s, base frame)', prefix='imu.')
        if self.ins:
            every = self.rate_hz / self.gnss_rate_hz if self.gnss_rate_hz > 0 else 0.0
            if every < 1.0 or abs(every - round(every)) > 1e-9:
                raise ImuConfigError(f'imu.gnss_rate_hz ({self.gnss_rate_hz}) must divide '
                                     f'imu.rate_hz ({self.rate_hz})')
            require_positive(self, ('gnss_velocity_noise_m_s',), ImuConfigError, prefix='imu.')
        if self.bandwidth_hz and self.bandwidth_hz >= 0.5 * self.rate_hz:
            raise ImuConfigError(f'imu.bandwidth_hz ({self.bandwidth_hz}) must be below the '
                                 f'Nyquist rate ({0.5 * self.rate_hz} Hz) or 0')

    @property
    def gyro_sigma_rad_s(self) -> float:
        """Per-sample gyro white-noise std (rad/s): noise density times ``sqrt(rate_hz)``."""
        return self.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def accel_sigma_m_s2(self) -> float:
        """Per-sample accelerometer white-noise std (m/s^2): density times ``sqrt(rate_hz)``."""
        return self.accel_noise_density_m_s2_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def ins(self) -> bool:
        """The attitude is the GNSS/INS's (``estimated`` with ``estimator: gnss_ins``)."""
        return self.attitude == 'estimated' and self.estimator == 'gnss_ins'

    @property
    def history(self) -> bool:
        """The filter runs a history before t = 0 (:meth:`gimbal_sim.imu.ImuModel.run_history`)."""
        return self.attitude == 'estimated' and (self.ground_alignment_s > 0
                                                 or self.calibration_s > 0
                                                 or self.in_flight_s > 0)

    @property
    def extended(self) -> bool:
        """The sample draws more than the 12 normals of the ideal model (bias instability or
        the estimator's heading aid)."""
        return self.gyro_bias_instability_rad_s > 0 or self.attitude == 'estimated'

    @property
    def draws_per_sample(self) -> int:
        """Normal draws one sample takes from the random stream (by the error model in use)."""
        if self.ins:
            return DRAWS_INS
        return DRAWS_EXTENDED if self.extended else DRAWS_PER_SAMPLE


#: IMU grades (datasheet classes, typical values, not one product's): angle random walk, bias
#: instability, turn-on bias after power-up calibration, scale factor, misalignment,
#: bandwidth, accelerometer noise and bias, heading aid. ``tactical``: tactical-grade MEMS
#: IMUs (the class of Honeywell HG4930, Analog Devices ADIS16495: 0.04-0.1 deg/sqrt(h), < 1
#: deg/h) with an INS heading; ``industrial``: industrial MEMS (the class of ADIS16470,
#: Xsens MTi-300: 0.1-0.3 deg/sqrt(h), a few deg/h) with a GNSS heading; ``consumer``: consumer
#: MEMS (the class of InvenSense MPU-6000, Bosch BMI088: 0.5-1 deg/sqrt(h), tens of deg/h)
#: with a magnetometer heading. ``ideal``: the defaults (today's world).
_ESTIMATED = dict(gyro_bias_rad_s=(0.0, 0.0, 0.0), gyro_bias_random_walk_rad_s2_sqrt_hz=0.0,
                  attitude='estimated', orientation_noise_rad=0.0, estimator_kp_rad_s=0.05,
                  estimator_ki_rad_s2=0.001, heading_gain_rad_s=0.1)
#: The grades' error models, one row per field: (tactical, industrial, consumer).
_GRADE_TABLE = {
    'gyro_noise_density_rad_s_sqrt_hz': (0.06 * DEG_PER_SQRT_H, 0.2 * DEG_PER_SQRT_H,
                                         0.7 * DEG_PER_SQRT_H),
    'gyro_bias_instability_rad_s': (0.8 * DEG_PER_H, 3.0 * DEG_PER_H, 20.0 * DEG_PER_H),
    'gyro_turn_on_bias_rad_s': (5.0 * DEG_PER_H, 20.0 * DEG_PER_H, 100.0 * DEG_PER_H),
    'gyro_scale_factor_error': (3e-4, 1e-3, 1e-2),
    'gyro_misalignment_rad': (5e-4, 1.7e-3, 5e-3),
    'bandwidth_hz': (400.0, 200.0, 100.0),
    'accel_noise_density_m_s2_sqrt_hz': (25 * MICRO_G, 100 * MICRO_G, 300 * MICRO_G),
    'accel_bias_m_s2': (1000 * MICRO_G, 5000 * MICRO_G, 40000 * MICRO_G),
    'heading_noise_rad': (1e-3, 3e-3, 2e-2),
}
IMU_PRESETS = {
    'ideal': {f.name: f.default for f in fields(ImuConfig)
              if f.name not in ('rate_hz', 'grade', 'latency_s', 'seed')},
    **{grade: {**_ESTIMATED, **{name: row[i] for name, row in _GRADE_TABLE.items()}}
       for i, grade in enumerate(('tactical', 'industrial', 'consumer'))},
}


#: Standard-normal draws per sample of the ideal model
#: (:func:`gimbal_sim.imu.imu_measure_kernel`): ``z[0:3]`` the bias walk, ``z[3:6]`` gyro
#: noise, ``z[6:9]`` accelerometer noise, ``z[9:12]`` the attitude error.
DRAWS_PER_SAMPLE = 12
#: With bias instability or the estimator: ``z[12]`` the heading aid, ``z[13:28]`` the five
#: Gauss-Markov processes per axis (axis-major).
DRAWS_EXTENDED = 28
#: With the GNSS/INS: ``z[28:31]`` the GNSS velocity noise.
DRAWS_INS = 31
