"""The vehicle's flight path: where the base is (ROS-free), for a region of interest.

Profiles (world frame, ENU, z up):

``none``
    the base stays at the origin;
``straight``
    straight and level: ``p(t) = V t [cos h, sin h, 0] + [0, 0, altitude]``;
``orbit``
    a circle of radius ``R`` about ``center`` at ``altitude``, counter-clockwise at speed ``V``:
    ``p(t) = c + R [cos(h + W t), sin(h + W t), 0]`` with ``W = V / R``; its acceleration
    ``-R W^2 [cos, sin, 0]`` (centripetal) enters the moving-base dynamics
    (:func:`gimbal_sim.base_motion.base_state_kernel`), acts on the mass imbalance and is
    measured by the accelerometer.

``attitude`` says how the vehicle flies it: ``level`` (the base attitude stays the
``base_motion`` profile's: a vehicle that holds its heading, as a multirotor can) or
``coordinated`` (an aircraft: it faces along the path, ``psi = h`` straight or
``h + W t + pi/2`` on the orbit, and banks into the turn by ``phi = -atan(V W / g)``, so the
specific force stays on its z axis); the ``base_motion`` profile's attitude is then relative
to that, ``R_WB = Rz(psi) Rx(phi) R_profile``, with the body rate
``omega_B = R_profile^T Rx(phi)^T [0, 0, W] + omega_profile`` and its exact derivative
(:func:`gimbal_sim.base_motion.base_state_kernel`).

The simulator publishes the pose as ``/sim/base_pose`` (the vehicle's navigation solution; no
error model yet).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.jit import jitable

FLIGHT_PATHS = ('none', 'straight', 'orbit')
PATH_ATTITUDES = ('level', 'coordinated')
PATH_NONE, PATH_STRAIGHT, PATH_ORBIT = range(3)


class FlightPathError(ValueError):
    """Invalid flight-path settings (the message says why)."""


@dataclass(frozen=True)
class FlightPathConfig:
    """The node's ``flight_path.*`` parameters.

    Attributes
    ----------
    profile : str
        One of :data:`FLIGHT_PATHS`.
    speed_m_s : float
        Ground speed (m/s).
    altitude_m : float
        Height above the world origin's plane (m).
    radius_m : float
        Orbit radius (m, > 0).
    center_m : tuple (2,)
        Orbit centre ``[x, y]`` (m, world).
    heading_rad : float
        ``straight``: the course (rad, ENU, from east, counter-clockwise); ``orbit``: the
        angle of the start point about the centre.
    pose_rate_hz : float
        Rate of ``/sim/base_pose`` (Hz; must divide the step rate).
    attitude : str
        ``level`` or ``coordinated`` (see the module docstring).
    """

    profile: str = 'none'
    speed_m_s: float = 25.0
    altitude_m: float = 150.0
    radius_m: float = 300.0
    center_m: tuple = (0.0, 0.0)
    heading_rad: float = 0.0
    pose_rate_hz: float = 100.0
    attitude: str = 'level'

    def __post_init__(self):
        if self.attitude not in PATH_ATTITUDES:
            raise FlightPathError(f'flight_path.attitude must be one of {PATH_ATTITUDES}, not '
                                  f'{self.attitude!r}')
        if self.profile not in FLIGHT_PATHS:
            raise FlightPathError(f'flight_path.profile must be one of {FLIGHT_PATHS}, not '
                                  f'{self.profile!r}')
        values = (self.speed_m_s, self.altitude_m, self.radius_m, self.heading_rad,
                  self.pose_rate_hz, *self.center_m)
        if len(self.center_m) != 2 or not all(math.isfinite(v) for v in values):
            raise FlightPathError('flight_path: finite values and a center [x, y] required')
        if self.speed_m_s < 0 or self.radius_m <= 0 or self.pose_rate_hz <= 0:
            raise FlightPathError('flight_path: speed_m_s >= 0, radius_m > 0 and '
                                  'pose_rate_hz > 0 required')

    @property
    def accelerates(self) -> bool:
        """The path moves the base: an acceleration (the orbit's centripetal one) or an
        attitude (a coordinated path)."""
        return (self.profile == 'orbit' and self.speed_m_s > 0) or \
            (self.profile != 'none' and self.attitude == 'coordinated')

    def as_array(self) -> np.ndarray:
        """``[code, speed, altitude, radius, cx, cy, heading, coordinated]``: the kernels'
        argument."""
        return np.array([FLIGHT_PATHS.index(self.profile), self.speed_m_s, self.altitude_m,
                         self.radius_m, self.center_m[0], self.center_m[1], self.heading_rad,
                         float(self.attitude == 'coordinated')], dtype=float)


@jitable
def flight_path_kernel(t: float, path) -> tuple:
    """``(p, v, a)`` of the vehicle at ``t`` (s), each a 3-tuple (m, m/s, m/s^2, world), for
    ``path`` = :meth:`FlightPathConfig.as_array`."""
    code, speed, alt, radius, cx, cy, h = (int(path[0]), path[1], path[2], path[3], path[4],
                                           path[5], path[6])
    if code == PATH_STRAIGHT:
        c, s = math.cos(h), math.sin(h)
        return ((speed * t * c, speed * t * s, alt), (speed * c, speed * s, 0.0),
                (0.0, 0.0, 0.0))
    if code == PATH_ORBIT:
        w = speed / radius
        a = h + w * t
        c, s = math.cos(a), math.sin(a)
        return ((cx + radius * c, cy + radius * s, alt), (-speed * s, speed * c, 0.0),
                (-speed * w * c, -speed * w * s, 0.0))
    return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)


@jitable
def path_attitude_kernel(t: float, path, gravity_m_s2: float) -> tuple:
    """``(psi, phi, W)`` of a coordinated path at ``t``: heading (rad, ENU), bank (rad, about
    the body x axis) and yaw rate (rad/s); zeros for a level one."""
    code = int(path[0])
    if path[7] == 0.0 or code == PATH_NONE:
        return 0.0, 0.0, 0.0
    if code == PATH_STRAIGHT:
        return path[6], 0.0, 0.0
    w = path[1] / path[3]
    return path[6] + w * t + 0.5 * math.pi, -math.atan(path[1] * w / gravity_m_s2), w
