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
def cross3(a, b) -> np.ndarray:
    """Cross product ``a x b`` of two length-3 vectors (same frame for both)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@jitable
def angle_between(u, v) -> float:
    """Angle (rad) between two 3-vectors, ``atan2(|u x v|, u . v)`` (accurate near 0 and pi)."""
    c = cross3(u, v)
    dot = float(u[0]) * float(v[0]) + float(u[1]) * float(v[1]) + float(u[2]) * float(v[2])
    return math.atan2(math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), dot)


@jitable
def mat3_vec(r, v) -> np.ndarray:
    """``r @ v`` for a 3x3 matrix and a 3-vector (scalar form for the kernels)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[i, 0] * v[0] + r[i, 1] * v[1] + r[i, 2] * v[2]
    return out


@jitable
def mat3t_vec(r, v) -> np.ndarray:
    """``r.T @ v`` for a 3x3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[0, i] * v[0] + r[1, i] * v[1] + r[2, i] * v[2]
    return out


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
