"""Seeded model of the base-mounted IMU: rate gyro, accelerometer, and its attitude output
(the truth plus noise, or an attitude estimator on the measured gyro and accelerometer). Its
settings and grade presets are :mod:`gimbal_sim.imu_config`.

Error model of one sample (base frame; ``M`` the gyro's scale-factor and misalignment matrix):

    gyro  = LP(M omega_B + b_0 + b_walk + b_BI + sigma_g n)
    accel = LP(R_WB^T (a_W - g_W) + b_a + sigma_a n)

with ``b_0`` the constant plus turn-on bias, ``b_walk`` the bias random walk, ``b_BI`` the bias
instability (flicker bias approximated by five first-order Gauss-Markov processes with
correlation times a decade apart, 1 s .. 10^4 s, scaled so that the Allan deviation of the
bias alone averages ``gyro_bias_instability`` over 10-1000 s: the IEEE Std 952 reading of
"bias instability" as the floor of the Allan curve), and ``LP`` the sensor's first-order
bandwidth. The Allan deviation at 1 s is the angle random walk ``N`` (rad/s/sqrt(Hz) =
rad/sqrt(s)): ``sigma_A(tau) = N / sqrt(tau)`` (``tests/test_imu_grades.py`` checks both from a
long record).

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

``estimator: gnss_ins`` replaces that filter by a loosely coupled GNSS/INS
(:mod:`gimbal_model.gnss_ins`: strapdown attitude and velocity, an error-state Kalman filter
with both sensors' biases, GNSS velocity and the heading aid at ``gnss_rate_hz``), the
navigation solution of an aircraft's GNSS-aided INS; it finds the accelerometer bias that the
complementary filter takes for a tilt, once the vehicle turns. GNSS velocity is the flight
path's (:mod:`gimbal_sim.flight_path`; the antenna does not see the gimbal's vibration) plus
white noise ``gnss_velocity_noise_m_s``.

History (``ground_alignment_s``, ``calibration_s``, ``in_flight_s``;
:meth:`ImuModel.run_history`): by default the filter starts at t = 0 as after a level
alignment at rest. A vehicle that has been flying has an estimate that has converged: with
``in_flight_s > 0`` the filter runs on the flight path and base motion over ``[-in_flight_s,
0)`` first (its own noise stream, ``seed + 3``); with ``calibration_s > 0`` (an orbit
only) before that a calibration manoeuvre: the orbit the other way round through the
in-flight history's first point
(:meth:`gimbal_sim.flight_path.FlightPathConfig.reversed_orbit_at`, a figure-eight) while
climbing and descending by ``calibration_heave_m`` every ``calibration_heave_period_s``; and
with ``ground_alignment_s > 0`` before all that on a static, level base at the flight's first
heading (the ground alignment, with zero-velocity updates, that finds the gyro biases). From
one leg to the next the filter's error is carried in the base frame (``R_hat <- R_next
R_prev^T R_hat``, the velocity error kept).
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gimbal_model.attitude_filter import (complementary_filter_step, level_alignment,
                                          small_rotation)
from gimbal_model.base_state import BaseState
from gimbal_model.gnss_ins import (BA, BG, DV, INS_MEAN, INS_STATES, MS, PHI, ins_correct,
                                   ins_mechanize, ins_propagate_covariance)
from gimbal_model.jit import fixed_type_kernel, jitable, kernel
from gimbal_model.vec3 import mat3_mat3, mat3_vec_tuple, mat3t_vec

from .base_motion import BaseMotion, BaseMotionConfig, base_state_kernel
from .flight_path import FlightPathConfig, flight_path_kernel
from .imu_config import BIAS_INSTABILITY_TIMES_S, DRAWS_PER_SAMPLE, ImuConfig, ImuConfigError


@dataclass
class ImuSample:
    """One IMU output: validity time, attitude R_WB, body rate (rad/s), specific force (m/s^2)."""

    t_s: float
    rotation_world_from_base: np.ndarray
    angular_velocity_rad_s: np.ndarray
    specific_force_m_s2: np.ndarray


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
    ins: bool                    # the GNSS/INS (est_rot, est_bias: its R_hat and gyro bias)
    ins_vel: np.ndarray          # (3,) state: velocity (m/s, world)
    ins_accel_bias: np.ndarray   # (3,) state: accelerometer bias estimate (m/s^2)
    ins_scale: np.ndarray        # (3, 3) state: gyro scale-factor and misalignment estimate
    ins_cov: np.ndarray          # (21, 21) state: error covariance
    ins_cov0: np.ndarray         # (21,) its initial diagonal
    ins_mean: np.ndarray         # (16,) state: sums since the last covariance propagation
    ins_psd: np.ndarray          # (5,) noise densities squared of the filter's model
    ins_count: np.ndarray        # (1,) state: samples since the last aiding epoch
    gnss_every: int              # samples per aiding epoch
    gnss_sigma: float            # GNSS velocity noise (m/s)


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


#: Samples between two covariance propagations of the GNSS/INS (at most; every aiding epoch
#: ends one).
INS_COVARIANCE_EVERY = 10


@jitable
def ins_filter_step(args, gyro, accel, heading_rad: float, velocity_world, z,
                    align_accel) -> np.ndarray:
    """One sample of the GNSS/INS (:mod:`gimbal_model.gnss_ins`) on the measured ``gyro`` and
    ``accel``: mechanization, the covariance every :data:`INS_COVARIANCE_EVERY` samples, and
    every ``gnss_every`` samples an aiding epoch with the GNSS velocity (``velocity_world``
    plus ``gnss_sigma z[28:31]``) and the heading aid. Returns ``R_hat`` (a copy).

    The first call starts as :func:`attitude_filter_step` does (a level alignment on
    ``align_accel``), velocity from the GNSS, the bias estimates zero and the covariance
    ``diag(ins_cov0)``.
    """
    r, vel, bias_a, mean = args.est_rot, args.ins_vel, args.ins_accel_bias, args.ins_mean
    if args.est_init[0] == 0.0:
        r[:, :] = level_alignment(align_accel, heading_rad)
        args.est_init[0] = 1.0
        vel[:] = velocity_world
        args.ins_cov[:, :] = np.diag(args.ins_cov0)
        return r.copy()
    ins_mechanize(r, vel, args.est_bias, bias_a, args.ins_scale, gyro, accel, args.gravity,
                  args.dt, mean)
    args.ins_count[0] += 1.0
    epoch = args.ins_count[0] >= args.gnss_every
    if epoch or mean[INS_MEAN - 1] >= INS_COVARIANCE_EVERY:
        ins_propagate_covariance(args.ins_cov, mean, args.ins_psd, args.dt)
    if epoch:
        args.ins_count[0] = 0.0
        v = np.empty(3)
        for i in range(3):
            v[i] = velocity_world[i] + args.gnss_sigma * z[28 + i]
        ins_correct(r, vel, args.est_bias, bias_a, args.ins_scale, args.ins_cov, v,
                    args.gnss_sigma, heading_rad, max(args.heading_sigma, 1e-6))
    return r.copy()


@jitable
def imu_measure_kernel(rotation_world_from_base, omega_b, accel_world, velocity_world, z,
                       args) -> tuple:
    """One IMU sample from base truth and the standard-normal draws ``z``
    (:data:`DRAWS_PER_SAMPLE`, :data:`DRAWS_EXTENDED` or :data:`DRAWS_INS` of them), the error
    model of the module docstring; the state arrays of ``args`` are advanced in place.
    ``velocity_world`` (m/s) is the vehicle's, what GNSS measures (read by the GNSS/INS only).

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
        align = accel   # read by the filter's first call only: the alignment's specific force
        if args.est_init[0] == 0.0:
            align = specific_force_kernel(r, np.zeros(3), args.gravity)
            for i in range(3):
                align[i] += args.accel_bias[i]
        if args.ins:
            rot = ins_filter_step(args, gyro, accel, heading, velocity_world, z, align)
            return rot, gyro, accel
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


