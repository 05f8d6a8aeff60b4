"""Small 3-vector helpers for the per-step code paths.

``numpy.cross`` costs about 30 us per call on 3-vectors (axis normalization and ``moveaxis``
for the general N-d case); at 1 kHz with several calls per step it was the largest single cost
of the offline closed loop. These scalar forms give the same result for 1-D length-3 inputs.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import jitable


@jitable
def cross_tuple(a0, a1, a2, b0, b1, b2) -> tuple:
    """``a x b`` on scalars, as a tuple (no allocation in compiled code)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@jitable
def mat3_vec_tuple(r, x, y, z) -> tuple:
    """``r @ [x, y, z]`` for a 3x3 matrix, as a tuple."""
    return (r[0, 0] * x + r[0, 1] * y + r[0, 2] * z, r[1, 0] * x + r[1, 1] * y + r[1, 2] * z,
            r[2, 0] * x + r[2, 1] * y + r[2, 2] * z)


@jitable
def mat3t_vec_tuple(r, x, y, z) -> tuple:
    """``r.T @ [x, y, z]`` for a 3x3 matrix, as a tuple."""
    return (r[0, 0] * x + r[1, 0] * y + r[2, 0] * z, r[0, 1] * x + r[1, 1] * y + r[2, 1] * z,
            r[0, 2] * x + r[1, 2] * y + r[2, 2] * z)


@jitable
def cross3(a, b) -> np.ndarray:
    """Cross product ``a x b`` of two length-3 vectors (same frame for both)."""
    return np.array(cross_tuple(float(a[0]), float(a[1]), float(a[2]),
                                float(b[0]), float(b[1]), float(b[2])))


@jitable
def angle_between(u, v) -> float:
    """Angle (rad) between two 3-vectors, ``atan2(|u x v|, u . v)`` (accurate near 0 and pi)."""
    c = cross3(u, v)
    dot = float(u[0]) * float(v[0]) + float(u[1]) * float(v[1]) + float(u[2]) * float(v[2])
    return math.atan2(math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), dot)


@jitable
def mat3_vec(r, v) -> np.ndarray:
    """``r @ v`` for a 3x3 matrix and a 3-vector (scalar form for the kernels)."""
    return np.array(mat3_vec_tuple(r, v[0], v[1], v[2]))


@jitable
def mat3t_vec(r, v) -> np.ndarray:
    """``r.T @ v`` for a 3x3 matrix and a 3-vector."""
    return np.array(mat3t_vec_tuple(r, v[0], v[1], v[2]))


@jitable
def mat3_mat3_tuple(a, b) -> tuple:
    """``a @ b`` for two 3x3 matrices given as row-major 9-tuples, as a 9-tuple."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@jitable
def mat3_from_tuple(r) -> np.ndarray:
    """The 3x3 array of a row-major 9-tuple."""
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = r[0], r[1], r[2]
    out[1, 0], out[1, 1], out[1, 2] = r[3], r[4], r[5]
    out[2, 0], out[2, 1], out[2, 2] = r[6], r[7], r[8]
    return out


@jitable
def mat9_vec_tuple(r, x, y, z) -> tuple:
    """``r @ [x, y, z]`` for a row-major 9-tuple ``r``, as a tuple."""
    return (r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z,
            r[6] * x + r[7] * y + r[8] * z)


@jitable
def mat9t_vec_tuple(r, x, y, z) -> tuple:
    """``r.T @ [x, y, z]`` for a row-major 9-tuple ``r``, as a tuple."""
    return (r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z,
            r[2] * x + r[5] * y + r[8] * z)


@jitable
def mat3_mat3(a, b) -> np.ndarray:
    """``a @ b`` for two 3x3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


def angles_between(u, v) -> np.ndarray:
    """Row-wise :func:`angle_between` of (N, 3) arrays (the bag analysis)."""
    cross = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(cross, np.sum(np.asarray(u) * np.asarray(v), axis=-1))
