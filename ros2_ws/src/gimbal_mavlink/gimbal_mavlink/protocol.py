"""MAVLink gimbal protocol v2 on the stack's gimbal manager, without ROS: frame conversions,
who is in control, what each accepted message asks of the stack, and what the status
messages report.

Frames. MAVLink: earth NED (x north, y east, z down), bodies FRD (x forward, y right, z down);
its *vehicle frame* is earth rotated by the vehicle's heading. ROS (REP 103): earth ENU
(``world``), bodies FLU. ``R_ENU_NED`` and ``R_FLU_FRD`` are the only conversions:
a MAVLink attitude ``R_NED_FRD`` of the camera is ``R_ENU_FLU = R_ENU_NED R_NED_FRD R_FRD_FLU``
in ROS; a MAVLink body rate ``(x, y, z)`` is ``(x, -y, -z)`` in FLU. The LOS is the camera's
x axis in both.

Control (DO_GIMBAL_MANAGER_CONFIGURE): until a primary control is configured every sender is
accepted; once one is, only the primary and the secondary control (e.g. a pilot's station
beside the autopilot or ground station) are: commands and setpoints from any other system are
denied (COMMAND_ACK DENIED, or ignored for the setpoint messages, which have no
acknowledgement) until the primary is released (``-3``).

Manual control (GIMBAL_MANAGER_SET_MANUAL_CONTROL, a stick's unitless -1..1): angles scale to
pitch +-90 deg and yaw +-180 deg, rates to +-``manual_max_rate_rad_s``; NaN leaves a value
unset, as in GIMBAL_MANAGER_SET_PITCHYAW.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav
from scipy.spatial.transform import Rotation

from los_stabilizer.pointing import heading_rad, los_attitude_xyzw, ned_yaw_pitch_to_az_polar

R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_FLU_FRD = np.diag([1.0, -1.0, -1.0])
#: WGS-84 semi-major axis and first eccentricity squared (the local tangent plane of an ROI).
WGS84_A_M, WGS84_E2 = 6378137.0, 6.69437999014e-3

F = mav  # the flag and command constants (GIMBAL_MANAGER_FLAGS_*, MAV_CMD_*, MAV_RESULT_*)
#: What this gimbal manager can do (GIMBAL_MANAGER_INFORMATION.cap_flags): a yaw-over-pitch
#: gimbal with no roll axis, lock and follow on both axes, neutral and retract, pointing at a
#: global location, yaw in the earth frame.
CAP_FLAGS = (F.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK
             | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_FOLLOW
             | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK
             | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_NEUTRAL
             | F.GIMBAL_MANAGER_CAP_FLAGS_HAS_RETRACT
             | F.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL
             | F.GIMBAL_MANAGER_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME)


def yaw_frame(flags: int) -> str:
    """The ROS frame of a setpoint's yaw: ``world`` (earth) for YAW_IN_EARTH_FRAME, or for
    YAW_LOCK without YAW_IN_VEHICLE_FRAME; else ``base_link`` (the vehicle frame)."""
    if flags & F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME:
        return 'world'
    if flags & F.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME:
        return 'base_link'
    return 'world' if flags & F.GIMBAL_MANAGER_FLAGS_YAW_LOCK else 'base_link'


def ros_quaternion_of_ned(q_wxyz) -> np.ndarray:
    """A MAVLink attitude (``[w, x, y, z]``, FRD in NED or in the vehicle frame) as the ROS
    quaternion ``[x, y, z, w]`` of the same camera frame (FLU in ENU, or in the vehicle's
    level FLU frame)."""
    w, x, y, z = (float(v) for v in q_wxyz)
    r_ned_frd = Rotation.from_quat([x, y, z, w]).as_matrix()
    return Rotation.from_matrix(R_ENU_NED @ r_ned_frd @ R_FLU_FRD).as_quat()


def ros_vehicle_quaternion_of_frd(q_wxyz) -> np.ndarray:
    """A MAVLink attitude in the vehicle frame (FRD about a level, heading-aligned frame) as
    the ROS quaternion ``[x, y, z, w]`` in the level FLU heading frame."""
    w, x, y, z = (float(v) for v in q_wxyz)
    r = Rotation.from_quat([x, y, z, w]).as_matrix()
    return Rotation.from_matrix(R_FLU_FRD @ r @ R_FLU_FRD).as_quat()


def ned_quaternion_of_ros(rotation_enu_flu) -> tuple[float, float, float, float]:
    """The MAVLink ``[w, x, y, z]`` of a ROS camera attitude ``R_ENU_FLU``."""
    x, y, z, w = Rotation.from_matrix(R_ENU_NED.T @ np.asarray(rotation_enu_flu) @
                                      R_FLU_FRD.T).as_quat()
    return float(w), float(x), float(y), float(z)


def frd_rates_to_flu(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A MAVLink body rate (FRD) in FLU: ``(x, -y, -z)`` (NaN stays NaN)."""
    return x, -y, -z


