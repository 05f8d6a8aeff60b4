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
``step(t, R_hat, omega, payload)`` the joint reference, by the ``stabilization`` mode: ``off``
(the target taken in the base frame), ``indirect`` (the paper's: from the base IMU,
:mod:`los_stabilizer.stabilization`), ``direct`` or ``hybrid`` (from the payload gyro sample
and the encoders of the same stamp, ``payload = (omega_C, q, q_dot)``,
:mod:`los_stabilizer.payload_reference`). A change of mode blends the two references over
``mode_transition_s``; a payload mode without payload samples for ``payload_timeout_s`` runs
``indirect`` until they come back (:attr:`OuterLoop.active_mode` says which runs).

Commands take effect at once (the ``command_*`` methods and :meth:`OuterLoop.manage`, at a
time the caller gives) or at a set time (:meth:`OuterLoop.schedule`): a scheduled command is
applied within :meth:`OuterLoop.step` of the first IMU sample at or after its time, before that
sample's reference, so on the step grid the instant a command acts on does not depend on when
it was delivered (the time to act: a ``PointStamped`` ROI's ``header.stamp``, a timed
target's ``stamp_s``).
"""
from __future__ import annotations

import bisect
import collections
import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gimbal_model.checks import require_one_of
from gimbal_model.jit import kernel
from gimbal_model.kinematics import inverse_kinematics, los_vector, wrap_to_nearest
from gimbal_model.vec3 import angle_between

from .attitude_source import AttitudeSource, AttitudeSourceConfig
from .payload_reference import (PAYLOAD_MODES, PayloadAttitude, payload_reference_kernel,
                                stabilization_mode)
from .pointing import PointingConfig, PointingError, PointingManager
from .stabilization import (LosStabilizer, StabilizerConfig, stabilized_reference_kernel,
                            world_target_derivatives)
from .trajectories import Slew, SlewLimits, TrajectoryError


class TargetError(ValueError):
    """A rejected target (the message says why)."""


#: Commands :meth:`OuterLoop.schedule` takes: the two target spaces and the gimbal manager's.
SCHEDULED_COMMANDS = ('joint_target', 'los_target', 'rate_command', 'attitude_target', 'roi',
                      'pose', 'set_axis_modes')
#: Scheduled commands a loop holds at most (one more is rejected).
MAX_SCHEDULED = 64
#: A scheduled command is due at the first sample with ``t >= t_apply - STAMP_TOLERANCE_S``
#: (stamps in ns against step times ``k dt`` in floating point).
STAMP_TOLERANCE_S = 1e-9


class CommandEvent(NamedTuple):
    """What became of a scheduled command (:attr:`OuterLoop.command_events`)."""

    t_s: float            #: loop time it was applied or dropped at (s)
    t_apply_s: float      #: time it was scheduled for (s)
    command: str
    args: tuple
    result: object        #: the command's return value (a slew's duration, s), or None
    error: str            #: '' if applied, else why it was not
    tag: str = ''         #: the caller's label (:meth:`OuterLoop.schedule`)


@dataclass(frozen=True)
class ScanConfig:
    """Sinusoidal LOS scan ``A_i sin(2 pi f_i t)`` per axis [az, el] around the LOS target."""

    enabled: bool = False
    amplitude_rad: tuple = (0.1, 0.05)
    frequency_hz: tuple = (0.2, 0.3)

    def __post_init__(self):
        if len(self.amplitude_rad) != 2 or len(self.frequency_hz) != 2:
            raise ValueError('scan.amplitude_rad and scan.frequency_hz need 2 values [az, el]')
        if not all(math.isfinite(v) and v >= 0 for v in (*self.amplitude_rad, *self.frequency_hz)):
            raise ValueError('scan amplitudes and frequencies must be finite and >= 0')

    def offset(self, t: float):
        """Scan offset at ``t`` (s): ``(A sin(w t), A w cos(w t), -A w^2 sin(w t))`` per axis
        [az, el] (rad, rad/s, rad/s^2), ``w = 2 pi f``; zeros when not ``enabled``.
        """
        if not self.enabled:
            return np.zeros(2), np.zeros(2), np.zeros(2)
        a = np.asarray(self.amplitude_rad)
        w = 2 * math.pi * np.asarray(self.frequency_hz)
        return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


class OuterLoop:
    """Joint reference generator for the inner loop (ROS-free)."""

    def __init__(self, stabilizer_cfg: StabilizerConfig, profile: str = 'trapezoid',
                 limits: SlewLimits = SlewLimits(), scan: ScanConfig = ScanConfig(),
                 stabilization='indirect', joint_limits_rad=((-2 * math.pi, 2 * math.pi),
                                                             (0.0, 2.9)),
                 attitude: AttitudeSourceConfig = AttitudeSourceConfig(),
                 pointing: PointingConfig = PointingConfig(), camera_rotation=None):
        self.stabilizer = LosStabilizer(stabilizer_cfg)
        self.attitude = AttitudeSource(attitude)
        self.profile, self.limits, self.scan = profile, limits, scan
        self.stabilization = stabilization_mode(stabilization)
        if camera_rotation is None:
            from gimbal_model.frames import GimbalFrames
            camera_rotation = GimbalFrames.from_urdf().camera.rotation
        self.payload_attitude = PayloadAttitude(camera_rotation)
        self.active_mode = None     # the mode the last step ran (None before the first)
        self._blend_from = None     # (mode, t0) of a transition under way
        self._payload_last = None   # (t, omega_C, q, q_dot) of the last payload sample
        self._payload_kernel = kernel(payload_reference_kernel)
        self._mode_kernel = kernel(stabilized_reference_kernel)
        self.joint_limits = np.asarray(joint_limits_rad, dtype=float)
        self.pointing = PointingManager(pointing, joint_limits_rad)
        self.mode = None            # 'joint' | 'los' | 'pointing'
        self._last_omega = np.zeros(3)
        self.slew = None
        self.last_reference = None
        self.t_last = None          # IMU time of the last step (s)
        self.initialized = False
        self._scheduled: list = []  # sorted [(t_apply, seq, command, args)]
        self._seq = itertools.count()
        #: Scheduled commands applied or dropped, newest last (the caller reads and clears it).
        self.command_events: collections.deque = collections.deque(maxlen=MAX_SCHEDULED)

    def reconfigure(self, other: 'OuterLoop') -> None:
        """Take the settings of ``other`` (a freshly validated loop), keeping this one's state
        (mode, current slew, estimator, azimuth continuity). New slew limits apply to the next
        target."""
        self.profile, self.limits, self.scan = other.profile, other.limits, other.scan
        self.stabilization = other.stabilization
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

    def apply(self, t: float, command: str, *args):
        """Command ``command`` (one of :data:`SCHEDULED_COMMANDS`) now, at loop time ``t`` (s):
        ``joint_target`` / ``los_target`` ``(target,)`` (:meth:`command_joint_target`,
        :meth:`command_los_target`), else the gimbal manager's (:meth:`manage`). Raises
        :class:`TargetError` with the reason."""
        if command == 'joint_target':
            return self.command_joint_target(*args, t)
        if command == 'los_target':
            return self.command_los_target(*args, t)
        require_one_of('command', command, SCHEDULED_COMMANDS, TargetError)
        return self.manage(t, command, *args)

    def schedule(self, t_apply: float, command: str, *args, tag: str = '') -> None:
        """Apply ``command`` (as :meth:`apply`) at the first IMU sample with ``t >= t_apply``
        (s, loop time), whenever it was handed in: before or after :meth:`initialize`, in any
        order (equal times keep their order). A target outside the joint limits, a command
        not in :data:`SCHEDULED_COMMANDS`, a non-finite time or a full queue
        (:data:`MAX_SCHEDULED`) raise :class:`TargetError` now; a manager command the manager
        rejects when it is due is reported in :attr:`command_events` (with ``tag``)."""
        t_apply = float(t_apply)
        if not math.isfinite(t_apply):
            raise TargetError(f'command time must be finite, got {t_apply}')
        require_one_of('command', command, SCHEDULED_COMMANDS, TargetError)
        if command in ('joint_target', 'los_target'):
            self._check_joint(*args)
        if len(self._scheduled) >= MAX_SCHEDULED:
            raise TargetError(f'{MAX_SCHEDULED} commands already scheduled (the next at '
                              f'{self._scheduled[0][0]:.6f} s)')
        bisect.insort(self._scheduled, (t_apply, next(self._seq), command, args, tag))

    @property
    def scheduled(self) -> list:
        """The commands waiting for their time: ``[(t_apply_s, command, args)]``, soonest first."""
        return [(t, c, a) for t, _, c, a, _ in self._scheduled]

    def _apply_due(self, t: float) -> None:
        while self._scheduled and self._scheduled[0][0] <= t + STAMP_TOLERANCE_S:
            t_apply, _, command, args, tag = self._scheduled.pop(0)
            try:
                result, error = self.apply(t, command, *args), ''
            except TargetError as exc:
                result, error = None, str(exc)
            self.command_events.append(CommandEvent(t, t_apply, command, args, result, error,
                                                    tag))

    def _retarget(self, goal, t) -> float:
        self.slew.set_limits(self.profile, self.limits)
        try:
            return self.slew.retarget(goal, t)
        except TrajectoryError as exc:
            raise TargetError(str(exc)) from exc

    def current_los_angles(self, q) -> np.ndarray:
        """LOS angles ``[azimuth, polar]`` (rad, world frame) of the joint angles ``q`` under the
        last base attitude the loop received (the inverse kinematics of section 3.3).
        """
        u_w = self._last_rotation @ los_vector(q)
        return inverse_kinematics(u_w, float(q[0]))

    def resynchronize(self) -> None:
        """Forget the last IMU time (the stream restarted): the next step takes ``dt = 0``.
        Scheduled commands are dropped (their times belong to the old stream), each reported
        in :attr:`command_events`."""
        self.t_last = None
        self.attitude.resynchronize()
        for t_apply, _, command, args, tag in self._scheduled:
            self.command_events.append(CommandEvent(math.nan, t_apply, command, args, None,
                                                    'dropped: the IMU stream restarted', tag))
        self._scheduled.clear()

    # ------------------------------------------------------------------ per IMU sample
    def base_attitude(self, t: float, rotation_imu, gyro_rad_s, specific_force_m_s2):
        """``R_hat`` (rotation world from base) for the IMU sample at ``t`` (s): the IMU's
        ``rotation_imu`` or this loop's own estimate from ``gyro_rad_s`` and
        ``specific_force_m_s2`` (base frame), by ``attitude.source``. Call once per sample, in
        stamp order, before :meth:`initialize` / :meth:`step` of that sample."""
        return self.attitude.update(t, rotation_imu, gyro_rad_s, specific_force_m_s2)

    def step(self, t: float, rotation_world_from_base, omega_b_rad_s, payload=None):
        """Joint reference ``(q_d, qd_d, qdd_d)`` at IMU time ``t`` (s).

        ``payload``: ``(omega_C, q, q_dot)``, the payload gyro sample (rad/s, camera frame) and
        the joint state (rad, rad/s) of this stamp, for ``direct`` and ``hybrid``; ``None`` when
        there is none (a payload mode then holds the last gyro sample up to
        ``payload_timeout_s``, and runs ``indirect`` after that). The commands scheduled for
        ``t`` or earlier (:meth:`schedule`) are applied first, at ``t``."""
        if not self.initialized:
            raise TargetError('not initialized')
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        self._last_rotation = np.asarray(rotation_world_from_base)
        self._last_omega = np.asarray(omega_b_rad_s, dtype=float)
        if payload is not None:
            omega_c = np.asarray(payload[0], dtype=float)
            if omega_c.shape != (3,) or not np.all(np.isfinite(omega_c)):
                raise TargetError(f'payload gyro needs 3 finite rates, got {omega_c.tolist()}')
            self._payload_last = (t, omega_c, np.asarray(payload[1], dtype=float),
                                  np.asarray(payload[2], dtype=float))
        self._apply_due(t)          # scheduled commands act on this sample's reference
        mode = self._effective_mode(t)
        aligned = False
        if mode != self.active_mode:
            if self.active_mode is not None and self.stabilizer.cfg.mode_transition_s > 0:
                self._blend_from = (self.active_mode, t)
            if mode in PAYLOAD_MODES and self.active_mode not in PAYLOAD_MODES:
                # The payload attitude starts where the base IMU and the encoders put the
                # camera now: the reference does not jump.
                self.payload_attitude.align(rotation_world_from_base, self._payload_last[2])
                aligned = True
            self.active_mode = mode
        if mode in PAYLOAD_MODES and not aligned:
            _, omega_c, q_m, _ = self._payload_last
            gain = 1.0 / self.stabilizer.cfg.hybrid_time_constant_s if mode == 'hybrid' else 0.0
            self.payload_attitude.update(omega_c, dt, rotation_world_from_base, q_m, gain)
        if self.mode == 'pointing':
            u_w, ud, udd = self.pointing.step(t, dt, rotation_world_from_base, omega_b_rad_s)
            ref = self._stabilized(t, dt, u_w, ud, udd, rotation_world_from_base, omega_b_rad_s)
            self.last_reference = ref
            return ref
        p, v, a = self.slew.sample(t)
        if self.mode == 'joint':
            self.stabilizer.track_joint_reference(omega_b_rad_s, dt, p[0])
            ref = (p, v, a)
        else:
            so, sv, sa = self.scan.offset(t)
            u_w, ud, udd = world_target_derivatives(p + so, v + sv, a + sa)
            ref = self._stabilized(t, dt, u_w, ud, udd, rotation_world_from_base, omega_b_rad_s)
        self.last_reference = ref
        return ref

    def _effective_mode(self, t: float) -> str:
        """The configured mode, or ``indirect`` for a payload mode without a fresh payload
        sample (none yet, or the last older than ``payload_timeout_s``)."""
        mode = self.stabilization
        if mode in PAYLOAD_MODES and (self._payload_last is None or t - self._payload_last[0] >
                                      self.stabilizer.cfg.payload_timeout_s + 1e-9):
            return 'indirect'
        return mode

    def _stabilized(self, t, dt, u_w, ud, udd, rot, omega):
        """The reference of the active mode for the world LOS target ``(u_w, ud, udd)``,
        blended from the previous mode's during a transition (smoothstep weight)."""
        stab, cfg = self.stabilizer, self.stabilizer.cfg
        blend = None
        if self._blend_from is not None:
            w = (t - self._blend_from[1]) / cfg.mode_transition_s
            if w >= 1.0:
                self._blend_from = None
            else:
                blend = (self._blend_from[0], w * w * (3.0 - 2.0 * w))
        if blend is None and self.active_mode in ('off', 'indirect'):  # the paper's path
            return stab.reference(u_w, ud, udd, rot, omega, dt,
                                  stabilize=self.active_mode == 'indirect')
        f = lambda v: np.array(v, dtype=float)  # noqa: E731
        u_w, ud, udd, rot, omega = f(u_w), f(ud), f(udd), f(rot), f(omega)
        alpha = stab.accel.update(omega, dt, cfg.accel_filter_time_constant_s)
        ref = self._mode_reference(self.active_mode, u_w, ud, udd, rot, omega, alpha)
        if blend is not None:
            old = self._mode_reference(blend[0], u_w, ud, udd, rot, omega, alpha)
            w = blend[1]
            ref = tuple((1.0 - w) * a + w * b for a, b in zip(old, ref))
        stab.previous_azimuth = float(ref[0][0])
        return ref

    def _mode_reference(self, mode, u_w, ud, udd, rot, omega, alpha):
        stab, cfg = self.stabilizer, self.stabilizer.cfg
        lo, hi = cfg.elevation_limits_rad
        limits = (float(stab.previous_azimuth), float(lo), float(hi), float(cfg.max_rate_rad_s),
                  float(cfg.max_acceleration_rad_s2), float(cfg.singularity_damping),
                  float(cfg.singularity_region))
        if mode in PAYLOAD_MODES:
            _, omega_c, q_m, qd_m = self._payload_last
            return self._payload_kernel(u_w, ud, udd, self.payload_attitude.r_wc, omega_c, q_m,
                                        qd_m, self.payload_attitude.r_2c, *limits)
        return self._mode_kernel(u_w, ud, udd, rot, omega, alpha, mode == 'indirect', *limits)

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
