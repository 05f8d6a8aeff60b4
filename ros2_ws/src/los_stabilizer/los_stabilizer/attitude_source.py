"""Where the outer loop's base attitude ``R_hat`` comes from (ROS-free).

``imu``: the orientation the IMU message carries (the IMU's own estimate: an AHRS, or the
simulator's ``imu.attitude``). ``estimate``: the stabilizer estimates it itself from the raw
gyro and accelerometer of the same messages, with the complementary filter of
:mod:`gimbal_model.attitude_filter` and no heading aid (an IMU that outputs rates only; the
message's orientation is not read, so ``orientation_covariance[0] = -1`` messages are taken):

    R_hat_0 = level_alignment(f_0, psi_0)      (tilt from the first specific force, yaw psi_0)
    R_hat_k = R_hat_k-1 Exp((omega_k - b_hat + k_P(t) w_a) dt_k),  b_hat <- b_hat - k_I(t) w_a dt_k
    k_P(t) = max(k_P, 1 / (t + dt)),  k_I(t) = k_I once k_P(t) = k_P, else 0

with ``t`` the time since the first sample and ``dt_k`` the time between the samples' stamps.
The start-up gain ``1 / (t + dt)`` makes the tilt the running mean of the accelerometer's
direction until the filter's own time constant ``1 / k_P`` is reached: an in-motion coarse
alignment (one sample of a vibrating base is off by the vibration's ``a / g``: 0.5 rad at 0.5 g),
with the bias estimate off until then and the yaw left to the gyro (the correction sets roll
and pitch only: large corrections about tilted axes would turn it). Without a heading aid the yaw
is relative: ``psi_0`` (``initial_heading_rad``) fixes the frame the LOS targets are expressed in,
and the yaw drifts at the gyro's z bias (the outer loop holds the LOS in that drifting frame).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_one_of, require_positive
from gimbal_model.attitude_filter import (complementary_filter_step, level_alignment,
                                          small_rotation)
from gimbal_model.jit import jitable, kernel
from gimbal_model.rotations import euler_zyx_matrix
from gimbal_model.vec3 import mat3_mat3

#: ``attitude.source`` choices.
ATTITUDE_SOURCES = ('imu', 'estimate')


@jitable
def attitude_estimate_kernel(rot, bias, state, gyro, accel, dt: float, kp: float, ki: float,
                             heading0_rad: float) -> None:
    """One sample of ``estimate`` (module docstring), in place on ``rot`` (``R_hat``, 3x3),
    ``bias`` (3, rad/s) and ``state`` (``[aligned (0/1), time since the first sample (s)]``).
    ``gyro`` (rad/s), ``accel`` (specific force, m/s^2) in base frame; ``dt`` (s) since the last
    sample (0 after a restart). The first call aligns."""
    if state[0] == 0.0:
        rot[:, :] = level_alignment(accel, heading0_rad)
        state[0], state[1] = 1.0, 0.0
        return
    state[1] += dt
    gain = 1.0 / (state[1] + dt) if state[1] + dt > 0.0 else kp
    if gain <= kp:
        complementary_filter_step(rot, bias, gyro, accel, math.nan, kp, ki, 0.0, dt)
        return
    # Coarse alignment: the tilt corrections are large, and large rotations about the tilted
    # body axes would turn the yaw (by about tilt^2 / 2: 70 mrad after a 0.5 rad first sample),
    # so the yaw follows the gyro alone and the correction sets roll and pitch only.
    step = np.empty(3)
    for i in range(3):
        step[i] = (gyro[i] - bias[i]) * dt
    propagated = mat3_mat3(rot, small_rotation(step))
    yaw = math.atan2(propagated[1, 0], propagated[0, 0])
    complementary_filter_step(rot, bias, gyro, accel, math.nan, gain, 0.0, 0.0, dt)
    roll = math.atan2(rot[2, 1], rot[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, -rot[2, 0])))
    rot[:, :] = euler_zyx_matrix(roll, pitch, yaw)


class AttitudeSourceError(ValueError):
    """Invalid attitude-source settings, or a sample the source cannot use (says why)."""


@dataclass(frozen=True)
class AttitudeSourceConfig:
    """Settings of :class:`AttitudeSource`.

    Attributes
    ----------
    source : str
        ``imu`` or ``estimate`` (module docstring).
    kp_rad_s : float
        ``estimate``: proportional gain ``k_P`` of the tilt correction (rad/s; the tilt
        follows the accelerometer with the time constant ``1 / k_P``).
    ki_rad_s2 : float
        ``estimate``: integral gain ``k_I`` of the gyro-bias estimate (rad/s^2; 0: none).
    initial_heading_rad : float
        ``estimate``: yaw ``psi_0`` of the first estimate (rad).
    """

    source: str = 'imu'
    kp_rad_s: float = 0.05
    ki_rad_s2: float = 0.001
    initial_heading_rad: float = 0.0

    def __post_init__(self):
        require_one_of('attitude source', self.source, ATTITUDE_SOURCES, AttitudeSourceError)
        require_positive(self, ('kp_rad_s', 'ki_rad_s2'), AttitudeSourceError, allow_zero=True)
        if not math.isfinite(self.initial_heading_rad):
            raise AttitudeSourceError(f'initial_heading_rad must be finite, got '
                                      f'{self.initial_heading_rad}')

    @property
    def estimate(self) -> bool:
        """True when the stabilizer estimates the attitude itself (``source: estimate``)."""
        return self.source == 'estimate'


class AttitudeSource:
    """``R_hat`` per IMU sample from :class:`AttitudeSourceConfig` (one call per sample, in
    stamp order)."""

    def __init__(self, cfg: AttitudeSourceConfig = AttitudeSourceConfig()):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """Forget the estimate: the next sample aligns again."""
        self.rotation = np.eye(3)
        self.bias_rad_s = np.zeros(3)
        # [aligned (0/1), time since the first sample (s)]: the kernel's state, an array so
        # that the compiled loop advances this very one.
        self.state = np.zeros(2)
        self.t_last = None

    def resynchronize(self) -> None:
        """The stream restarted: keep the estimate, take ``dt = 0`` at the next sample."""
        self.t_last = None

    def kernel_args(self) -> tuple:
        """``(estimate, R_hat, b_hat, state, k_P, k_I, psi_0)``: the arguments of
        :func:`attitude_estimate_kernel` for the compiled loop (the state arrays are this
        source's own, updated in place)."""
        c = self.cfg
        return (c.estimate, self.rotation, self.bias_rad_s, self.state, float(c.kp_rad_s),
                float(c.ki_rad_s2), float(c.initial_heading_rad))

    @property
    def aligned(self) -> bool:
        """True once the estimator has aligned (its attitude may be used)."""
        return bool(self.state[0])

    def update(self, t_s: float, rotation_world_from_base, gyro_rad_s,
               specific_force_m_s2) -> np.ndarray:
        """``R_hat`` (rotation world from base) at the sample of stamp ``t_s`` (s).

        ``rotation_world_from_base``: the message's orientation (``imu``; ignored by
        ``estimate``, may be None there); ``gyro_rad_s``, ``specific_force_m_s2``: base frame.

        Raises
        ------
        AttitudeSourceError
            ``imu`` without an orientation; ``estimate`` with a zero specific force at the
            alignment (no gravity to level from).
        """
        if not self.cfg.estimate:
            if rotation_world_from_base is None:
                raise AttitudeSourceError('attitude.source imu needs the message orientation')
            return np.asarray(rotation_world_from_base, dtype=float)
        f = np.asarray(specific_force_m_s2, dtype=float)
        if not self.aligned and not np.linalg.norm(f) > 0.0:
            raise AttitudeSourceError('attitude.source estimate: the first sample has no '
                                      'specific force to level from')
        dt = 0.0 if self.t_last is None else t_s - self.t_last
        c = self.cfg
        kernel(attitude_estimate_kernel)(self.rotation, self.bias_rad_s, self.state,
                                         np.asarray(gyro_rad_s, dtype=float), f, dt, c.kp_rad_s,
                                         c.ki_rad_s2, c.initial_heading_rad)
        self.t_last = t_s
        return self.rotation.copy()
