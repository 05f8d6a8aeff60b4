"""Indirect LOS stabilization (paper section 5, Fig. 5): joint reference from the base IMU.

The target LOS ``u_W`` is fixed (or slewing) in the world frame. With the IMU attitude
``R_hat = R_WB``, body rate ``omega`` (gyro) and an angular-acceleration estimate ``alpha``:

    u_B      = R_hat^T u_W
    u_B_dot  = R_hat^T u_W_dot - omega x u_B
    u_B_ddot = R_hat^T u_W_ddot - omega x (R_hat^T u_W_dot) - alpha x u_B - omega x u_B_dot

and the joint reference is ``q_d = IK(u_B)``, ``qd_d = J^+ u_B_dot``,
``qdd_d = J^+ (u_B_ddot - J_dot qd_d)`` (:mod:`gimbal_model.kinematics`). Near the singularity
(LOS along the azimuth axis) the damped inverse bounds the azimuth rate and IK keeps the previous
azimuth; rates and accelerations are clipped to the configured limits, so nothing is ever NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.kinematics import (inverse_kinematics, joint_rates_from_los_rate,
                                     los_acceleration_bias, los_jacobian, los_vector)
from gimbal_model.vec3 import cross3


@dataclass(frozen=True)
class StabilizerConfig:
    """Outer-loop settings.

    Attributes
    ----------
    elevation_limits_rad : (2,)
        Allowed elevation (polar) angle range (rad).
    max_rate_rad_s, max_acceleration_rad_s2 : float
        Clip of the reference rate and acceleration per axis.
    singularity_damping : float
        Damping ``lambda_0`` of the damped least-squares rate map at the singularity (> 0).
    singularity_region : float
        ``|sin(theta2)|`` below which damping is applied: ``lambda^2 = lambda_0^2 (1 - (s2 /
        region)^2)``, zero outside, so the rate map is exact away from the singularity.
    accel_filter_time_constant_s : float
        Time constant ``tau`` of the gyro dirty derivative ``alpha = (omega - omega_f) / tau``
        (a first-order low-pass of the rate, differentiated): delay about ``tau``.
    """

    elevation_limits_rad: tuple = (0.0, 2.9)
    max_rate_rad_s: float = 3.0
    max_acceleration_rad_s2: float = 50.0
    singularity_damping: float = 0.02
    singularity_region: float = 0.1
    accel_filter_time_constant_s: float = 0.01

    def __post_init__(self):
        lo, hi = self.elevation_limits_rad
        if not lo < hi:
            raise ValueError('elevation_limits_rad: lower must be < upper')
        for name in ('max_rate_rad_s', 'max_acceleration_rad_s2', 'singularity_damping',
                     'singularity_region',
                     'accel_filter_time_constant_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'{name} must be > 0, got {v}')


def spherical_to_los(az_rad: float, polar_rad: float) -> np.ndarray:
    """LOS unit vector for azimuth and polar angle, the joints' spherical convention."""
    return los_vector((az_rad, polar_rad))


class AngularAccelerationEstimator:
    """Dirty derivative of the gyro: ``omega_f' = (omega - omega_f) / tau``, ``alpha = omega_f'``."""

    def __init__(self, tau_s: float):
        self.tau = tau_s
        self.omega_f = None

    def reset(self) -> None:
        self.omega_f = None

    def update(self, omega, dt: float) -> np.ndarray:
        omega = np.asarray(omega, dtype=float)
        if self.omega_f is None or dt <= 0:
            self.omega_f = omega.copy()
            return np.zeros(3)
        alpha = (omega - self.omega_f) / self.tau
        self.omega_f = self.omega_f + alpha * min(dt, self.tau)
        return alpha


class LosStabilizer:
    """Joint reference that keeps a world-frame LOS target, from IMU samples."""

    def __init__(self, cfg: StabilizerConfig, initial_azimuth_rad: float = 0.0):
        self.cfg = cfg
        self.accel = AngularAccelerationEstimator(cfg.accel_filter_time_constant_s)
        self.previous_azimuth = initial_azimuth_rad

    def reset(self, azimuth_rad: float = 0.0) -> None:
        self.accel.reset()
        self.previous_azimuth = azimuth_rad

    def reference(self, u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b, dt: float,
                  stabilize: bool = True):
        """``(q_d, qd_d, qdd_d)`` for the world LOS target and its derivatives.

        With ``stabilize=False`` the base motion is ignored (the target is taken as base-frame).
        """
        alpha = self.accel.update(omega_b, dt)
        if stabilize:
            rt = np.asarray(rotation_world_from_base).T
            w = np.asarray(omega_b, dtype=float)
            u = rt @ u_w
            v_w = rt @ u_w_dot
            u_dot = v_w - cross3(w, u)
            u_ddot = rt @ u_w_ddot - cross3(w, v_w) - cross3(alpha, u) - cross3(w, u_dot)
        else:
            u, u_dot, u_ddot = np.asarray(u_w), np.asarray(u_w_dot), np.asarray(u_w_ddot)
        return self._joint_reference(u, u_dot, u_ddot)

    def damping(self, elevation_rad: float) -> float:
        """Variable damping: ``lambda_0 sqrt(1 - (s2 / region)^2)`` inside the region, else 0."""
        ratio = abs(math.sin(elevation_rad)) / self.cfg.singularity_region
        return self.cfg.singularity_damping * math.sqrt(1.0 - ratio * ratio) if ratio < 1 else 0.0

    def _joint_reference(self, u, u_dot, u_ddot):
        cfg = self.cfg
        q = inverse_kinematics(u, self.previous_azimuth)
        lo, hi = cfg.elevation_limits_rad
        clamped = not lo <= q[1] <= hi
        q[1] = min(max(q[1], lo), hi)
        damping = self.damping(q[1])
        qd = joint_rates_from_los_rate(q, u_dot, damping=damping)
        qdd = joint_rates_from_los_rate(q, u_ddot - los_acceleration_bias(q, qd), damping=damping)
        if clamped:
            qd[1] = qdd[1] = 0.0
        qd = np.clip(qd, -cfg.max_rate_rad_s, cfg.max_rate_rad_s)
        qdd = np.clip(qdd, -cfg.max_acceleration_rad_s2, cfg.max_acceleration_rad_s2)
        self.previous_azimuth = q[0]
        return q, qd, qdd


def world_target_derivatives(angles, rates, accels):
    """``(u_W, u_W_dot, u_W_ddot)`` of a LOS target moving in (azimuth, polar) angle space."""
    u = los_vector(angles)
    jac = los_jacobian(angles)
    return u, jac @ rates, jac @ accels + los_acceleration_bias(angles, rates)
