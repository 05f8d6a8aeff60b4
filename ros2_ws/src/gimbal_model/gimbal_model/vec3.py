"""Small 3-vector helpers for the per-step code paths.

``numpy.cross`` costs about 30 us per call on 3-vectors (axis normalization and ``moveaxis``
for the general N-d case); at 1 kHz with several calls per step it was the largest single cost
of the offline closed loop. These scalar forms give the same result for 1-D length-3 inputs.
"""
from __future__ import annotations

import math

import numpy as np


def cross3(a, b) -> np.ndarray:
    """Cross product ``a x b`` of two length-3 vectors (same frame for both)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def angle_between(u, v) -> float:
    """Angle (rad) between two 3-vectors, ``atan2(|u x v|, u . v)`` (accurate near 0 and pi)."""
    c = cross3(u, v)
    return math.atan2(math.sqrt(float(c @ c)), float(np.dot(u, v)))


def angles_between(u, v) -> np.ndarray:
    """Row-wise :func:`angle_between` of (N, 3) arrays (the bag analysis)."""
    cross = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(cross, np.sum(np.asarray(u) * np.asarray(v), axis=-1))
