"""Slew trajectories in joint or LOS-angle space: trapezoidal velocity and jerk-limited (Ruckig).

Each trajectory is sampled with ``sample(t) -> (position, velocity, acceleration)`` (per-axis
arrays, rad, rad/s, rad/s^2), ``t`` in seconds since the trajectory's start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_one_of, require_positive


class TrajectoryError(ValueError):
    """Invalid trajectory limits or target."""


@dataclass(frozen=True)
class TrapezoidProfile:
    """1-D trapezoidal velocity profile from rest to rest (paper section 6).

    Accelerate at ``a_max`` to ``v_max``, cruise, decelerate; triangular when the distance is too
    short to reach ``v_max``. For 1 rad at 0.5 rad/s and 0.8 rad/s^2 the duration is 2.625 s.

    Attributes
    ----------
    start_rad, distance_rad : float
        Start position and signed distance (rad).
    max_velocity_rad_s, max_acceleration_rad_s2 : float
        Limits (> 0).
    """

    start_rad: float
    distance_rad: float
    max_velocity_rad_s: float
    max_acceleration_rad_s2: float

    def __post_init__(self):
        if not (self.max_velocity_rad_s > 0 and self.max_acceleration_rad_s2 > 0):
            raise TrajectoryError('max_velocity_rad_s and max_acceleration_rad_s2 must be > 0')
        if not (math.isfinite(self.start_rad) and math.isfinite(self.distance_rad)):
            raise TrajectoryError('start and distance must be finite')

    @property
    def peak_velocity_rad_s(self) -> float:
        """Peak speed (rad/s): ``min(v_max, sqrt(|d| a_max))`` (a triangle when the cruise
        speed is not reached).
        """
        d, v, a = abs(self.distance_rad), self.max_velocity_rad_s, self.max_acceleration_rad_s2
        return min(v, math.sqrt(d * a))

    @property
    def accel_time_s(self) -> float:
        """Length of the acceleration (and deceleration) phase (s): ``v_peak / a_max``."""
        return self.peak_velocity_rad_s / self.max_acceleration_rad_s2

    @property
    def duration_s(self) -> float:
        """Length of the move (s): ``2 t_a + (|d| - v_peak t_a) / v_peak``; 0 for no move."""
        d, vp = abs(self.distance_rad), self.peak_velocity_rad_s
        if vp == 0.0:
            return 0.0
        ta = self.accel_time_s
        return 2.0 * ta + (d - vp * ta) / vp

    def sample(self, t: float) -> tuple[float, float, float]:
        """``(q, qd, qdd)`` at time ``t`` (s); holds the end point after the duration."""
        sign = 1.0 if self.distance_rad >= 0 else -1.0
        a, vp, ta, total = (self.max_acceleration_rad_s2, self.peak_velocity_rad_s,
                            self.accel_time_s, self.duration_s)
        if t <= 0.0 or total == 0.0:
            return self.start_rad, 0.0, 0.0
        if t >= total:
            return self.start_rad + self.distance_rad, 0.0, 0.0
        if t < ta:
            s, v, acc = 0.5 * a * t * t, a * t, a
        elif t <= total - ta:
            s, v, acc = 0.5 * a * ta * ta + vp * (t - ta), vp, 0.0
        else:
            tr = total - t
            s, v, acc = abs(self.distance_rad) - 0.5 * a * tr * tr, a * tr, -a
        return self.start_rad + sign * s, sign * v, sign * acc


class MultiAxisTrapezoid:
    """Independent trapezoids per axis (each axis with its own timing), sampled together."""

    def __init__(self, start, goal, max_velocity_rad_s, max_acceleration_rad_s2):
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        vmax = np.broadcast_to(np.asarray(max_velocity_rad_s, dtype=float), start.shape)
        amax = np.broadcast_to(np.asarray(max_acceleration_rad_s2, dtype=float), start.shape)
        self.axes = [TrapezoidProfile(float(s), float(g - s), float(v), float(a))
                     for s, g, v, a in zip(start, goal, vmax, amax)]

    @property
    def duration_s(self) -> float:
        """Length of the slowest axis's move (s)."""
        return max(ax.duration_s for ax in self.axes)

    def sample(self, t: float):
        """Position, velocity and acceleration of every axis at ``t`` (s): three arrays."""
        out = np.array([ax.sample(t) for ax in self.axes])
        return out[:, 0], out[:, 1], out[:, 2]