def pitch_yaw_quaternion(pitch_rad: float, yaw_rad: float, frame: str) -> np.ndarray:
    """GIMBAL_MANAGER_SET_PITCHYAW's angles (pitch up positive; yaw from north clockwise in
    the earth frame, from the vehicle's nose clockwise in the vehicle frame) as the ROS LOS
    quaternion in ``frame`` (``world``: ENU; ``base_link``: the level heading frame, x the
    nose)."""
    if frame == 'world':
        az, polar = ned_yaw_pitch_to_az_polar(yaw_rad, pitch_rad)
    else:  # vehicle frame: from the nose (x), clockwise = towards -y in FLU
        az, polar = -yaw_rad, math.pi / 2 - pitch_rad
    return np.array(los_attitude_xyzw(az, polar))


def geodetic_to_enu(lat_deg: float, lon_deg: float, alt_m: float, origin) -> np.ndarray:
    """A WGS-84 position in the local ENU tangent frame at ``origin = (lat0, lon0, alt0)``
    (deg, deg, m): the meridian and prime-vertical radii at ``lat0`` (a flat-earth
    approximation, within 0.1 % over a few km)."""
    lat0, lon0, alt0 = origin
    phi = math.radians(lat0)
    s2 = math.sin(phi) ** 2
    r_n = WGS84_A_M / math.sqrt(1 - WGS84_E2 * s2)
    r_m = r_n * (1 - WGS84_E2) / (1 - WGS84_E2 * s2)
    north = math.radians(lat_deg - lat0) * (r_m + alt0)
    east = math.radians(lon_deg - lon0) * (r_n + alt0) * math.cos(phi)
    return np.array([east, north, alt_m - alt0])


@dataclass(frozen=True)
class Action:
    """What a MAVLink message asks of the stack: ``kind`` ``attitude`` (``value`` a ROS
    quaternion xyzw), ``rate`` (FLU rates), ``roi`` (an ENU point or None), ``pose``
    (``neutral``/``retract``), with the ROS ``frame`` of the command."""

    kind: str
    value: object
    frame: str = ''


