"""Slew trajectories in joint or LOS-angle space: trapezoidal velocity and jerk-limited (Ruckig).

Each trajectory is sampled with ``sample(t) -> (position, velocity, acceleration)`` (per-axis
arrays, rad, rad/s, rad/s^2), ``t`` in seconds since the trajectory's start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
        d, v, a = abs(self.distance_rad), self.max_velocity_rad_s, self.max_acceleration_rad_s2
        return min(v, math.sqrt(d * a))

    @property
    def accel_time_s(self) -> float:
        return self.peak_velocity_rad_s / self.max_acceleration_rad_s2

    @property
    def duration_s(self) -> float:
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
        return max(ax.duration_s for ax in self.axes)

    def sample(self, t: float):
        out = np.array([ax.sample(t) for ax in self.axes])
        return out[:, 0], out[:, 1], out[:, 2]
