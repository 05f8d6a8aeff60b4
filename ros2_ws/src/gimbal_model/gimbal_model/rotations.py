"""Rotation matrix <-> unit quaternion ``(x, y, z, w)`` (the ROS message order).

Used by the truth model (free-flyer root attitude), the simulator (IMU messages), the stabilizer
(IMU attitude) and the bag analysis (vectorized). Written here instead of calling
``pinocchio.Quaternion``, whose binding leaked about 76 bytes per call (measured: +7.6 MB per
100 000 calls, 600 bytes per simulator step).
"""
from __future__ import annotations

import math

import numpy as np

from .jit import jitable


def quaternion_xyzw(r) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of the rotation matrix ``r`` (Shepperd's method, w >= 0
    when the trace is positive)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s,
                0.25 * s)
    i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (r[j, i] + r[i, j]) / s
    q[k] = (r[k, i] + r[i, k]) / s
    q[3] = (r[k, j] - r[j, k]) / s
    return q[0], q[1], q[2], q[3]


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of the quaternion ``(x, y, z, w)``, normalized first.

    Raises
    ------
    ValueError
        For a non-finite or (near) zero quaternion.
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 1e-6):
        raise ValueError(f'invalid quaternion {[x, y, z, w]}')
    x, y, z, w = x / n, y / n, z / n, w / n
    # Scalar form of quaternion_matrices (the vectorized one costs ~20x more for one matrix).
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_matrices(q) -> np.ndarray:
    """(N, 4) quaternions ``[x, y, z, w]`` -> (N, 3, 3) rotation matrices (normalized first)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


@jitable
def euler_zyx_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``."""
    out = np.empty((3, 3))
    euler_zyx_into(out, roll, pitch, yaw)
    return out


@jitable
def euler_zyx_into(out, roll: float, pitch: float, yaw: float) -> None:
    """:func:`euler_zyx_matrix` written into the (3, 3) array ``out`` (no allocation)."""
    zyx_from_trig_into(out, math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                       math.cos(yaw), math.sin(yaw))


@jitable
def zyx_from_trig_into(out, cr: float, sr: float, cp: float, sp: float, cy: float,
                       sy: float) -> None:
    """:func:`euler_zyx_into` from the cosines and sines of roll, pitch and yaw (for callers
    that need them too)."""
    out[0, 0], out[0, 1], out[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    out[1, 0], out[1, 1], out[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    out[2, 0], out[2, 1], out[2, 2] = -sp, cp * sr, cp * cr
