"""Finite and magnitude checks for the per-step code paths.

``np.all(np.isfinite(v))`` costs about 2-5 us on a 2- or 3-vector (the ``np.all`` dispatcher,
a temporary array and a reduction); a step of the composed stack makes about 25 such checks.
For the short 1-D arrays of a step these pure-Python forms return the same answer in about
0.3-0.6 us; other shapes go through numpy's methods (no dispatcher).
"""
from __future__ import annotations

import math

import numpy as np

#: 1-D arrays up to this length are checked element by element in Python.
_SHORT = 16


def all_finite(*values) -> bool:
    """True if every element of every argument (arrays or sequences of numbers) is finite.

    Same answer as ``all(np.all(np.isfinite(v)) for v in values)``.
    """
    for v in values:
        if isinstance(v, np.ndarray):
            if v.ndim == 1 and v.size <= _SHORT:
                if not all(map(math.isfinite, v.tolist())):
                    return False
            elif not np.isfinite(v).all():
                return False
        elif not all(map(math.isfinite, v)):
            return False
    return True


def any_exceeds(values, limit: float) -> bool:
    """True if any ``|value| > limit``; a NaN exceeds nothing (as ``np.any(np.abs(v) > limit)``).
    """
    if isinstance(values, np.ndarray):
        if values.ndim != 1 or values.size > _SHORT:
            return bool((np.abs(values) > limit).any())
        values = values.tolist()
    return any(abs(x) > limit for x in values)