@jitable
def imu_history_kernel(t0: float, dt: float, ground: bool, rot_ground, motion_args, z,
                       args) -> None:
    """Samples ``t0 + k dt`` for ``k < len(z)`` through :func:`imu_measure_kernel` (the filter
    state of ``args`` advanced, the outputs dropped): on the static base ``rot_ground`` at rest
    (``ground``) or on the base motion and flight path of ``motion_args``
    (:class:`gimbal_sim.base_motion.BaseMotionArgs`)."""
    zero = np.zeros(3)
    for k in range(z.shape[0]):
        t = t0 + k * dt
        if ground:
            imu_measure_kernel(rot_ground, zero, zero, zero, z[k], args)
        else:
            rot, omega, _, acc = base_state_kernel(t, motion_args)
            _, vel, _ = flight_path_kernel(t, motion_args.path)
            imu_measure_kernel(rot, omega, np.array(acc), np.array(vel), z[k], args)


def ins_model(cfg: ImuConfig, gravity_m_s2: float) -> tuple:
    """``(initial covariance diagonal (21,), noise densities squared (5,))`` of the GNSS/INS
    for the grade ``cfg``: the filter's own model of its sensors (tuning, from the datasheet
    figures). Initial errors: velocity the GNSS noise; tilt the accelerometer bias's ``b_a / g``
    plus 1 mrad, heading the heading aid's noise plus 1 mrad; the biases, the scale factor
    (``dS`` diagonal) and the misalignment (off-diagonal) their datasheet figures (0: the
    states stay at zero). Noise: the gyro's and the accelerometer's white-noise densities; the
    accelerometer bias may walk by its own size in an hour, the gyro bias by its bias
    instability over 100 s (plus its random walk); the scale factor and misalignment are
    constant."""
    tilt = cfg.accel_bias_m_s2 / gravity_m_s2 + 1e-3
    bias_g = max(cfg.gyro_turn_on_bias_rad_s, float(np.linalg.norm(cfg.gyro_bias_rad_s)),
                 cfg.gyro_bias_instability_rad_s, 1e-6)
    cov0 = np.empty(INS_STATES)
    cov0[DV:DV + 3] = cfg.gnss_velocity_noise_m_s ** 2
    cov0[PHI:PHI + 3] = (tilt ** 2, tilt ** 2, (cfg.heading_noise_rad + 1e-3) ** 2)
    cov0[BA:BA + 3] = max(cfg.accel_bias_m_s2, 1e-4) ** 2
    cov0[BG:BG + 3] = bias_g ** 2
    scale = np.full((3, 3), cfg.gyro_misalignment_rad ** 2)
    np.fill_diagonal(scale, cfg.gyro_scale_factor_error ** 2)
    cov0[MS:MS + 9] = scale.ravel()
    psd = np.array([max(cfg.accel_noise_density_m_s2_sqrt_hz, 1e-6) ** 2,
                    max(cfg.gyro_noise_density_rad_s_sqrt_hz, 1e-7) ** 2,
                    max(cfg.accel_bias_m_s2, 1e-4) ** 2 / 3600.0,
                    cfg.gyro_bias_random_walk_rad_s2_sqrt_hz ** 2
                    + cfg.gyro_bias_instability_rad_s ** 2 * 2.0 / 100.0 + 1e-18, 0.0])
    return cov0, psd


