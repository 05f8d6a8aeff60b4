"""Seeded model of the base-mounted IMU: rate gyro, accelerometer, and its attitude output
(the truth plus noise, or an attitude estimator on the measured gyro and accelerometer).

Error model of one sample (base frame; ``M`` the gyro's scale-factor and misalignment matrix):

    gyro  = LP(M omega_B + b_0 + b_walk + b_BI + sigma_g n)
    accel = LP(R_WB^T (a_W - g_W) + b_a + sigma_a n)

with ``b_0`` the constant plus turn-on bias, ``b_walk`` the bias random walk, ``b_BI`` the bias
instability (flicker bias approximated by five first-order Gauss-Markov processes with
correlation times a decade apart, 1 s .. 10^4 s, scaled so that the Allan deviation of the
bias alone averages ``gyro_bias_instability`` over 10-1000 s: the IEEE Std 952 reading of
"bias instability" as the floor of the Allan curve), and ``LP`` the sensor's first-order
bandwidth. The Allan deviation at 1 s is the angle random walk ``N`` (rad/s/sqrt(Hz) = rad/sqrt(s)):
``sigma_A(tau) = N / sqrt(tau)`` (``tests/test_imu_grades.py`` checks both from a long record).

Attitude output (``attitude``): ``noisy_truth`` (``R_WB Exp(sigma_o n)``, the ideal world) or
``estimated``: started aligned (:func:`attitude_filter_step`), then the explicit complementary
filter of Mahony, Hamel and Pflimlin (:mod:`gimbal_model.attitude_filter`; IEEE TAC 53(5),
2008) on the measured gyro and accelerometer, with a heading aid (an INS or magnetometer
heading, white noise ``heading_noise_rad``) for the yaw that gravity cannot give:

    w_a = v_m x v_hat,  v_hat = R_hat^T e_3,  v_m = f / |f|,  w_h = e_psi v_hat
    R_hat <- R_hat Exp((gyro - b_hat + k_P w_a + k_H w_h) dt),  b_hat <- b_hat - k_I (w_a + w_h) dt

Closed forms it meets (``tests/test_imu_grades.py``): an accelerometer bias ``b_a`` tilts the
static estimate by ``b_a / g``; with ``k_I = 0`` a gyro bias ``b`` leaves a tilt error
``b / k_P`` and a yaw error ``b_z / k_H``; with ``k_I > 0`` the errors go to zero.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from gimbal_model.attitude_filter import (complementary_filter_step, level_alignment,
                                          small_rotation)
from gimbal_model.base_state import BaseState
from gimbal_model.jit import jitable, kernel
from gimbal_model.vec3 import mat3_mat3, mat3_vec_tuple, mat3t_vec

#: ``imu.attitude`` choices.
ATTITUDE_OUTPUTS = ('noisy_truth', 'estimated')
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
    acceleration_aiding_hz : float
        ``estimated``: 0 for an unaided filter (it takes every sustained acceleration, e.g. an
        orbit's centripetal one, for gravity and tilts); > 0 for an aided one, as a GNSS-aided
        AHRS removes the vehicle's kinematic acceleration (from GNSS velocity) from the
        specific force before the tilt correction: modelled as the true acceleration of the
        base through a first-order low-pass of this bandwidth (Hz; GNSS sees no vibration),
        with no GNSS error model.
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
    latency_s: float = 0.0
    seed: int = 7

    def __post_init__(self):
        if self.grade not in IMU_GRADES:
            raise ImuConfigError(f'imu.grade must be one of {IMU_GRADES}, got {self.grade!r}')
        if self.grade != 'custom':
            for name, value in IMU_PRESETS[self.grade].items():
                object.__setattr__(self, name, value)
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ImuConfigError('imu.rate_hz must be > 0')
        if self.attitude not in ATTITUDE_OUTPUTS:
            raise ImuConfigError(f'imu.attitude must be one of {ATTITUDE_OUTPUTS}, got '
                                 f'{self.attitude!r}')
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not (math.isfinite(v) and v >= 0):
                raise ImuConfigError(f'imu.{f.name} must be finite and >= 0, got {v}')
        if len(self.gyro_bias_rad_s) != 3 or not all(map(math.isfinite, self.gyro_bias_rad_s)):
            raise ImuConfigError('imu.gyro_bias_rad_s needs 3 finite values')
        if self.bandwidth_hz and self.bandwidth_hz >= 0.5 * self.rate_hz:
            raise ImuConfigError(f'imu.bandwidth_hz ({self.bandwidth_hz}) must be below the '
                                 f'Nyquist rate ({0.5 * self.rate_hz} Hz) or 0')

    @property
    def gyro_sigma_rad_s(self) -> float:
        return self.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def accel_sigma_m_s2(self) -> float:
        return self.accel_noise_density_m_s2_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def extended(self) -> bool:
        """The sample draws more than the 12 normals of the ideal model (bias instability or
        the estimator's heading aid)."""
        return self.gyro_bias_instability_rad_s > 0 or self.attitude == 'estimated'

    @property
    def draws_per_sample(self) -> int:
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


@dataclass
class ImuSample:
    """One IMU output: validity time, attitude R_WB, body rate (rad/s), specific force (m/s^2)."""

    t_s: float
    rotation_world_from_base: np.ndarray
    angular_velocity_rad_s: np.ndarray
    specific_force_m_s2: np.ndarray


#: Standard-normal draws per sample of the ideal model (:func:`imu_measure_kernel`): ``z[0:3]``
#: the bias walk, ``z[3:6]`` gyro noise, ``z[6:9]`` accelerometer noise, ``z[9:12]`` the
#: attitude error.
DRAWS_PER_SAMPLE = 12
#: With bias instability or the estimator: ``z[12]`` the heading aid, ``z[13:28]`` the five
#: Gauss-Markov processes per axis (axis-major).
DRAWS_EXTENDED = 28


class ImuArgs(NamedTuple):
    """Settings and state arrays of :func:`imu_measure_kernel` (the state updated in place)."""

    gyro_bias: np.ndarray        # (3,) constant + turn-on bias (rad/s)
    bias_walk: np.ndarray        # (3,) state
    walk_sigma: float
    gyro_sigma: float
    accel_sigma: float
    orientation_sigma: float
    gravity: float
    gm_phi: np.ndarray           # (5,) exp(-dt / T_j)
    gm_sigma: np.ndarray         # (5,) innovation std per sample
    gm_state: np.ndarray         # (3, 5) state
    gyro_matrix: np.ndarray      # (3, 3) I + scale factor + misalignment
    accel_bias: np.ndarray       # (3,)
    lp_alpha: float              # 1 - exp(-2 pi f dt); 0 = no filter
    lp_state: np.ndarray         # (7,) gyro, accel, started flag
    estimate: bool
    est_rot: np.ndarray          # (3, 3) state
    est_bias: np.ndarray         # (3,) state
    est_init: np.ndarray         # (1,) 0 until the first sample
    kp: float
    ki: float
    k_heading: float
    heading_sigma: float
    dt: float
    aid_alpha: float             # 1 - exp(-2 pi f_aid dt); 0 = unaided
    aid_state: np.ndarray        # (4,) low-passed kinematic acceleration (world), started flag


@jitable
def specific_force_kernel(rotation_world_from_base, accel_world, gravity_m_s2: float):
    """``R_WB^T (a_W - g_W)`` with ``g_W = [0, 0, -g]`` (m/s^2, base frame)."""
    return mat3t_vec(rotation_world_from_base,
                     np.array([accel_world[0], accel_world[1], accel_world[2] + gravity_m_s2]))


@jitable
def attitude_filter_step(args, gyro, accel, heading_rad: float, align_accel) -> np.ndarray:
    """One step of the complementary filter of the module docstring
    (:func:`gimbal_model.attitude_filter.complementary_filter_step`); returns ``R_hat`` (a
    copy).

    The first call starts aligned, as after a ground alignment at rest
    (:func:`gimbal_model.attitude_filter.level_alignment` on ``align_accel``: gravity plus the
    accelerometer bias, no vibration or noise, so the tilt error is the bias's ``b_a / g``), yaw
    from the heading aid, bias estimate zero.
    """
    r = args.est_rot
    if args.est_init[0] == 0.0:
        r[:, :] = level_alignment(align_accel, heading_rad)
        args.est_init[0] = 1.0
        return r.copy()
    complementary_filter_step(r, args.est_bias, gyro, accel, heading_rad, args.kp, args.ki,
                              args.k_heading, args.dt)
    return r.copy()


@jitable
def imu_measure_kernel(rotation_world_from_base, omega_b, accel_world, z, args) -> tuple:
    """One IMU sample from base truth and the standard-normal draws ``z``
    (:data:`DRAWS_PER_SAMPLE` or :data:`DRAWS_EXTENDED` of them), the error model of the module
    docstring; the state arrays of ``args`` are advanced in place.

    Returns ``(R_hat, gyro (rad/s), accel (m/s^2))``, base frame.
    """
    for i in range(3):
        args.bias_walk[i] += args.walk_sigma * z[i]
    extended = z.shape[0] > DRAWS_PER_SAMPLE
    rate = mat3_vec_tuple(args.gyro_matrix, omega_b[0], omega_b[1], omega_b[2])
    gyro = np.empty(3)
    for i in range(3):
        bi = 0.0
        if extended:
            for j in range(5):
                args.gm_state[i, j] = (args.gm_phi[j] * args.gm_state[i, j]
                                       + args.gm_sigma[j] * z[13 + 5 * i + j])
                bi += args.gm_state[i, j]
        gyro[i] = rate[i] + args.gyro_bias[i] + args.bias_walk[i] + bi + args.gyro_sigma * z[3 + i]
    accel = specific_force_kernel(rotation_world_from_base, accel_world, args.gravity)
    for i in range(3):
        accel[i] += args.accel_bias[i] + args.accel_sigma * z[6 + i]
    if args.lp_alpha > 0.0:
        if args.lp_state[6] == 0.0:   # start settled on the first sample
            args.lp_state[6] = 1.0
            for i in range(3):
                args.lp_state[i], args.lp_state[3 + i] = gyro[i], accel[i]
        for i in range(3):
            args.lp_state[i] += args.lp_alpha * (gyro[i] - args.lp_state[i])
            args.lp_state[3 + i] += args.lp_alpha * (accel[i] - args.lp_state[3 + i])
            gyro[i], accel[i] = args.lp_state[i], args.lp_state[3 + i]
    if args.estimate:
        r = rotation_world_from_base
        heading = math.atan2(r[1, 0], r[0, 0]) + args.heading_sigma * z[12]
        align = specific_force_kernel(r, np.zeros(3), args.gravity)
        for i in range(3):
            align[i] += args.accel_bias[i]
        f_tilt = accel
        if args.aid_alpha > 0.0:  # aided: the kinematic acceleration is not gravity
            s = args.aid_state
            for i in range(3):
                s[i] = accel_world[i] if s[3] == 0.0 else \
                    s[i] + args.aid_alpha * (accel_world[i] - s[i])
            s[3] = 1.0
            kin = mat3t_vec(args.est_rot, s[:3])
            f_tilt = accel - kin
        rot = attitude_filter_step(args, gyro, f_tilt, heading, align)
    else:
        rot = mat3_mat3(rotation_world_from_base, small_rotation(args.orientation_sigma * z[9:12]))
    return rot, gyro, accel


def bias_instability_sigmas(instability_rad_s: float) -> np.ndarray:
    """Stationary std of each Gauss-Markov process of :data:`BIAS_INSTABILITY_TIMES_S` (rad/s),
    equal for all, scaled so that the Allan deviation of their sum averages
    ``instability_rad_s`` over tau = 10-1000 s (closed form of the Gauss-Markov Allan variance,
    ``sigma^2 (T/tau)^2 (2 tau/T - 3 + 4 e^(-tau/T) - e^(-2 tau/T))``)."""
    taus = np.logspace(1, 3, 41)
    var = np.zeros_like(taus)
    for t_c in BIAS_INSTABILITY_TIMES_S:
        x = taus / t_c
        var += (2 * x - 3 + 4 * np.exp(-x) - np.exp(-2 * x)) / x ** 2
    return np.full(len(BIAS_INSTABILITY_TIMES_S), instability_rad_s / np.mean(np.sqrt(var)))


def specific_force(base: BaseState, gravity_m_s2: float) -> np.ndarray:
    """Accelerometer truth ``R_WB^T (a_W - g_W)`` in the base frame (m/s^2)."""
    return specific_force_kernel(np.asarray(base.rotation_world_from_base, dtype=float),
                                 np.asarray(base.linear_acceleration_world_m_s2, dtype=float),
                                 gravity_m_s2)


class ImuModel:
    """Turns base truth into measured samples (:func:`imu_measure_kernel`); holds them back by
    ``latency_s``."""

    def __init__(self, cfg: ImuConfig, gravity_m_s2: float):
        self.cfg = cfg
        self.gravity = gravity_m_s2
        self.rng = np.random.default_rng(cfg.seed)
        draws = np.random.default_rng(cfg.seed + 1).standard_normal(15)  # per-run draws
        self.bias_walk = np.zeros(3)
        self.gyro_bias = (np.asarray(cfg.gyro_bias_rad_s, dtype=float)
                          + cfg.gyro_turn_on_bias_rad_s * draws[0:3])
        gyro_matrix = np.eye(3) + np.diag(cfg.gyro_scale_factor_error * draws[3:6])
        off = cfg.gyro_misalignment_rad * draws[6:12]
        gyro_matrix[[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]] += off
        dt = 1.0 / cfg.rate_hz
        phi = np.exp(-dt / np.asarray(BIAS_INSTABILITY_TIMES_S))
        sig = bias_instability_sigmas(cfg.gyro_bias_instability_rad_s)
        gm_state = np.zeros((3, len(phi)))
        if cfg.gyro_bias_instability_rad_s > 0:   # start stationary
            gm_state[:] = sig * np.random.default_rng(cfg.seed + 2).standard_normal(gm_state.shape)
        self.args = ImuArgs(
            self.gyro_bias, self.bias_walk, *self.sigmas, float(gravity_m_s2), phi,
            sig * np.sqrt(1.0 - phi ** 2), gm_state, gyro_matrix,
            cfg.accel_bias_m_s2 * draws[12:15],
            1.0 - math.exp(-2 * math.pi * cfg.bandwidth_hz * dt) if cfg.bandwidth_hz else 0.0,
            np.zeros(7), cfg.attitude == 'estimated', np.eye(3), np.zeros(3), np.zeros(1),
            float(cfg.estimator_kp_rad_s), float(cfg.estimator_ki_rad_s2),
            float(cfg.heading_gain_rad_s), float(cfg.heading_noise_rad), dt,
            1.0 - math.exp(-2 * math.pi * cfg.acceleration_aiding_hz * dt)
            if cfg.acceleration_aiding_hz else 0.0, np.zeros(4))
        self._kernel = kernel(imu_measure_kernel)
        self.queue: deque[ImuSample] = deque()

    def truth(self, t: float, base: BaseState) -> ImuSample:
        return ImuSample(t, np.asarray(base.rotation_world_from_base),
                         np.asarray(base.angular_velocity_base_rad_s, dtype=float),
                         specific_force(base, self.gravity))

    def measure(self, t: float, base: BaseState) -> ImuSample:
        """A noisy sample valid at ``t``, queued for output at ``t + latency_s``."""
        rot, gyro, accel = self._kernel(
            np.array(base.rotation_world_from_base, dtype=float),  # copies: one signature
            np.array(base.angular_velocity_base_rad_s, dtype=float),
            np.array(base.linear_acceleration_world_m_s2, dtype=float),
            self.rng.standard_normal(self.cfg.draws_per_sample), self.args)
        sample = ImuSample(t, rot, gyro, accel)
        self.queue.append(sample)
        return sample

    @property
    def kernel_args(self) -> ImuArgs:
        """The ``args`` of :func:`imu_measure_kernel` (its state arrays are this model's)."""
        return self.args

    @property
    def sigmas(self) -> tuple:
        """``(walk per sample, gyro, accel, attitude)`` standard deviations of the kernel."""
        cfg = self.cfg
        return (cfg.gyro_bias_random_walk_rad_s2_sqrt_hz * math.sqrt(1.0 / cfg.rate_hz),
                cfg.gyro_sigma_rad_s, cfg.accel_sigma_m_s2, cfg.orientation_noise_rad)

    def orientation_variance_rad2(self) -> tuple:
        """Variance (rad^2) of the attitude output per axis ``(roll, pitch, yaw)``, from the
        settings: ``noisy_truth``: ``sigma_o^2``; ``estimated``: the accelerometer's direction
        noise through the filter's first-order low-pass of bandwidth ``k_P`` (variance
        ``(sigma_a / g)^2 k_P dt / 2``) plus the bias floor through it, ``(B / k_P)^2``, and
        the axis-wise accelerometer bias ``(b_a / g)^2``; yaw likewise with the heading aid."""
        cfg = self.cfg
        if cfg.attitude == 'noisy_truth':
            return (cfg.orientation_noise_rad ** 2,) * 3
        dt, g = 1.0 / cfg.rate_hz, self.gravity
        bias = cfg.gyro_bias_instability_rad_s ** 2 + (cfg.gyro_turn_on_bias_rad_s ** 2
                                                       if cfg.estimator_ki_rad_s2 == 0 else 0.0)
        tilt = ((cfg.accel_sigma_m_s2 / g) ** 2 * cfg.estimator_kp_rad_s * dt / 2
                + bias / cfg.estimator_kp_rad_s ** 2 + (cfg.accel_bias_m_s2 / g) ** 2)
        yaw = (cfg.heading_noise_rad ** 2 * cfg.heading_gain_rad_s * dt / 2
               + bias / max(cfg.heading_gain_rad_s, 1e-9) ** 2)
        return (tilt, tilt, yaw)

    def pop_ready(self, t_now: float) -> list[ImuSample]:
        """Samples whose output time ``t_s + latency_s`` has come by ``t_now``."""
        out = []
        while self.queue and self.queue[0].t_s + self.cfg.latency_s <= t_now + 1e-12:
            out.append(self.queue.popleft())
        return out
