"""The gimbal manager's pointing logic without ROS: rate and attitude targets, per-axis lock
(earth) and follow (vehicle), neutral and retract, region of interest, command loss.

Frames (ROS, REP 103): ``world`` is the earth frame, ENU (x east, y north, z up);
``base_link`` is the vehicle's body frame, FLU. A LOS direction is written as the stack's
spherical angles ``(az, polar)`` of eq. (1), ``u = [cos az sin polar, sin az sin polar,
cos polar]``, in one of three *pointing frames* F, chosen by the axis modes:

=====================  ===================  ===================================================
yaw / pitch            frame F              meaning
=====================  ===================  ===================================================
``lock`` / ``lock``    world                the LOS holds its earth direction (stabilized)
``follow`` / ``lock``  heading, ``Rz(psi)`` the LOS turns with the vehicle's heading ``psi``,
                                            its elevation stays earth-referenced (MAVLink's
                                            "vehicle frame": earth rotated by the heading)
``follow`` / ``follow`` body, ``R_WB``      the LOS moves with the vehicle (joint angles held)
=====================  ===================  ===================================================

``lock`` yaw with ``follow`` pitch has no consistent meaning for a yaw-then-pitch gimbal and is
rejected. The world target handed to the stabilizer each step is ``u_W = R_WF u_F`` with its
first and second derivatives (``R_WF`` moves with the heading or the body rates). Changing a
mode, or a command given in another frame, re-expresses the *current* setpoint in the new
frame, so engaging a lock holds the LOS where it is at that instant (the ArduPilot #33279
case: a lock captures the heading of the moment, it never swings to north).

The setpoint moves towards a goal (attitude target, ROI, neutral, retract) or at a commanded
rate through a per-axis follower limited in rate and acceleration: the goal term is
ArduPilot's square-root controller (time-optimal deceleration ``sqrt(2 a e)``, linear ``k e``
near the goal) plus the goal's own rate as feed-forward, so a moving goal (an ROI seen from a
flying vehicle) is tracked without lag.

Yaw in MAVLink is from north, clockwise (NED); the stack's azimuth is from east,
counter-clockwise (ENU): ``az = pi/2 - yaw_ned``. MAVLink pitch and the elevation above the
horizon are both positive up: ``polar = pi/2 - pitch``. :func:`ned_yaw_pitch_to_az_polar` and
:func:`az_polar_to_ned_yaw_pitch` are the only conversions (used by the MAVLink endpoint).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_finite_values, require_one_of, require_positive
from gimbal_model.kinematics import (inverse_kinematics, los_acceleration_bias, los_jacobian,
                                     los_vector, rot_z, wrap_to_nearest)
from gimbal_model.rotations import quaternion_matrix, quaternion_xyzw

AXIS_MODES = ('lock', 'follow')
COMMAND_FRAMES = ('world', 'base_link')
LOSS_ACTIONS = ('hold', 'neutral', 'retract')
#: What the setpoint does: hold it, move at commanded rates, go to a goal (attitude target,
#: neutral, retract), or track a region of interest.
MODES = ('hold', 'rate', 'attitude', 'neutral', 'retract', 'roi')


class PointingError(ValueError):
    """A rejected command (the message says why)."""


@dataclass(frozen=True)
class PointingConfig:
    """Gimbal-manager settings.

    Attributes
    ----------
    yaw_mode, pitch_mode : str
        ``lock`` (earth) or ``follow`` (vehicle) for commands that do not name a frame and
        while holding; a command's ``frame_id`` sets the yaw frame of that command.
    max_rate_rad_s, max_acceleration_rad_s2 : float
        Limits of the setpoint per axis (rad/s, rad/s^2).
    gain_per_s : float
        Linear gain of the goal follower near the goal (1/s).
    rate_command_timeout_s : float
        A rate command older than this decays to zero rate (at the acceleration limit).
    command_loss_timeout_s : float
        With no command for this long after the last one (rate, attitude, ROI), the
        ``command_loss_action`` is taken (0: never); a stream of commands is expected then
        (MAVLink sends them at a rate). Neutral and retract do not time out.
    command_loss_action : str
        ``hold`` | ``neutral`` | ``retract``.
    neutral_joint_rad, retract_joint_rad : tuple of float
        Joint poses ``[az, el]`` (rad) of neutral and retract (the LOS then follows the
        vehicle); checked against the URDF's limits by :class:`PointingManager`.
    """

    yaw_mode: str = 'lock'
    pitch_mode: str = 'lock'
    max_rate_rad_s: float = 1.0
    max_acceleration_rad_s2: float = 4.0
    gain_per_s: float = 6.0
    rate_command_timeout_s: float = 0.5
    command_loss_timeout_s: float = 0.0
    command_loss_action: str = 'hold'
    neutral_joint_rad: tuple = (0.0, math.pi / 2)
    retract_joint_rad: tuple = (0.0, 0.15)

    def __post_init__(self):
        for name in ('yaw_mode', 'pitch_mode'):
            require_one_of(name, getattr(self, name), AXIS_MODES, PointingError)
        check_axis_modes(self.yaw_mode, self.pitch_mode)
        require_one_of('command_loss_action', self.command_loss_action, LOSS_ACTIONS,
                       PointingError)
        require_positive(self, ('max_rate_rad_s', 'max_acceleration_rad_s2', 'gain_per_s',
                                'rate_command_timeout_s'), PointingError)
        require_positive(self, ('command_loss_timeout_s',), PointingError, allow_zero=True)
        require_finite_values(self, ('neutral_joint_rad', 'retract_joint_rad'), 2, PointingError,
                              labels='[az, el] (rad)')


def check_axis_modes(yaw_mode: str, pitch_mode: str) -> None:
    """Raise :class:`PointingError` for ``lock`` yaw with ``follow`` pitch."""
    if yaw_mode == 'lock' and pitch_mode == 'follow':
        raise PointingError('yaw lock with pitch follow is not supported: a pitch that follows '
                            'the vehicle body needs the yaw to follow too')


def frame_of(yaw_mode: str, pitch_mode: str) -> str:
    """The pointing frame of an axis-mode pair: ``world``, ``heading`` or ``body``."""
    check_axis_modes(yaw_mode, pitch_mode)
    if yaw_mode == 'lock':
        return 'world'
    return 'heading' if pitch_mode == 'lock' else 'body'


def heading_rad(rotation_world_from_base) -> float:
    """The vehicle heading ``psi = atan2(R[1, 0], R[0, 0])`` (rad, ENU: from east, CCW): the
    yaw of the base's x axis projected on the horizontal plane."""
    r = np.asarray(rotation_world_from_base)
    return math.atan2(r[1, 0], r[0, 0])


