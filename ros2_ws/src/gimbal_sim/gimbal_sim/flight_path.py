"""The vehicle's flight path: where the base is (ROS-free), for a region of interest.

Profiles (world frame, ENU, z up):

``none``
    the base stays at the origin;
``straight``
    straight and level: ``p(t) = V t [cos h, sin h, 0] + [0, 0, altitude]``;
``orbit``
    a circle of radius ``R`` about ``center`` at ``altitude`` at speed ``V``, counter-clockwise
    (``direction: ccw``) or clockwise (``cw``): ``p(t) = c + R [cos(h + W t), sin(h + W t), 0]``
    with ``W = V / R`` or ``-V / R``; its acceleration ``-R W^2 [cos, sin, 0]`` (centripetal)
    enters the moving-base dynamics (:func:`gimbal_sim.base_motion.base_state_kernel`), acts on
    the mass imbalance and is measured by the accelerometer.

With ``heave_amplitude_m`` ``A > 0`` the vehicle also climbs and descends, ``z += A sin(2 pi t /
T)`` (``T`` ``heave_period_s``), its vertical acceleration ``-A (2 pi / T)^2 sin(2 pi t / T)``
changing the specific force along the body z axis (the attitude does not pitch with it): the
manoeuvre that lets an INS tell a body-fixed tilt from an accelerometer bias, which a level
coordinated turn, whose specific force stays on the body z axis at one magnitude, cannot.

``attitude`` says how the vehicle flies it: ``level`` (the base attitude stays the
``base_motion`` profile's: a vehicle that holds its heading, as a multirotor can) or
``coordinated`` (an aircraft: it faces along the path, ``psi = h`` straight or ``h + W t +-
pi/2`` on the orbit (``+`` counter-clockwise), and banks into the turn by ``phi = -atan(V W /
g)``, so the specific force stays on its z axis); the ``base_motion`` profile's attitude is
then relative to that, ``R_WB = Rz(psi) Rx(phi) R_profile``, with the body rate
``omega_B = R_profile^T Rx(phi)^T [0, 0, W] + omega_profile`` and its exact derivative
(:func:`gimbal_sim.base_motion.base_state_kernel`).

The simulator publishes the pose as ``/sim/base_pose`` (the vehicle's navigation solution; no
error model yet).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_one_of, require_positive
from gimbal_model.jit import jitable

FLIGHT_PATHS = ('none', 'straight', 'orbit')
#: ``orbit`` directions: counter-clockwise (a left turn) or clockwise, seen from above.
ORBIT_DIRECTIONS = ('ccw', 'cw')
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
    direction : str
        ``orbit``: one of :data:`ORBIT_DIRECTIONS`.
    heave_amplitude_m, heave_period_s : float
        A vertical oscillation of the path (m, >= 0; s, > 0; module docstring); 0 = level.
    """

    profile: str = 'none'
    speed_m_s: float = 25.0
    altitude_m: float = 150.0
    radius_m: float = 300.0
    center_m: tuple = (0.0, 0.0)
    heading_rad: float = 0.0
    pose_rate_hz: float = 100.0
    attitude: str = 'level'
    direction: str = 'ccw'
    heave_amplitude_m: float = 0.0
    heave_period_s: float = 12.0

    def __post_init__(self):
        require_one_of('flight_path.attitude', self.attitude, PATH_ATTITUDES, FlightPathError)
        require_one_of('flight_path.direction', self.direction, ORBIT_DIRECTIONS,
                       FlightPathError)
        require_positive(self, ('speed_m_s', 'heave_amplitude_m'), FlightPathError,
                         allow_zero=True, prefix='flight_path.')
        require_positive(self, ('radius_m', 'pose_rate_hz', 'heave_period_s'), FlightPathError,
                         prefix='flight_path.')
        require_one_of('flight_path.profile', self.profile, FLIGHT_PATHS, FlightPathError)
        values = (self.altitude_m, self.heading_rad, *self.center_m)   # the rest: above
        if len(self.center_m) != 2 or not all(math.isfinite(v) for v in values):
            raise FlightPathError('flight_path: finite values and a center [x, y] required')

    @property
    def accelerates(self) -> bool:
        """The path moves the base: an acceleration (the orbit's centripetal one) or an
        attitude (a coordinated path)."""
        return (self.profile == 'orbit' and self.speed_m_s > 0) or \
            (self.profile != 'none' and (self.attitude == 'coordinated'
                                         or self.heave_amplitude_m > 0))

    @property
    def turn_rate_rad_s(self) -> float:
        """``W`` of an orbit (rad/s, about world z: > 0 counter-clockwise); 0 otherwise."""
        if self.profile != 'orbit':
            return 0.0
        return (1.0 if self.direction == 'ccw' else -1.0) * self.speed_m_s / self.radius_m

    def reversed_orbit_at(self, t_s: float) -> 'FlightPathConfig':
        """The orbit of the same radius, speed and altitude the other way round, through this
        orbit's position at ``t_s`` with its velocity there (the two make a figure-eight): its
        centre ``c + 2 R [cos a, sin a]`` and start angle ``a + pi + W t_s``, ``a = h + W t_s``
        this orbit's angle at ``t_s``.

        Raises
        ------
        FlightPathError
            This path is not an orbit.
        """
        if self.profile != 'orbit':
            raise FlightPathError('a reversed orbit needs flight_path.profile orbit, not '
                                  f'{self.profile!r}')
        w = self.turn_rate_rad_s
        a = self.heading_rad + w * t_s
        center = (self.center_m[0] + 2 * self.radius_m * math.cos(a),
                  self.center_m[1] + 2 * self.radius_m * math.sin(a))
        return dataclasses.replace(self, center_m=center, heading_rad=a + math.pi + w * t_s,
                                   direction='cw' if self.direction == 'ccw' else 'ccw')

    def as_array(self) -> np.ndarray:
        """``[code, speed, altitude, radius, cx, cy, heading, coordinated, W, A, 2 pi / T]``:
        the kernels' argument (``W`` :attr:`turn_rate_rad_s`, ``A`` and ``T`` the heave)."""
        return np.array([FLIGHT_PATHS.index(self.profile), self.speed_m_s, self.altitude_m,
                         self.radius_m, self.center_m[0], self.center_m[1], self.heading_rad,
                         float(self.attitude == 'coordinated'), self.turn_rate_rad_s,
                         self.heave_amplitude_m, 2 * math.pi / self.heave_period_s],
                        dtype=float)