class ImuModel:
    """Turns base truth into measured samples (:func:`imu_measure_kernel`); holds them back by
    ``latency_s``.

    Parameters
    ----------
    cfg : ImuConfig
        Settings.
    gravity_m_s2 : float
        Gravity (m/s^2).
    motion : BaseMotion, optional
        The base motion and flight path (its ``path``: the GNSS velocity; its motion before
        t = 0: the ``in_flight_s`` history); ``None`` for a static base at the origin.
    """

    def __init__(self, cfg: ImuConfig, gravity_m_s2: float, motion: BaseMotion | None = None):
        self.cfg = cfg
        self.gravity = gravity_m_s2
        self.motion = motion
        self.rng = np.random.default_rng(cfg.seed)
        draws = np.random.default_rng(cfg.seed + 1).standard_normal(15)  # per-run draws
        self.bias_walk = np.zeros(3)
        self.gyro_bias = (np.asarray(cfg.gyro_bias_rad_s, dtype=float)
                          + cfg.gyro_turn_on_bias_rad_s * draws[0:3])
        gyro_matrix = np.eye(3) + np.diag(cfg.gyro_scale_factor_error * draws[3:6])
        off = cfg.gyro_misalignment_rad * draws[6:12]
        gyro_matrix[[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]] += off
        dt = 1.0 / cfg.rate_hz
        ins_cov0, ins_psd = ins_model(cfg, gravity_m_s2)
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
            if cfg.acceleration_aiding_hz else 0.0, np.zeros(4),
            cfg.ins, np.zeros(3), np.zeros(3), np.zeros((3, 3)),
            np.zeros((INS_STATES, INS_STATES)), ins_cov0, np.zeros(INS_MEAN), ins_psd,
            np.zeros(1),
            int(round(cfg.rate_hz / cfg.gnss_rate_hz)) if cfg.ins else 1,
            float(cfg.gnss_velocity_noise_m_s))
        self._path = (motion.kernel_args.path if motion is not None
                      else FlightPathConfig().as_array())
        self._path_kernel = kernel(flight_path_kernel)
        self._velocity = np.zeros(3)
        # measure() converts every argument: one signature, called at its entry point
        self._kernel = fixed_type_kernel(imu_measure_kernel, np.eye(3), np.zeros(3), np.zeros(3),
                                         self._velocity, np.zeros(cfg.draws_per_sample),
                                         self.args)
        self.queue: deque[ImuSample] = deque()
        if cfg.history:
            self.run_history()

    def run_history(self) -> None:
        """The filter's history before t = 0 (module docstring): ``ground_alignment_s`` at rest
        on a level base at the flight's first heading, ``calibration_s`` on the reversed and
        heaving orbit, then ``in_flight_s`` on the base motion and flight path; its own noise
        stream (``seed + 3``), so that the samples from t = 0 draw what they draw without a
        history. Called by the constructor.

        Raises
        ------
        ImuConfigError
            ``calibration_s > 0`` without an orbit to reverse.
        """
        cfg, dt = self.cfg, 1.0 / self.cfg.rate_hz
        motion = self.motion or BaseMotion(BaseMotionConfig(), self.gravity)
        margs = motion.kernel_args
        n_flight = int(round(cfg.in_flight_s * cfg.rate_hz))
        n_cal = int(round(cfg.calibration_s * cfg.rate_hz))
        t_flight = -n_flight * dt
        legs = [(margs, t_flight, n_flight)]
        if n_cal:
            if motion.path.profile != 'orbit':
                raise ImuConfigError('imu.calibration_s needs flight_path.profile orbit, '
                                     f'not {motion.path.profile!r}')
            reverse = dataclasses.replace(
                motion.path.reversed_orbit_at(t_flight),
                heave_amplitude_m=cfg.calibration_heave_m,
                heave_period_s=cfg.calibration_heave_period_s)
            legs.insert(0, (margs._replace(path=reverse.as_array()), t_flight - n_cal * dt,
                            n_cal))
        rng = np.random.default_rng(cfg.seed + 3)
        history = kernel(imu_history_kernel)

        def pose(leg_args, t: float) -> tuple:
            """The true attitude (R_WB) and velocity (m/s, world) of a leg at ``t``."""
            return (np.ascontiguousarray(base_state_kernel(t, leg_args)[0]),
                    np.asarray(flight_path_kernel(t, leg_args.path)[1]))

        rot_first = pose(legs[0][0], legs[0][1])[0]
        heading = math.atan2(rot_first[1, 0], rot_first[0, 0])
        c, s = math.cos(heading), math.sin(heading)
        rot_ground = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        n_ground = int(round(cfg.ground_alignment_s * cfg.rate_hz))
        chunk = 10000

        def run(ground: bool, leg_args, t0: float, n: int) -> None:
            for k0 in range(0, n, chunk):
                z = rng.standard_normal((min(chunk, n - k0), cfg.draws_per_sample))
                history(t0 + k0 * dt, dt, ground, rot_ground, leg_args, z, self.args)

        def carry(prev: tuple, nxt: tuple) -> None:
            """The filter's error from the end of one leg into the start of the next, in the
            base frame; the velocity error kept."""
            turn = nxt[0] @ prev[0].T
            self.args.est_rot[:, :] = turn @ self.args.est_rot
            self.ins_velocity[:] += nxt[1] - prev[1]
            block = np.eye(INS_STATES)
            block[PHI:PHI + 3, PHI:PHI + 3] = turn
            self.args.ins_cov[:, :] = block @ self.args.ins_cov @ block.T

        run(True, margs, legs[0][1] - n_ground * dt, n_ground)
        prev = (rot_ground, np.zeros(3)) if n_ground else None
        for i, (leg_args, t0, n) in enumerate(legs):
            if prev is not None and self.args.est_init[0] != 0.0:
                carry(prev, pose(leg_args, t0))
            run(False, leg_args, t0, n)
            if i + 1 < len(legs):
                prev = pose(leg_args, t0 + n * dt)

    def truth(self, t: float, base: BaseState) -> ImuSample:
        """The error-free sample at ``t`` (s) of the base state ``base``: true attitude, body rate
        (rad/s, base frame) and specific force (m/s^2, base frame).
        """
        return ImuSample(t, np.asarray(base.rotation_world_from_base),
                         np.asarray(base.angular_velocity_base_rad_s, dtype=float),
                         specific_force(base, self.gravity))

    def measure(self, t: float, base: BaseState) -> ImuSample:
        """A noisy sample valid at ``t``, queued for output at ``t + latency_s``."""
        if self.cfg.ins:
            self._velocity[:] = self._path_kernel(float(t), self._path)[1]
        rot, gyro, accel = self._kernel(
            np.array(base.rotation_world_from_base, dtype=float),  # copies: one signature
            np.array(base.angular_velocity_base_rad_s, dtype=float),
            np.array(base.linear_acceleration_world_m_s2, dtype=float), self._velocity,
            self.rng.standard_normal(self.cfg.draws_per_sample), self.args)
        sample = ImuSample(t, rot, gyro, accel)
        self.queue.append(sample)
        return sample

    @property
    def ins_velocity(self) -> np.ndarray:
        """The GNSS/INS's velocity estimate (m/s, world; a view of its state)."""
        return self.args.ins_vel

    @property
    def ins_accel_bias(self) -> np.ndarray:
        """The GNSS/INS's accelerometer bias estimate (m/s^2, base frame; a view)."""
        return self.args.ins_accel_bias

    @property
    def ins_covariance(self) -> np.ndarray:
        """The GNSS/INS's error covariance (21, 21: ``dv, phi, db_a, db_g, dS``; a view)."""
        return self.args.ins_cov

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