def heading_rate_rad_s(rotation_world_from_base, omega_b_rad_s) -> float:
    """``d psi / dt`` from the body rates: with ``R_dot = R [omega]x``,
    ``psi_dot = (R00 R10_dot - R10 R00_dot) / (R00^2 + R10^2)``."""
    r = np.asarray(rotation_world_from_base)
    w = np.asarray(omega_b_rad_s)
    rd = r @ _skew(w)
    den = r[0, 0] ** 2 + r[1, 0] ** 2
    return 0.0 if den < 1e-12 else float((r[0, 0] * rd[1, 0] - r[1, 0] * rd[0, 0]) / den)


def _skew(w) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def frame_rotation(frame: str, rotation_world_from_base, omega_b_rad_s):
    """``(R_WF, R_WF_dot, R_WF_ddot)`` of a pointing frame (the second derivative at constant
    body rate)."""
    r = np.asarray(rotation_world_from_base, dtype=float)
    if frame == 'world':
        return np.eye(3), np.zeros((3, 3)), np.zeros((3, 3))
    if frame == 'heading':
        psi, psi_dot = heading_rad(r), heading_rate_rad_s(r, omega_b_rad_s)
        rz = rot_z(psi)
        k = _skew((0.0, 0.0, psi_dot))
        return rz, k @ rz, k @ k @ rz
    w = _skew(np.asarray(omega_b_rad_s, dtype=float))
    return r, r @ w, r @ w @ w


def ned_yaw_pitch_to_az_polar(yaw_ned_rad: float, pitch_rad: float) -> tuple[float, float]:
    """MAVLink yaw (from north, clockwise) and pitch (up positive) -> the stack's ``(az,
    polar)`` (az from east, counter-clockwise; polar from up)."""
    return math.pi / 2 - yaw_ned_rad, math.pi / 2 - pitch_rad