@jitable
def flight_path_kernel(t: float, path) -> tuple:
    """``(p, v, a)`` of the vehicle at ``t`` (s), each a 3-tuple (m, m/s, m/s^2, world), for
    ``path`` = :meth:`FlightPathConfig.as_array`."""
    code, speed, alt, radius, cx, cy, h = (int(path[0]), path[1], path[2], path[3], path[4],
                                           path[5], path[6])
    if code == PATH_NONE:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    z, vz, az = alt, 0.0, 0.0
    if path[9] != 0.0:   # the heave
        om = path[10]
        sn = math.sin(om * t)
        z, vz, az = alt + path[9] * sn, path[9] * om * math.cos(om * t), -path[9] * om * om * sn
    if code == PATH_STRAIGHT:
        c, s = math.cos(h), math.sin(h)
        return ((speed * t * c, speed * t * s, z), (speed * c, speed * s, vz), (0.0, 0.0, az))
    w = path[8]
    a = h + w * t
    c, s = math.cos(a), math.sin(a)
    return ((cx + radius * c, cy + radius * s, z), (-radius * w * s, radius * w * c, vz),
            (-radius * w * w * c, -radius * w * w * s, az))


@jitable
def path_attitude_kernel(t: float, path, gravity_m_s2: float) -> tuple:
    """``(psi, phi, W)`` of a coordinated path at ``t``: heading (rad, ENU), bank (rad, about
    the body x axis) and yaw rate (rad/s); zeros for a level one."""
    code = int(path[0])
    if path[7] == 0.0 or code == PATH_NONE:
        return 0.0, 0.0, 0.0
    if code == PATH_STRAIGHT:
        return path[6], 0.0, 0.0
    w = path[8]
    quarter = 0.5 * math.pi if w >= 0.0 else -0.5 * math.pi
    return path[6] + w * t + quarter, -math.atan(path[1] * w / gravity_m_s2), w
