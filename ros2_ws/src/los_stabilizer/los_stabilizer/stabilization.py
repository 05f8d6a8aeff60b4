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

from gimbal_model.checks import all_finite, require_positive
from gimbal_model.jit import jitable, kernel
from gimbal_model.kinematics import (damped_joint_rates, inverse_kinematics_unchecked,
                                     los_acceleration_bias, los_jacobian, los_vector,
                                     require_los_vector)
from gimbal_model.vec3 import cross3, mat3t_vec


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
    hybrid_time_constant_s : float
        ``tau_h`` of the hybrid mode's correction of the payload attitude toward the base
        IMU's (:mod:`los_stabilizer.payload_reference`).
    mode_transition_s : float
        A change of ``stabilization`` blends the old mode's reference into the new one's over
        this time (smoothstep), so that the torque does not jump.
    payload_timeout_s : float
        In ``direct``/``hybrid``, a payload gyro sample older than this ends the payload mode
        (the loop falls back to ``indirect`` until samples come back).
    """

    elevation_limits_rad: tuple = (0.0, 2.9)
    max_rate_rad_s: float = 3.0
    max_acceleration_rad_s2: float = 50.0
    singularity_damping: float = 0.02
    singularity_region: float = 0.1
    accel_filter_time_constant_s: float = 0.01
    hybrid_time_constant_s: float = 1.0
    mode_transition_s: float = 0.2
    payload_timeout_s: float = 0.02

    def __post_init__(self):
        lo, hi = self.elevation_limits_rad
        if not lo < hi:
            raise ValueError('elevation_limits_rad: lower must be < upper')
        require_positive(self, ('max_rate_rad_s', 'max_acceleration_rad_s2', 'singularity_damping',
                                'singularity_region', 'accel_filter_time_constant_s',
                                'hybrid_time_constant_s', 'mode_transition_s',
                                'payload_timeout_s'), ValueError)


@jitable
def dirty_derivative_kernel(omega, dt: float, tau_s: float, omega_f, state) -> np.ndarray:
    """Gyro dirty derivative: the rate of change of the low-passed gyro over the stamps' ``dt``.

    The filter ``omega_f' = (omega - omega_f) / tau`` steps by ``h = min(dt, tau)`` (forward
    Euler, stable for any ``dt``), and the output is ``alpha = (omega - omega_f) / max(dt, tau)``,
    i.e. ``delta omega_f / dt``. For ``dt <= tau`` (every sample present: 1 ms against
    ``tau`` = 10 ms) this is the classic ``(omega - omega_f) / tau``; after a gap longer than
    ``tau`` it is the mean acceleration over the gap instead of a spike of ``delta omega / tau``
    (``tests/test_jitter.py``). ``dt`` comes from message stamps, never arrival times.

    ``omega_f`` (3,) and ``state`` (1,) (1 once initialised) are updated in place; the first call
    (or ``dt <= 0``) initialises the filter and returns zero.
    """
    alpha = np.zeros(3)
    if state[0] == 0.0 or dt <= 0.0:
        omega_f[:] = omega
        state[0] = 1.0
        return alpha
    h = min(dt, tau_s)
    for i in range(3):
        delta = omega[i] - omega_f[i]
        alpha[i] = delta / max(dt, tau_s)
        omega_f[i] += delta * h / tau_s
    return alpha


@jitable
def base_frame_los_kernel(u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b,
                          alpha_b) -> tuple:
    """``(u_B, u_B_dot, u_B_ddot)`` of a world-frame LOS target seen from the moving base.

    ``R = R_WB`` the base attitude, ``w`` and ``alpha`` the base rate and acceleration (base
    frame)::

        u_B = R^T u_W,  u_B_dot = R^T u_W_dot - w x u_B,
        u_B_ddot = R^T u_W_ddot - w x (R^T u_W_dot) - alpha x u_B - w x u_B_dot
    """
    u = mat3t_vec(rotation_world_from_base, u_w)
    v_w = mat3t_vec(rotation_world_from_base, u_w_dot)
    u_dot = v_w - cross3(omega_b, u)
    u_ddot = mat3t_vec(rotation_world_from_base, u_w_ddot) - cross3(omega_b, v_w) - \
        cross3(alpha_b, u) - cross3(omega_b, u_dot)
    return u, u_dot, u_ddot


@jitable
def singularity_damping(elevation_rad: float, damping0: float, region: float) -> float:
    """Variable damping ``lambda_0 sqrt(1 - (|sin el| / region)^2)`` inside the region, else 0."""
    ratio = abs(math.sin(elevation_rad)) / region
    return damping0 * math.sqrt(1.0 - ratio * ratio) if ratio < 1.0 else 0.0


@jitable
def joint_reference_kernel(u, u_dot, u_ddot, previous_azimuth: float, el_lo: float, el_hi: float,
                           max_rate: float, max_acc: float, damping0: float,
                           region: float) -> tuple:
    """``(q_d, qd_d, qdd_d)`` from a base-frame LOS and its derivatives (``u`` finite, non-zero).

    ``q_d = IK(u)`` continuous with ``previous_azimuth``, elevation clamped to ``[el_lo, el_hi]``;
    ``qd_d = J^+ u_dot``, ``qdd_d = J^+ (u_ddot - J_dot qd_d)`` with the damped inverse; a clamped
    elevation gets zero rate and acceleration; rates and accelerations clipped per axis.
    """
    q = inverse_kinematics_unchecked(u[0], u[1], u[2], previous_azimuth, 1e-9)
    clamped = not el_lo <= q[1] <= el_hi
    q[1] = min(max(q[1], el_lo), el_hi)
    damping = singularity_damping(q[1], damping0, region)
    qd = damped_joint_rates(q, u_dot, damping)
    qdd = damped_joint_rates(q, u_ddot - los_acceleration_bias(q, qd), damping)
    if clamped:
        qd[1] = 0.0
        qdd[1] = 0.0
    for i in range(2):
        qd[i] = min(max(qd[i], -max_rate), max_rate)
        qdd[i] = min(max(qdd[i], -max_acc), max_acc)
    return q, qd, qdd


@jitable
def los_reference_kernel(u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b, dt: float,
                         stabilize: bool, tau_s: float, omega_f, filter_state,
                         previous_azimuth: float, el_lo: float, el_hi: float, max_rate: float,
                         max_acc: float, damping0: float, region: float) -> tuple:
    """One outer-loop sample: gyro dirty derivative, the target seen from the base (if
    ``stabilize``), then :func:`joint_reference_kernel`. Returns ``(q_d, qd_d, qdd_d)``."""
    alpha = dirty_derivative_kernel(omega_b, dt, tau_s, omega_f, filter_state)
    return stabilized_reference_kernel(u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b,
                                       alpha, stabilize, previous_azimuth, el_lo, el_hi,
                                       max_rate, max_acc, damping0, region)


@jitable
def stabilized_reference_kernel(u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b,
                                alpha_b, stabilize: bool, previous_azimuth: float, el_lo: float,
                                el_hi: float, max_rate: float, max_acc: float, damping0: float,
                                region: float) -> tuple:
    """:func:`los_reference_kernel` after the dirty derivative: the target seen from the base
    of attitude ``R``, rate ``omega_b`` and acceleration ``alpha_b`` (if ``stabilize``), then
    :func:`joint_reference_kernel`. Returns ``(q_d, qd_d, qdd_d)``."""
    if stabilize:
        u, u_dot, u_ddot = base_frame_los_kernel(u_w, u_w_dot, u_w_ddot,
                                                 rotation_world_from_base, omega_b, alpha_b)
    else:
        u, u_dot, u_ddot = u_w.copy(), u_w_dot.copy(), u_w_ddot.copy()
    return joint_reference_kernel(u, u_dot, u_ddot, previous_azimuth, el_lo, el_hi, max_rate,
                                  max_acc, damping0, region)


class AngularAccelerationEstimator:
    """Dirty derivative of the gyro: ``omega_f' = (omega - omega_f) / tau``, ``alpha = omega_f'``.

    State in arrays for :func:`dirty_derivative_kernel`: ``omega_f`` (rad/s) and ``state``; the
    time constant ``tau`` is the caller's setting (``accel_filter_time_constant_s``), passed per
    update, so that it is stored once.
    """

    def __init__(self):
        self.omega_f = np.zeros(3)
        self.state = np.zeros(1)
        self._kernel = kernel(dirty_derivative_kernel)

    def reset(self) -> None:
        """Forget the filtered rate (the next sample starts the filter again)."""
        self.omega_f[:] = 0.0
        self.state[0] = 0.0

    def update(self, omega, dt: float, tau_s: float) -> np.ndarray:
        """Base angular acceleration (rad/s^2) from the gyro ``omega`` (rad/s) after ``dt``."""
        return self._kernel(np.array(omega, dtype=float), float(dt), float(tau_s),
                            self.omega_f, self.state)


class LosStabilizer:
    """Joint reference that keeps a world-frame LOS target, from IMU samples."""

    def __init__(self, cfg: StabilizerConfig, initial_azimuth_rad: float = 0.0):
        self.cfg = cfg
        self.accel = AngularAccelerationEstimator()
        self.previous_azimuth = initial_azimuth_rad
        self._kernel = kernel(los_reference_kernel)

    def reset(self, azimuth_rad: float = 0.0) -> None:
        """Reset the acceleration filter; the next azimuth takes the branch near
        ``azimuth_rad``."""
        self.accel.reset()
        self.previous_azimuth = azimuth_rad

    def reconfigure(self, cfg: StabilizerConfig) -> None:
        """New settings (validated by the config), keeping the estimator and azimuth state."""
        self.cfg = cfg

    def track_joint_reference(self, omega_b, dt: float, azimuth_rad: float) -> None:
        """While the loop follows joint targets: keep the acceleration estimator running and the
        IK's azimuth continuous with the joint reference ``azimuth_rad``."""
        self.accel.update(omega_b, dt, self.cfg.accel_filter_time_constant_s)
        self.previous_azimuth = float(azimuth_rad)

    def reference(self, u_w, u_w_dot, u_w_ddot, rotation_world_from_base, omega_b, dt: float,
                  stabilize: bool = True):
        """``(q_d, qd_d, qdd_d)`` for the world LOS target and its derivatives.

        With ``stabilize=False`` the base motion is ignored (the target is taken as base-frame).
        Raises ``ValueError`` for a zero or non-finite target or non-finite IMU values.
        """
        f = lambda v: np.array(v, dtype=float)  # noqa: E731  (one argument type per kernel)
        u_w, u_w_dot, u_w_ddot = f(u_w), f(u_w_dot), f(u_w_ddot)
        rotation, omega = f(rotation_world_from_base), f(omega_b)
        require_los_vector(u_w)
        if not all_finite(u_w_dot, u_w_ddot, rotation, omega):
            raise ValueError('LOS target derivatives, attitude and body rate must be finite')
        cfg, est = self.cfg, self.accel
        lo, hi = cfg.elevation_limits_rad
        q, qd, qdd = self._kernel(u_w, u_w_dot, u_w_ddot, rotation, omega, float(dt),
                                  bool(stabilize), float(cfg.accel_filter_time_constant_s),
                                  est.omega_f, est.state,
                                  float(self.previous_azimuth), float(lo), float(hi),
                                  float(cfg.max_rate_rad_s), float(cfg.max_acceleration_rad_s2),
                                  float(cfg.singularity_damping), float(cfg.singularity_region))
        self.previous_azimuth = float(q[0])
        return q, qd, qdd


def world_target_derivatives(angles, rates, accels):
    """``(u_W, u_W_dot, u_W_ddot)`` of a LOS target moving in (azimuth, polar) angle space."""
    u = los_vector(angles)
    jac = los_jacobian(angles)
    return u, jac @ rates, jac @ accels + los_acceleration_bias(angles, rates)
