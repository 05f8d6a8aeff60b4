"""Seeded model of the base-mounted IMU (rate gyro, accelerometer, attitude output)."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from gimbal_model.base_state import BaseState
from gimbal_model.jit import jitable, kernel
from gimbal_model.vec3 import mat3_mat3, mat3t_vec


@dataclass(frozen=True)
class ImuConfig:
    """IMU error model.

    Attributes
    ----------
    rate_hz : float
        Sample rate (Hz).
    gyro_noise_density_rad_s_sqrt_hz : float
        Gyro white-noise density (rad/s/sqrt(Hz)); per-sample std = density * sqrt(rate_hz).
    gyro_bias_rad_s : tuple (3,)
        Constant gyro bias in the base frame (rad/s).
    gyro_bias_random_walk_rad_s2_sqrt_hz : float
        Bias random-walk density (rad/s^2/sqrt(Hz)).
    accel_noise_density_m_s2_sqrt_hz : float
        Accelerometer white-noise density (m/s^2/sqrt(Hz)).
    orientation_noise_rad : float
        Std of the small-angle error of the attitude output (rad, per axis, white): the output is
        truth plus noise, standing in for the IMU's own attitude filter.
    latency_s : float
        Delay between a sample's time of validity and its output (s), >= 0.
    seed : int
        Random seed.
    """

    rate_hz: float = 1000.0
    gyro_noise_density_rad_s_sqrt_hz: float = 1e-4
    gyro_bias_rad_s: tuple = (0.0, 0.0, 0.0)
    gyro_bias_random_walk_rad_s2_sqrt_hz: float = 0.0
    accel_noise_density_m_s2_sqrt_hz: float = 1e-3
    orientation_noise_rad: float = 1e-5
    latency_s: float = 0.0
    seed: int = 7

    def __post_init__(self):
        if not self.rate_hz > 0:
            raise ValueError('imu.rate_hz must be > 0')
        for name in ('gyro_noise_density_rad_s_sqrt_hz', 'gyro_bias_random_walk_rad_s2_sqrt_hz',
                     'accel_noise_density_m_s2_sqrt_hz', 'orientation_noise_rad', 'latency_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f'imu.{name} must be finite and >= 0, got {v}')
        if len(self.gyro_bias_rad_s) != 3 or not all(map(math.isfinite, self.gyro_bias_rad_s)):
            raise ValueError('imu.gyro_bias_rad_s needs 3 finite values')

    @property
    def gyro_sigma_rad_s(self) -> float:
        return self.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def accel_sigma_m_s2(self) -> float:
        return self.accel_noise_density_m_s2_sqrt_hz * math.sqrt(self.rate_hz)


@dataclass
class ImuSample:
    """One IMU output: validity time, attitude R_WB, body rate (rad/s), specific force (m/s^2)."""

    t_s: float
    rotation_world_from_base: np.ndarray
    angular_velocity_rad_s: np.ndarray
    specific_force_m_s2: np.ndarray


@jitable
def small_rotation(v) -> np.ndarray:
    """Rotation matrix of the rotation vector ``v`` (Rodrigues):
    ``I + sin(a) K + (1 - cos(a)) K^2``, ``a = |v|``, ``K`` the cross matrix of ``v / a``."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    out = np.eye(3)
    if angle < 1e-12:
        return out
    kx, ky, kz = v[0] / angle, v[1] / angle, v[2] / angle
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    sa, ca = math.sin(angle), 1.0 - math.cos(angle)
    for i in range(3):
        for j in range(3):
            k2 = k[i, 0] * k[0, j] + k[i, 1] * k[1, j] + k[i, 2] * k[2, j]
            out[i, j] += sa * k[i, j] + ca * k2
    return out


@jitable
def specific_force_kernel(rotation_world_from_base, accel_world, gravity_m_s2: float):
    """``R_WB^T (a_W - g_W)`` with ``g_W = [0, 0, -g]`` (m/s^2, base frame)."""
    return mat3t_vec(rotation_world_from_base,
                     np.array([accel_world[0], accel_world[1], accel_world[2] + gravity_m_s2]))