def az_polar_to_ned_yaw_pitch(az_rad: float, polar_rad: float) -> tuple[float, float]:
    """The inverse of :func:`ned_yaw_pitch_to_az_polar`, yaw wrapped to (-pi, pi]."""
    yaw = math.pi / 2 - az_rad
    return math.atan2(math.sin(yaw), math.cos(yaw)), math.pi / 2 - polar_rad


def sqrt_controller(error: float, gain: float, accel: float) -> float:
    """ArduPilot's square-root controller: the rate that closes ``error`` at the acceleration
    limit ``accel`` far from the goal (``sqrt(2 accel |e|)``) and ``gain e`` near it, joined
    where their slopes match (``|e| = accel / gain^2``)."""
    linear = accel / (gain * gain)
    if abs(error) <= linear:
        return gain * error
    return math.copysign(math.sqrt(2.0 * accel * (abs(error) - 0.5 * linear)), error)


def attitude_target_direction(quaternion_xyzw) -> tuple[np.ndarray | None, float]:
    """The LOS direction of a target attitude (the x axis of the LOS frame it gives, REP 103
    camera convention) and the roll about it that a 2-axis gimbal cannot make (rad), or
    ``(None, 0)`` for an all-NaN quaternion (rate mode).

    The gimbal's own LOS frame has its y axis horizontal (``z_F x u``, the elevation axis);
    the roll not achieved is the angle from that axis to the target's y axis, about ``u``.

    Raises
    ------
    PointingError
        Partly NaN, infinite, or not of unit length (within 1e-3).
    """
    q = np.asarray(quaternion_xyzw, dtype=float).reshape(4)
    nans = np.isnan(q)
    if nans.all():
        return None, 0.0
    if nans.any() or not np.all(np.isfinite(q)):
        raise PointingError(f'quaternion {q.tolist()} is partly NaN or infinite: all four '
                            'NaN means "no attitude" (rate mode), otherwise all must be finite')
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise PointingError(f'quaternion {q.tolist()} has norm {norm:.6f}, not 1')
    r = quaternion_matrix(*(q / norm))
    u, y_target = r[:, 0], r[:, 1]
    horizontal = np.cross([0.0, 0.0, 1.0], u)
    if np.linalg.norm(horizontal) < 1e-9:  # LOS vertical: every roll is a yaw
        return u, 0.0
    y_gimbal = horizontal / np.linalg.norm(horizontal)
    roll = math.atan2(float(np.dot(np.cross(y_gimbal, y_target), u)),
                      float(np.dot(y_gimbal, y_target)))
    return u, roll


def los_attitude_xyzw(az_rad: float, polar_rad: float, roll_rad: float = 0.0) -> tuple:
    """The quaternion ``(x, y, z, w)`` of a LOS frame along ``(az, polar)`` (x the LOS, y
    horizontal left: the frame a 2-axis gimbal makes), turned by ``roll_rad`` about the LOS:
    the inverse of :func:`attitude_target_direction`."""
    u = los_vector((az_rad, polar_rad))
    y = np.array([-math.sin(az_rad), math.cos(az_rad), 0.0])
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    y_r = c * y + s * np.cross(u, y)
    return quaternion_xyzw(np.column_stack([u, y_r, np.cross(u, y_r)]))


