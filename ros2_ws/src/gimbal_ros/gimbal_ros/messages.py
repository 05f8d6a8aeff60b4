"""Standard-message conversions with validation (labelled layouts, joint states, IMU)."""
from __future__ import annotations

import math
import time

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from gimbal_model.checks import all_finite, any_exceeds
from gimbal_model.params import JOINT_NAMES  # noqa: E402  (the one definition)


class MessageError(ValueError):
    """A received message is malformed; the message says why."""


def layout(*dims: tuple[str, int]) -> MultiArrayLayout:
    """Row-major layout with labelled dimensions, e.g.
    ``('order:q,qd,qdd', 3), ('joint:..', 2)``."""
    out = MultiArrayLayout()
    stride = int(np.prod([n for _, n in dims])) if dims else 0
    for label, size in dims:
        out.dim.append(MultiArrayDimension(label=label, size=size, stride=stride))
        stride //= size
    return out


JOINT_DIM = ('joint:' + ','.join(JOINT_NAMES), 2)
TORQUE_LAYOUT = layout(JOINT_DIM)
REFERENCE_LAYOUT = layout(('order:q,qd,qdd', 3), JOINT_DIM)
TARGET_LAYOUT = layout(('axis:azimuth,elevation', 2))
#: A target with the time it is to take effect: ``[az, el, stamp_s]`` (rad, rad, s on the
#: loop's clock; Float64MultiArray has no header), for ``los_stabilizer``'s ``command_timing``
#: ``at_stamp``.
TIMED_TARGET_LABEL = 'field:azimuth,elevation,stamp_s'
TIMED_TARGET_LAYOUT = layout((TIMED_TARGET_LABEL, 3))


def is_timed_target(msg) -> bool:
    """Whether a Float64MultiArray (rclpy's, or a bag reader's of the same fields) is a timed
    target: 3 values under the one dimension labelled :data:`TIMED_TARGET_LABEL`."""
    dims = msg.layout.dim
    return len(msg.data) == 3 and len(dims) == 1 and dims[0].label == TIMED_TARGET_LABEL


def float_array(values, msg_layout: MultiArrayLayout) -> Float64MultiArray:
    """A Float64MultiArray of ``values`` with the layout ``msg_layout``."""
    msg = Float64MultiArray()
    msg.layout = msg_layout
    msg.data = [float(v) for v in values]
    return msg


def labelled_array(names, values) -> Float64MultiArray:
    """A 1-D array whose single dimension's label lists every field name."""
    return float_array(values, layout(('field:' + ','.join(names), len(names))))


def finite_array(msg: Float64MultiArray, n: int, what: str) -> np.ndarray:
    """``msg.data`` as an (n,) array, or :class:`MessageError` (wrong length, NaN/Inf)."""
    data = np.asarray(msg.data, dtype=float)
    if data.shape != (n,):
        raise MessageError(f'{what}: expected {n} values, got {data.size}')
    if not all_finite(data):
        raise MessageError(f'{what}: values must be finite, got {data.tolist()}')
    return data


def bounded(values: np.ndarray, limit: float, what: str) -> np.ndarray:
    """``values`` unchanged, or :class:`MessageError` if any magnitude exceeds ``limit``."""
    if any_exceeds(values, limit):
        raise MessageError(f'{what}: implausible magnitude {np.abs(values).max():.3g} '
                           f'(limit {limit:g})')
    return values


#: Plausibility limits of received quantities (SI units): anything beyond is a corrupt message.
MAX_ANGLE_RAD = 100.0
MAX_RATE_RAD_S = 1000.0
MAX_ACCELERATION_RAD_S2 = 1e5


def parse_joint_state(msg, *, need_velocity: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``(q, q_dot)`` ordered (azimuth, elevation) from a JointState, by name; validates."""
    names = list(msg.name)
    if len(names) != len(set(names)):
        raise MessageError(f'joint_states: duplicate joint names {names}')
    try:
        idx = [names.index(n) for n in JOINT_NAMES]
    except ValueError:
        raise MessageError(f'joint_states: need joints {JOINT_NAMES}, got {names}') from None
    if len(msg.position) != len(names) or (need_velocity and len(msg.velocity) != len(names)):
        raise MessageError(f'joint_states: {len(names)} names but {len(msg.position)} positions '
                           f'and {len(msg.velocity)} velocities')
    q = np.array([msg.position[i] for i in idx], dtype=float)
    qd = np.array([msg.velocity[i] for i in idx], dtype=float) if need_velocity else np.zeros(2)
    if not all_finite(q, qd):
        raise MessageError(f'joint_states: non-finite values q={q.tolist()} qd={qd.tolist()}')
    bounded(q, MAX_ANGLE_RAD, 'joint_states position')
    bounded(qd, MAX_RATE_RAD_S, 'joint_states velocity')
    return q, qd


def quaternion_matrix(o, what: str = 'base_imu') -> np.ndarray:
    """Rotation matrix of a ``geometry_msgs/Quaternion``; :class:`MessageError` for a zero or
    NaN one."""
    from gimbal_model import rotations
    try:
        return rotations.quaternion_matrix(o.x, o.y, o.z, o.w)
    except ValueError as exc:
        raise MessageError(f'{what}: {exc}') from None


def vector3(v, what: str, limit: float) -> np.ndarray:
    """A finite ``geometry_msgs/Vector3`` within ``limit`` as an array; :class:`MessageError`
    otherwise."""
    out = np.array([v.x, v.y, v.z], dtype=float)
    if not all_finite(out):
        raise MessageError(f'{what}: non-finite {out.tolist()}')
    return bounded(out, limit, what)


def stamp_to_s(stamp) -> float:
    """Time (s) of a ``builtin_interfaces/Time``."""
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_to_ns(stamp) -> int:
    """Exact integer form of a stamp (ns), for matching messages of the same instant."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def s_to_stamp(t_s: float, stamp) -> None:
    """Write the time ``t_s`` (s) into ``stamp`` (:func:`s_to_ns`, split into sec, nanosec)."""
    stamp.sec, stamp.nanosec = divmod(s_to_ns(t_s), 1_000_000_000)


def s_to_ns(t_s: float) -> int:
    """Stamp (ns) of a time in s: whole seconds, and the fraction rounded to 1 ns (capped below
    the next second, so that the seconds are never rounded up)."""
    sec = math.floor(t_s)
    return int(sec) * 1_000_000_000 + min(int(round((t_s - sec) * 1e9)), 999_999_999)


class Throttle:
    """Log at most once per ``period_s`` of wall time per key (rclpy's throttle needs a clock
    that moves; in lockstep sim time may stand still)."""

    def __init__(self, logger, period_s: float = 1.0):
        self.logger, self.period, self.last, self.counts = logger, period_s, {}, {}

    def warn(self, key: str, text: str) -> None:
        """Log ``text`` as a warning unless ``key`` was logged less than a period ago; every
        call is counted, and the count is in the next line logged."""
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        if now - self.last.get(key, -1e9) >= self.period:
            suffix = f' ({self.counts[key]} so far)' if self.counts[key] > 1 else ''
            self.logger.warning(text + suffix)
            self.last[key] = now


def message_class(type_name: str):
    """The Python message class of a ROS 2 type name (``sensor_msgs/msg/Imu``); ImportError or
    AttributeError where that package or type is not installed."""
    pkg, _, name = type_name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[name])
    return getattr(module, name)