class GimbalManagerProtocol:
    """Primary control and the translation of accepted messages into :class:`Action` s."""

    def __init__(self, home_lat_lon_alt=(0.0, 0.0, 0.0), manual_max_rate_rad_s: float = 0.5):
        self.primary = None    # (sysid, compid) or None
        self.secondary = None  # (sysid, compid) or None
        self.home = tuple(home_lat_lon_alt)
        self.manual_max_rate_rad_s = float(manual_max_rate_rad_s)

    def in_control(self, sender) -> bool:
        """Whether ``sender`` (sysid, compid) may command: no primary yet, or the primary or
        the secondary control."""
        return self.primary is None or tuple(sender) in (self.primary, self.secondary)

    def configure(self, sender, sysid_primary: float, compid_primary: float,
                  sysid_secondary: float = -1.0, compid_secondary: float = -1.0) -> int:
        """DO_GIMBAL_MANAGER_CONFIGURE: for the primary (params 1, 2) and the secondary control
        (params 3, 4) each, ``-1`` leave, ``-2`` the sender, ``-3`` release, else that system.
        Both are checked before either changes. Returns the MAV_RESULT."""
        if not self.in_control(sender):
            return F.MAV_RESULT_DENIED
        keep = object()
        new = []
        for sysid, compid, old in ((sysid_primary, compid_primary, self.primary),
                                   (sysid_secondary, compid_secondary, self.secondary)):
            s = int(sysid)
            if s == -1:
                new.append(old)
            elif s == -3:
                new.append(None)
            elif s == -2:
                new.append(tuple(sender))
            elif s >= 0:
                new.append((s, int(compid)))
            else:
                new.append(keep)
        if keep in new:
            return F.MAV_RESULT_DENIED
        self.primary, self.secondary = new
        return F.MAV_RESULT_ACCEPTED

    def set_attitude(self, flags: int, q_wxyz, rates_frd) -> list[Action]:
        """GIMBAL_MANAGER_SET_ATTITUDE: the attitude (NaN quaternion: the rates)."""
        pose = self._pose(flags)
        if pose:
            return pose
        frame = yaw_frame(flags)
        if all(math.isnan(v) for v in q_wxyz):
            return [Action('rate', frd_rates_to_flu(*rates_frd), frame)]
        q = ros_quaternion_of_ned(q_wxyz) if frame == 'world' else \
            ros_vehicle_quaternion_of_frd(q_wxyz)
        return [Action('attitude', q, frame)]

    def set_pitch_yaw(self, flags: int, pitch: float, yaw: float, pitch_rate: float,
                      yaw_rate: float) -> list[Action]:
        """GIMBAL_MANAGER_SET_PITCHYAW / DO_GIMBAL_MANAGER_PITCHYAW (rad, rad/s): the angles,
        or the rates if both angles are NaN. One angle NaN is refused (ValueError)."""
        pose = self._pose(flags)
        if pose:
            return pose
        frame = yaw_frame(flags)
        if math.isnan(pitch) and math.isnan(yaw):
            return [Action('rate', (math.nan, -pitch_rate, -yaw_rate), frame)]
        if math.isnan(pitch) or math.isnan(yaw):
            raise ValueError('pitch and yaw must both be set, or both NaN (rate control)')
        return [Action('attitude', pitch_yaw_quaternion(pitch, yaw, frame), frame)]

    def manual_control(self, flags: int, pitch: float, yaw: float, pitch_rate: float,
                       yaw_rate: float) -> list[Action]:
        """GIMBAL_MANAGER_SET_MANUAL_CONTROL (unitless -1..1, NaN unset): :meth:`set_pitch_yaw`
        of pitch x 90 deg, yaw x 180 deg and the rates x ``manual_max_rate_rad_s``. A value
        outside -1..1 is refused (ValueError)."""
        for name, v in (('pitch', pitch), ('yaw', yaw), ('pitch_rate', pitch_rate),
                        ('yaw_rate', yaw_rate)):
            if not (math.isnan(v) or -1.0 <= v <= 1.0):
                raise ValueError(f'manual control {name} must be in -1..1 or NaN, got {v}')
        r = self.manual_max_rate_rad_s
        return self.set_pitch_yaw(flags, pitch * (0.5 * math.pi), yaw * math.pi,
                                  pitch_rate * r, yaw_rate * r)

    def roi_location(self, lat_deg: float, lon_deg: float, alt_m: float) -> list[Action]:
        """DO_SET_ROI_LOCATION: the point in the stack's world frame (ENU about ``home``)."""
        if not all(math.isfinite(v) for v in (lat_deg, lon_deg, alt_m)):
            raise ValueError('ROI location needs finite latitude, longitude and altitude')
        return [Action('roi', geodetic_to_enu(lat_deg, lon_deg, alt_m, self.home), 'world')]

    @staticmethod
    def roi_none() -> list[Action]:
        """DO_SET_ROI_NONE: end the region of interest (the setpoint is then held where it is)."""
        return [Action('roi', None, 'world')]

    @staticmethod
    def _pose(flags: int) -> list[Action]:
        if flags & F.GIMBAL_MANAGER_FLAGS_RETRACT:
            return [Action('pose', 'retract')]
        if flags & F.GIMBAL_MANAGER_FLAGS_NEUTRAL:
            return [Action('pose', 'neutral')]
        return []


def manager_flags(status: dict) -> int:
    """GIMBAL_MANAGER_STATUS.flags from the stack's ``/gimbal/status`` values."""
    flags = 0
    if status.get('yaw') == 'lock' or status.get('frame') == 'world':
        flags |= F.GIMBAL_MANAGER_FLAGS_YAW_LOCK | F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME
    else:
        flags |= F.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME
    if status.get('pitch', 'lock') == 'lock' or status.get('frame') in ('world', 'heading'):
        flags |= F.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    if status.get('mode') == 'neutral':
        flags |= F.GIMBAL_MANAGER_FLAGS_NEUTRAL
    if status.get('mode') == 'retract':
        flags |= F.GIMBAL_MANAGER_FLAGS_RETRACT
    return flags


def device_attitude(rotation_world_from_base, rotation_world_from_camera):
    """GIMBAL_DEVICE_ATTITUDE_STATUS's ``q`` (earth frame, NED/FRD) and ``delta_yaw`` (the
    LOS yaw relative to the vehicle heading, rad, clockwise positive) of a camera attitude
    ``R_W_cam`` (ROS, ENU/FLU) on a base ``R_WB``."""
    q = ned_quaternion_of_ros(rotation_world_from_camera)
    los = np.asarray(rotation_world_from_camera)[:, 0]
    heading = heading_rad(rotation_world_from_base)
    los_az = math.atan2(los[1], los[0])
    delta = -(los_az - heading)  # ENU counter-clockwise -> NED clockwise
    return q, math.atan2(math.sin(delta), math.cos(delta))


def pitch_yaw_of_ned_quaternion(q_wxyz) -> tuple[float, float]:
    """``(pitch, yaw)`` (rad; pitch up positive, yaw from north clockwise) of the LOS (the x
    axis) of a MAVLink attitude."""
    w, x, y, z = q_wxyz
    los = Rotation.from_quat([x, y, z, w]).as_matrix()[:, 0]  # in NED
    return math.asin(max(-1.0, min(1.0, -los[2]))), math.atan2(los[1], los[0])
