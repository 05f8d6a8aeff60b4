"""The outer loop without ROS: command handling, slews, scan and stabilization per IMU sample.

Two command spaces (paper section 6):

* joint targets ``[az, el]``: slew the joints there, no base compensation (Fig. 9-12);
* LOS targets ``[az, el]`` in the world frame (same spherical convention as the joints): slew
  the LOS angles there and hold them while the base moves (Fig. 13-18); an optional sinusoidal
  scan is added on top (Fig. 19-20);
* gimbal-manager commands (:mod:`los_stabilizer.pointing`): rates, attitude targets with
  per-axis lock/follow, neutral, retract, region of interest; the manager's world LOS target
  and its derivatives feed the same stabilization.

Per IMU sample: ``base_attitude(t, R_imu, omega, f)`` gives the attitude ``R_hat`` the loop
uses (:mod:`los_stabilizer.attitude_source`: the IMU's, or the loop's own estimate), then
``step(t, R_hat, omega)`` the joint reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.kinematics import inverse_kinematics, los_vector, wrap_to_nearest
from gimbal_model.vec3 import angle_between

from .attitude_source import AttitudeSource, AttitudeSourceConfig
from .pointing import PointingConfig, PointingError, PointingManager
from .stabilization import LosStabilizer, StabilizerConfig, world_target_derivatives
from .trajectories import Slew, SlewLimits, TrajectoryError


class TargetError(ValueError):
    """A rejected target (the message says why)."""


@dataclass(frozen=True)
class ScanConfig:
    """Sinusoidal LOS scan ``A_i sin(2 pi f_i t)`` per axis [az, el] around the LOS target."""

    enabled: bool = False
    amplitude_rad: tuple = (0.0, 0.0)
    frequency_hz: tuple = (0.2, 0.2)

    def __post_init__(self):
        if len(self.amplitude_rad) != 2 or len(self.frequency_hz) != 2:
            raise ValueError('scan.amplitude_rad and scan.frequency_hz need 2 values [az, el]')
        if not all(math.isfinite(v) and v >= 0 for v in (*self.amplitude_rad, *self.frequency_hz)):
            raise ValueError('scan amplitudes and frequencies must be finite and >= 0')

    def offset(self, t: float):
        if not self.enabled:
            return np.zeros(2), np.zeros(2), np.zeros(2)
        a = np.asarray(self.amplitude_rad)
        w = 2 * math.pi * np.asarray(self.frequency_hz)
        return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


class OuterLoop:
    """Joint reference generator for the inner loop (ROS-free)."""

    def __init__(self, stabilizer_cfg: StabilizerConfig, profile: str = 'trapezoid',
                 limits: SlewLimits = SlewLimits(), scan: ScanConfig = ScanConfig(),
                 stabilize: bool = True, joint_limits_rad=((-2 * math.pi, 2 * math.pi),
                                                           (0.0, 2.9)),
                 attitude: AttitudeSourceConfig = AttitudeSourceConfig(),
                 pointing: PointingConfig = PointingConfig()):
        self.stabilizer = LosStabilizer(stabilizer_cfg)
        self.attitude = AttitudeSource(attitude)
        self.profile, self.limits, self.scan, self.stabilize = profile, limits, scan, stabilize
        self.joint_limits = np.asarray(joint_limits_rad, dtype=float)
        self.pointing = PointingManager(pointing, joint_limits_rad)
        self.mode = None            # 'joint' | 'los' | 'pointing'
        self._last_omega = np.zeros(3)
        self.slew = None
        self.last_reference = None
        self.t_last = None          # IMU time of the last step (s)
        self.initialized = False

    def reconfigure(self, other: 'OuterLoop') -> None:
        """Take the settings of ``other`` (a freshly validated loop), keeping this one's state
        (mode, current slew, estimator, azimuth continuity). New slew limits apply to the next
        target."""
        self.profile, self.limits, self.scan = other.profile, other.limits, other.scan
        self.stabilize = other.stabilize
        self.stabilizer.reconfigure(other.stabilizer.cfg)
        self.pointing.reconfigure(other.pointing.cfg)

    # ------------------------------------------------------------------ initialisation
    def initialize(self, t: float, q_rad, rotation_world_from_base) -> None:
        """Hold the LOS where the gimbal points now (first joint state + IMU sample)."""
        q = np.asarray(q_rad, dtype=float)
        self.stabilizer.reset(float(q[0]))
        u_w = np.asarray(rotation_world_from_base) @ los_vector(q)
        angles = inverse_kinematics(u_w, float(q[0]))
        self.mode = 'los'
        self.slew = Slew(self.profile, self.limits, angles)
        self._last_rotation = np.asarray(rotation_world_from_base)
        self.last_reference = (q, np.zeros(2), np.zeros(2))
        self.initialized = True

    # ------------------------------------------------------------------ commands
    def _check_joint(self, target) -> np.ndarray:
        t = np.asarray(target, dtype=float)
        if t.shape != (2,) or not np.all(np.isfinite(t)):
            raise TargetError(f'target needs 2 finite values [az, el], got {list(np.ravel(t))}')
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        if np.any(t < lo) or np.any(t > hi):
            raise TargetError(f'target {t.tolist()} outside the limits az [{lo[0]:.3f}, '
                              f'{hi[0]:.3f}], el [{lo[1]:.3f}, {hi[1]:.3f}] rad')
        return t

    def command_joint_target(self, target, t: float) -> float:
        """Slew the joints to ``target`` (no base compensation). Returns the slew duration (s)."""
        goal = self._check_joint(target)
        if not self.initialized:
            raise TargetError('no joint state and IMU sample yet')
        if self.mode != 'joint':  # continue from the current joint reference state
            self.slew = Slew(self.profile, self.limits, *self.last_reference)
            self.mode = 'joint'
        return self._retarget(goal, t)

    def command_los_target(self, target, t: float) -> float:
        """Slew the world LOS to ``target`` = [az, polar] and hold it. Returns the duration (s)."""
        goal = self._check_joint(target)
        if not self.initialized:
            raise TargetError('no joint state and IMU sample yet')
        if self.mode != 'los':
            q, _, _ = self.last_reference
            self.slew = Slew(self.profile, self.limits, self.current_los_angles(q))
            self.mode = 'los'
        p, _, _ = self.slew.sample(t)
        goal = np.array([wrap_to_nearest(goal[0], p[0]), goal[1]])  # shortest way round
        return self._retarget(goal, t)

    def manage(self, t: float, command: str, *args):
        """A gimbal-manager command (:class:`~los_stabilizer.pointing.PointingManager`'s
        ``rate_command``, ``attitude_target``, ``pose``, ``roi``, ``set_axis_modes``) at
        ``t``; the loop switches to the manager, which starts from the LOS of this instant.
        Raises :class:`TargetError` with the manager's reason."""
        if not self.initialized:
            raise TargetError('no joint state and IMU sample yet')
        if self.mode != 'pointing':
            q, _, _ = self.last_reference
            u_w = (self._last_rotation @ los_vector(q) if self.mode == 'joint'
                   else self.los_target_world(t))
            self.pointing.initialize(u_w, self._last_rotation, self._last_omega)
        try:
            out = getattr(self.pointing, command)(t, *args) if command != 'set_axis_modes' \
                else self.pointing.set_axis_modes(*args)
        except PointingError as exc:
            raise TargetError(str(exc)) from exc
        self.mode = 'pointing'
        return out

    def _retarget(self, goal, t) -> float:
        self.slew.set_limits(self.profile, self.limits)
        try:
            return self.slew.retarget(goal, t)
        except TrajectoryError as exc:
            raise TargetError(str(exc)) from exc

    def current_los_angles(self, q) -> np.ndarray:
        u_w = self._last_rotation @ los_vector(q)
        return inverse_kinematics(u_w, float(q[0]))

    def resynchronize(self) -> None:
        """Forget the last IMU time (the stream restarted): the next step takes ``dt = 0``."""
        self.t_last = None
        self.attitude.resynchronize()

    # ------------------------------------------------------------------ per IMU sample
    def base_attitude(self, t: float, rotation_imu, gyro_rad_s, specific_force_m_s2):
        """``R_hat`` (rotation world from base) for the IMU sample at ``t`` (s): the IMU's
        ``rotation_imu`` or this loop's own estimate from ``gyro_rad_s`` and
        ``specific_force_m_s2`` (base frame), by ``attitude.source``. Call once per sample, in
        stamp order, before :meth:`initialize` / :meth:`step` of that sample."""
        return self.attitude.update(t, rotation_imu, gyro_rad_s, specific_force_m_s2)

    def step(self, t: float, rotation_world_from_base, omega_b_rad_s):
        """Joint reference ``(q_d, qd_d, qdd_d)`` at IMU time ``t`` (s)."""
        if not self.initialized:
            raise TargetError('not initialized')
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        self._last_rotation = np.asarray(rotation_world_from_base)
        self._last_omega = np.asarray(omega_b_rad_s, dtype=float)
        if self.mode == 'pointing':
            u_w, ud, udd = self.pointing.step(t, dt, rotation_world_from_base, omega_b_rad_s)
            ref = self.stabilizer.reference(u_w, ud, udd, rotation_world_from_base,
                                            omega_b_rad_s, dt, stabilize=self.stabilize)
            self.last_reference = ref
            return ref
        p, v, a = self.slew.sample(t)
        if self.mode == 'joint':
            self.stabilizer.track_joint_reference(omega_b_rad_s, dt, p[0])
            ref = (p, v, a)
        else:
            so, sv, sa = self.scan.offset(t)
            u_w, ud, udd = world_target_derivatives(p + so, v + sv, a + sa)
            ref = self.stabilizer.reference(u_w, ud, udd, rotation_world_from_base,
                                            omega_b_rad_s, dt, stabilize=self.stabilize)
        self.last_reference = ref
        return ref

    def los_target_world(self, t: float) -> np.ndarray:
        """The LOS the loop wants now, as a world-frame unit vector (joint mode: via R_hat)."""
        if self.mode == 'pointing':
            return self.pointing.target_world()
        p, _, _ = self.slew.sample(t)
        if self.mode == 'joint':
            return self._last_rotation @ los_vector(p)
        so, _, _ = self.scan.offset(t)
        return los_vector(p + so)


def los_error(u_true_or_est, u_target) -> tuple[float, float, float]:
    """Pointing error: total angle (rad) and its azimuth and polar-angle parts (rad)."""
    u, g = np.asarray(u_true_or_est), np.asarray(u_target)
    total = angle_between(u, g)
    a_u = inverse_kinematics(u, 0.0)
    a_g = inverse_kinematics(g, a_u[0])
    return total, float(a_g[0] - a_u[0]), float(a_g[1] - a_u[1])