class PointingManager:
    """The setpoint of the LOS and the commands that move it.

    Parameters
    ----------
    cfg : PointingConfig
        Modes, limits, timeouts and the neutral and retract poses.
    joint_limits_rad : ((az_lo, az_hi), (el_lo, el_hi))
        The URDF's joint limits: neutral and retract must lie within them.
    """

    def __init__(self, cfg: PointingConfig, joint_limits_rad):
        self.limits = np.asarray(joint_limits_rad, dtype=float)
        self.cfg = cfg
        self._check_poses(cfg)
        self.frame = frame_of(cfg.yaw_mode, cfg.pitch_mode)
        self.axis_modes = (cfg.yaw_mode, cfg.pitch_mode)
        self.setpoint = None           # (az, polar) in self.frame
        self.rate = np.zeros(2)        # setpoint rate (rad/s)
        self.mode = 'hold'
        self.goal = None               # (az, polar) in the goal's frame, or an ROI point
        self.goal_frame = None
        self.rate_cmd = np.zeros(2)    # commanded (az, polar) rates in self.frame
        self.rate_cmd_t = None
        self.roi_point = None
        self.position = None           # (t, p_W) of the vehicle
        self.velocity = np.zeros(3)
        self.last_command_t = None
        self.roll_not_achieved_rad = 0.0
        self._last_R = np.eye(3)
        self._last_omega = np.zeros(3)
        self.loss_taken = False

    def reconfigure(self, cfg: PointingConfig) -> None:
        """New settings; new axis modes re-express the setpoint (no jump)."""
        self._check_poses(cfg)
        self.cfg = cfg
        self.set_axis_modes(cfg.yaw_mode, cfg.pitch_mode)

    def _check_poses(self, cfg: PointingConfig) -> None:
        for name in ('neutral_joint_rad', 'retract_joint_rad'):
            q = np.asarray(getattr(cfg, name), dtype=float)
            lo, hi = self.limits[:, 0], self.limits[:, 1]
            if np.any(q < lo) or np.any(q > hi):
                raise PointingError(f'{name} {q.tolist()} outside the joint limits az '
                                    f'[{lo[0]:.3f}, {hi[0]:.3f}], el [{lo[1]:.3f}, '
                                    f'{hi[1]:.3f}] rad')

    # ------------------------------------------------------------------ frames
    def _to_frame(self, angles, src: str, dst: str) -> np.ndarray:
        if src == dst:
            return np.asarray(angles, dtype=float)
        r_src = frame_rotation(src, self._last_R, self._last_omega)[0]
        r_dst = frame_rotation(dst, self._last_R, self._last_omega)[0]
        u = r_dst.T @ (r_src @ los_vector(angles))
        return inverse_kinematics(u, float(angles[0]))

    def _switch_frame(self, frame: str) -> None:
        """Re-express the setpoint (and its rate, approximately) in ``frame``."""
        if frame == self.frame:
            return
        if self.setpoint is not None:
            self.setpoint = self._to_frame(self.setpoint, self.frame, frame)
        self.rate = np.zeros(2) if self.mode != 'rate' else self.rate
        self.frame = frame

    def set_axis_modes(self, yaw_mode: str, pitch_mode: str) -> None:
        """Per-axis lock/follow (raises :class:`PointingError` for an unsupported pair). The
        current LOS is kept: a lock engages at the direction of this instant."""
        frame = frame_of(yaw_mode, pitch_mode)
        self.axis_modes = (yaw_mode, pitch_mode)
        self._switch_frame(frame)

    def _command_frame(self, frame_id: str) -> str:
        """The pointing frame of a command: its ``frame_id`` sets the yaw (``world``: lock,
        ``base_link``: follow), the pitch keeps its mode; empty: the axis modes."""
        if frame_id in ('', None):
            return frame_of(*self.axis_modes)
        if frame_id not in COMMAND_FRAMES:
            raise PointingError(f"frame_id {frame_id!r}: use 'world' (earth, ENU), 'base_link' "
                                "(vehicle) or '' (the yaw_mode parameter)")
        yaw = 'lock' if frame_id == 'world' else 'follow'
        pitch = self.axis_modes[1]
        if yaw == 'lock' and pitch == 'follow':
            pitch = 'lock'  # an earth-frame command locks both axes
        return frame_of(yaw, pitch)

    # ------------------------------------------------------------------ commands
    def _commanded(self, t: float) -> None:
        self.last_command_t = t
        self.loss_taken = False

    def rate_command(self, t: float, rates_xyz, frame_id: str = '') -> None:
        """LOS rates ``[x, y, z]`` (rad/s, REP 103 right-handed): ``z`` the pan rate about the
        pointing frame's z axis (positive: left, azimuth increasing), ``y`` the tilt rate about
        the horizontal elevation axis (positive: down, polar angle increasing), ``x`` a roll
        rate, which a 2-axis gimbal cannot make (the caller reports a non-zero one). NaN: not
        set (zero).

        Raises
        ------
        PointingError
            Infinite values, a rate above the limit, or an unknown frame.
        """
        r = np.asarray(rates_xyz, dtype=float).reshape(3)
        if np.any(np.isinf(r)):
            raise PointingError(f'rate command {r.tolist()} has infinite components')
        r = np.where(np.isnan(r), 0.0, r)
        if np.any(np.abs(r[1:]) > self.cfg.max_rate_rad_s):
            raise PointingError(f'rate command {r.tolist()} above max_rate_rad_s '
                                f'{self.cfg.max_rate_rad_s}')
        self._switch_frame(self._command_frame(frame_id))
        self.rate_cmd = np.array([r[2], r[1]])  # d az = yaw rate, d polar = +pitch-down rate
        self.rate_cmd_t = t
        self.mode = 'rate'
        self.goal = None
        self._commanded(t)

    def attitude_target(self, t: float, quaternion_xyzw, frame_id: str = '') -> float:
        """Point the LOS along the x axis of the attitude ``quaternion_xyzw`` given in
        ``frame_id``; returns the roll not achieved (rad). All-NaN: rate mode (the rates of
        the last rate command, zero if none).

        Raises
        ------
        PointingError
            See :func:`attitude_target_direction`; an unknown frame.
        """
        u, roll = attitude_target_direction(quaternion_xyzw)
        frame = self._command_frame(frame_id)
        if u is None:
            self._switch_frame(frame)
            self.mode = 'rate'
            if self.rate_cmd_t is None:
                self.rate_cmd_t = t
            self._commanded(t)
            return 0.0
        # In base_link the direction is relative to the heading, level, with pitch lock
        # (MAVLink's vehicle frame), or to the body with pitch follow: the frame's own axes.
        prev = float(self.setpoint[0]) if self.setpoint is not None else 0.0
        goal = inverse_kinematics(u, prev)
        self._switch_frame(frame)
        self.goal, self.goal_frame, self.mode = goal, frame, 'attitude'
        self.roll_not_achieved_rad = roll
        self._commanded(t)
        return roll

    def pose(self, t: float, which: str) -> None:
        """Go to the ``neutral`` or ``retract`` joint pose (the LOS then follows the vehicle
        body until another command)."""
        q = self.cfg.neutral_joint_rad if which == 'neutral' else self.cfg.retract_joint_rad
        self._switch_frame('body')
        self.goal, self.goal_frame, self.mode = np.asarray(q, dtype=float), 'body', which
        self._commanded(t)
        self.loss_taken = True  # a pose is where command loss leads: it does not time out

    def roi(self, t: float, point_w) -> None:
        """Track the world point ``point_w`` (m, ENU) from the vehicle position; None ends the
        ROI (the setpoint is held where it is)."""
        if point_w is None:
            if self.mode == 'roi':
                self.mode = 'hold'
            self.roi_point = None
            self._commanded(t)
            return
        p = np.asarray(point_w, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise PointingError(f'ROI {p.tolist()} must be finite')
        self._switch_frame('world')
        self.roi_point, self.mode, self.goal = p, 'roi', None
        self._commanded(t)

    def update_position(self, t: float, position_w) -> None:
        """The vehicle's position (m, world) at ``t`` (s); its velocity by difference."""
        p = np.asarray(position_w, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise PointingError(f'vehicle position {p.tolist()} must be finite')
        if self.position is not None and t > self.position[0]:
            self.velocity = (p - self.position[1]) / (t - self.position[0])
        self.position = (t, p)

    # ------------------------------------------------------------------ per step
    def initialize(self, u_w, rotation_world_from_base, omega_b_rad_s=(0.0, 0.0, 0.0)) -> None:
        """Hold the LOS ``u_w`` (world unit vector) where it is now."""
        self._last_R = np.asarray(rotation_world_from_base, dtype=float)
        self._last_omega = np.asarray(omega_b_rad_s, dtype=float)
        r = frame_rotation(self.frame, self._last_R, self._last_omega)[0]
        self.setpoint = inverse_kinematics(r.T @ np.asarray(u_w, dtype=float), 0.0)
        self.rate = np.zeros(2)
        self.mode = 'hold'

    def _roi_goal(self, t: float):
        """``(angles, rates)`` of the ROI direction in world, from the vehicle's position
        (extrapolated to ``t`` with its velocity: poses come at a lower rate than steps)."""
        if self.position is None:
            return None, None
        d = self.roi_point - (self.position[1] + self.velocity * (t - self.position[0]))
        if np.linalg.norm(d) < 1e-6:
            return None, None
        d_dot = -self.velocity
        prev = float(self.setpoint[0])
        ang = inverse_kinematics(d, prev)
        u = d / np.linalg.norm(d)
        u_dot = (d_dot - u * float(u @ d_dot)) / np.linalg.norm(d)
        jac = los_jacobian(ang)
        rates = np.linalg.lstsq(jac, u_dot, rcond=None)[0]
        return ang, rates

    def step(self, t: float, dt: float, rotation_world_from_base, omega_b_rad_s):
        """Advance the setpoint by ``dt`` (s) and return the world LOS target
        ``(u_W, u_W_dot, u_W_ddot)`` at ``t``."""
        if self.setpoint is None:
            raise PointingError('not initialized')
        self._last_R = np.asarray(rotation_world_from_base, dtype=float)
        self._last_omega = np.asarray(omega_b_rad_s, dtype=float)
        cfg = self.cfg
        if dt > 0:  # the setpoint from t - dt to t, at the rate decided at t - dt
            self.setpoint = self.setpoint + self.rate * dt
        if (cfg.command_loss_timeout_s > 0 and self.last_command_t is not None and
                not self.loss_taken and t - self.last_command_t > cfg.command_loss_timeout_s):
            self.loss_taken = True
            if cfg.command_loss_action == 'hold':
                self.mode, self.goal = 'hold', None
            else:
                self.pose(t, cfg.command_loss_action)
        desired, accel = np.zeros(2), np.zeros(2)
        if self.mode == 'rate':
            fresh = (self.rate_cmd_t is not None
                     and t - self.rate_cmd_t <= cfg.rate_command_timeout_s)
            desired = self.rate_cmd if fresh else np.zeros(2)
        elif self.mode in ('attitude', 'neutral', 'retract', 'roi'):
            if self.mode == 'roi':
                goal, ff = self._roi_goal(t)
            else:
                goal, ff = self._to_frame(self.goal, self.goal_frame, self.frame), np.zeros(2)
            if goal is not None:
                goal = np.array([wrap_to_nearest(goal[0], self.setpoint[0]), goal[1]])
                err = goal - self.setpoint
                desired = ff + np.array([sqrt_controller(e, cfg.gain_per_s,
                                                         cfg.max_acceleration_rad_s2)
                                         for e in err])
        desired = np.clip(desired, -cfg.max_rate_rad_s, cfg.max_rate_rad_s)
        if dt > 0:
            step = np.clip(desired - self.rate, -cfg.max_acceleration_rad_s2 * dt,
                           cfg.max_acceleration_rad_s2 * dt)
            accel = step / dt
            self.rate = self.rate + step
        # The setpoint stops at the zenith and the nadir (polar 0, pi), where the azimuth is
        # undefined: a tilt rate does not fold it over to the other azimuth. The stabilizer
        # clips the joint elevation to the URDF's limits and damps the LOS-rate inverse there.
        if not 0.0 <= self.setpoint[1] <= math.pi:
            self.setpoint[1] = min(max(self.setpoint[1], 0.0), math.pi)
            self.rate[1] = 0.0
        r, r_dot, r_ddot = frame_rotation(self.frame, self._last_R, self._last_omega)
        u_f = los_vector(self.setpoint)
        jac = los_jacobian(self.setpoint)
        u_f_dot = jac @ self.rate
        u_f_ddot = jac @ accel + los_acceleration_bias(self.setpoint, self.rate)
        u_w = r @ u_f
        u_w_dot = r_dot @ u_f + r @ u_f_dot
        u_w_ddot = r_ddot @ u_f + 2.0 * r_dot @ u_f_dot + r @ u_f_ddot
        return u_w, u_w_dot, u_w_ddot

    def target_world(self) -> np.ndarray:
        """The setpoint as a world unit vector (after the last step)."""
        r = frame_rotation(self.frame, self._last_R, self._last_omega)[0]
        return r @ los_vector(self.setpoint)

    def status(self) -> dict:
        """What the manager does: mode, per-axis lock, frame, roll not achieved."""
        yaw_lock = self.frame == 'world'
        pitch_lock = self.frame in ('world', 'heading')
        return {'mode': self.mode, 'frame': self.frame,
                'yaw': 'lock' if yaw_lock else 'follow',
                'pitch': 'lock' if pitch_lock else 'follow',
                'roll_not_achieved_rad': self.roll_not_achieved_rad}