#: Order of the 12 standard-normal draws per sample in :func:`imu_measure_kernel`.
DRAWS_PER_SAMPLE = 12


@jitable
def imu_measure_kernel(rotation_world_from_base, omega_b, accel_world, gyro_bias, bias_walk,
                       z, walk_sigma, gyro_sigma, accel_sigma, orientation_sigma,
                       gravity_m_s2) -> tuple:
    """One noisy IMU sample from base truth and 12 standard-normal draws ``z``.

    ``z[0:3]`` steps the bias random walk (``bias_walk += walk_sigma z``, in place), ``z[3:6]``
    the gyro white noise, ``z[6:9]`` the accelerometer noise, ``z[9:12]`` the attitude error:

        gyro  = omega_B + b + b_walk + sigma_g n,     accel = R^T (a_W - g_W) + sigma_a n,
        R_hat = R_WB Exp(sigma_o n).

    Returns ``(R_hat, gyro (rad/s), accel (m/s^2))``, base frame.
    """
    for i in range(3):
        bias_walk[i] += walk_sigma * z[i]
    gyro = np.empty(3)
    for i in range(3):
        gyro[i] = omega_b[i] + gyro_bias[i] + bias_walk[i] + gyro_sigma * z[3 + i]
    accel = specific_force_kernel(rotation_world_from_base, accel_world, gravity_m_s2)
    for i in range(3):
        accel[i] += accel_sigma * z[6 + i]
    rot = mat3_mat3(rotation_world_from_base, small_rotation(orientation_sigma * z[9:12]))
    return rot, gyro, accel


def specific_force(base: BaseState, gravity_m_s2: float) -> np.ndarray:
    """Accelerometer truth ``R_WB^T (a_W - g_W)`` in the base frame (m/s^2)."""
    return specific_force_kernel(np.asarray(base.rotation_world_from_base, dtype=float),
                                 np.asarray(base.linear_acceleration_world_m_s2, dtype=float),
                                 gravity_m_s2)


class ImuModel:
    """Turns base truth into measured samples; holds them back by ``latency_s``."""

    def __init__(self, cfg: ImuConfig, gravity_m_s2: float):
        self.cfg = cfg
        self.gravity = gravity_m_s2
        self.rng = np.random.default_rng(cfg.seed)
        self.bias_walk = np.zeros(3)
        self._gyro_bias = np.asarray(cfg.gyro_bias_rad_s, dtype=float)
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
            np.array(base.linear_acceleration_world_m_s2, dtype=float), self._gyro_bias,
            self.bias_walk, self.rng.standard_normal(DRAWS_PER_SAMPLE), *self.sigmas,
            self.gravity)
        sample = ImuSample(t, rot, gyro, accel)
        self.queue.append(sample)
        return sample

    @property
    def kernel_args(self) -> tuple:
        """Arguments of :func:`imu_measure_kernel` after the draws: ``(gyro bias, bias walk
        state, walk, gyro, accel, attitude sigmas, gravity)``; the walk state is updated in
        place by the kernel."""
        return (self._gyro_bias, self.bias_walk, *self.sigmas, float(self.gravity))

    @property
    def sigmas(self) -> tuple:
        """``(walk per sample, gyro, accel, attitude)`` standard deviations of the kernel."""
        cfg = self.cfg
        return (cfg.gyro_bias_random_walk_rad_s2_sqrt_hz * math.sqrt(1.0 / cfg.rate_hz),
                cfg.gyro_sigma_rad_s, cfg.accel_sigma_m_s2, cfg.orientation_noise_rad)

    def pop_ready(self, t_now: float) -> list[ImuSample]:
        """Samples whose output time ``t_s + latency_s`` has come by ``t_now``."""
        out = []
        while self.queue and self.queue[0].t_s + self.cfg.latency_s <= t_now + 1e-12:
            out.append(self.queue.popleft())
        return out