PROFILES = ('trapezoid', 'scurve')


@dataclass(frozen=True)
class SlewLimits:
    """Per-axis limits of a slew (rad/s, rad/s^2, rad/s^3; jerk only for ``scurve``)."""

    max_velocity_rad_s: float = 0.5
    max_acceleration_rad_s2: float = 0.8
    max_jerk_rad_s3: float = 8.0

    def __post_init__(self):
        require_positive(self, ('max_velocity_rad_s', 'max_acceleration_rad_s2',
                                'max_jerk_rad_s3'), TrajectoryError)


class Slew:
    """Time-synchronized 2-axis slew with online re-targeting, computed by Ruckig.

    ``trapezoid`` uses an unbounded jerk (Ruckig then gives the acceleration-limited,
    trapezoidal-velocity profile: 1 rad at 0.5 rad/s and 0.8 rad/s^2 takes 2.625 s, continuous in
    position and velocity); ``scurve`` bounds the jerk as well (continuous in acceleration).
    :meth:`retarget` starts a new profile from the current reference state (position, velocity
    and acceleration), so a new goal mid-slew keeps the reference continuous.
    """

    def __init__(self, profile: str, limits: SlewLimits, start_position, start_velocity=None,
                 start_acceleration=None):
        require_one_of('trajectory profile', profile, PROFILES, TrajectoryError)
        from ruckig import InputParameter, Ruckig, Trajectory
        self._ruckig, self._trajectory_cls = Ruckig(2), Trajectory
        self._input = InputParameter(2)
        self.profile, self.limits = profile, limits
        p = np.asarray(start_position, dtype=float)
        v = np.zeros(2) if start_velocity is None else np.asarray(start_velocity, dtype=float)
        a = np.zeros(2) if start_acceleration is None else np.asarray(start_acceleration, float)
        self._hold = (p, v, a)
        self._trajectory = None
        self.t0 = 0.0
        self.goal = p

    def set_limits(self, profile: str, limits: SlewLimits) -> None:
        """Profile (one of :data:`PROFILES`) and limits of the next :meth:`retarget`.

        Raises
        ------
        TrajectoryError
            ``profile`` is not one of :data:`PROFILES`.
        """
        require_one_of('trajectory profile', profile, PROFILES, TrajectoryError)
        self.profile, self.limits = profile, limits

    @property
    def duration_s(self) -> float:
        """Length of the current slew (s); 0 before one."""
        return 0.0 if self._trajectory is None else self._trajectory.duration

    def retarget(self, goal, t_s: float) -> float:
        """Slew to ``goal`` (rad, 2 axes) from the reference state at ``t_s``; returns duration."""
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise TrajectoryError(f'goal must be 2 finite values, got {goal.tolist()}')
        p, v, a = self.sample(t_s)
        inp, lim = self._input, self.limits
        inp.current_position, inp.current_velocity, inp.current_acceleration = \
            p.tolist(), v.tolist(), a.tolist()
        inp.target_position, inp.target_velocity, inp.target_acceleration = \
            goal.tolist(), [0.0, 0.0], [0.0, 0.0]
        inp.max_velocity = [lim.max_velocity_rad_s] * 2
        inp.max_acceleration = [lim.max_acceleration_rad_s2] * 2
        jerk = math.inf if self.profile == 'trapezoid' else lim.max_jerk_rad_s3
        inp.max_jerk = [jerk] * 2
        trajectory = self._trajectory_cls(2)
        result = self._ruckig.calculate(inp, trajectory)
        if int(result) < 0:
            raise TrajectoryError(f'Ruckig could not plan the slew ({result})')
        self._trajectory, self.t0, self.goal = trajectory, t_s, goal
        return trajectory.duration

    def sample(self, t_s: float):
        """``(q, qd, qdd)`` of the reference at ``t_s`` (holds the goal after the end)."""
        if self._trajectory is None:
            return tuple(x.copy() for x in self._hold)
        tau = min(max(t_s - self.t0, 0.0), self._trajectory.duration)
        p, v, a = self._trajectory.at_time(tau)
        if t_s - self.t0 >= self._trajectory.duration:
            return np.asarray(p, float), np.zeros(2), np.zeros(2)
        return np.asarray(p, float), np.asarray(v, float), np.asarray(a, float)
