"""Finite, magnitude and choice checks: per-step forms, and the invariant checks of the config
dataclasses.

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


def frozen_array(value, shape, name: str, error: type[Exception], *, broadcast: bool = False,
                 positive: bool = False, nonnegative: bool = False,
                 allow_inf: bool = False) -> np.ndarray:
    """A read-only float copy of ``value`` in ``shape``, checked: the array fields of the
    config dataclasses.

    Parameters
    ----------
    value : array_like
        The numbers (any nesting with ``prod(shape)`` of them; a scalar with ``broadcast``).
    shape : int or tuple of int
        The shape of the result.
    name : str
        The field, for the message.
    error : type of Exception
        Raised with ``"<name>: expected <n> values, got <m>"``, ``"<name>: values must be
        finite, got [...]"`` or ``"<name>: values must be > 0 (>= 0), got [...]"``.
    broadcast : bool
        Accept one number for every element.
    positive, nonnegative : bool
        Require every element > 0, or >= 0.
    allow_inf : bool
        Accept ``+inf`` elements (e.g. an adaptation gain that freezes a parameter).

    Returns
    -------
    numpy.ndarray
        A new array (``value`` itself is never frozen), not writeable.
    """
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    size = int(np.prod(shape))
    arr = np.array(value, dtype=float)
    if broadcast and arr.size == 1:
        arr = np.full(shape, float(arr.reshape(-1)[0]))
    if arr.size != size:
        raise error(f'{name}: expected {size} values, got {arr.size}')
    arr = arr.reshape(shape)
    if not (np.isfinite(arr) | (allow_inf & (arr == np.inf))).all():
        raise error(f'{name}: values must be finite, got {arr.tolist()}')
    if positive and (arr <= 0).any():
        raise error(f'{name}: values must be > 0, got {arr.tolist()}')
    if nonnegative and (arr < 0).any():
        raise error(f'{name}: values must be >= 0, got {arr.tolist()}')
    arr.setflags(write=False)
    return arr


def require_one_of(name: str, value, choices, error: type[Exception], *,
                   hint: str = '') -> None:
    """Check that ``value`` is one of ``choices``: the check of every string setting with choices.

    Parameters
    ----------
    name : str
        What the value is, for the message: a field or parameter name with its namespace, e.g.
        ``'imu.grade'``.
    value : object
        The value to check.
    choices : tuple
        The accepted values.
    error : type of Exception
        Raised when ``value`` is not one of them, with ``"<name> must be one of <choices>, got
        <value>"`` and the ``hint``.
    hint : str
        Added to the message, e.g. what else is accepted.
    """
    if value not in choices:
        raise error(f'{name} must be one of {tuple(choices)}, got {value!r}{hint}')


def require_positive(config, names, error: type[Exception], *, allow_zero: bool = False,
                     prefix: str = '') -> None:
    """Check that the named scalar fields of ``config`` are finite and > 0 (>= 0).

    The invariant check that the frozen config dataclasses make in ``__post_init__``.

    Parameters
    ----------
    config : object
        A config dataclass (any object with the named attributes).
    names : iterable of str
        The fields to check, in the order their errors are reported.
    error : type of Exception
        Raised for the first field that fails, with ``"<prefix><name> must be finite and > 0,
        got <value>"`` (``>= 0`` with ``allow_zero``).
    allow_zero : bool
        Accept 0 (a field where 0 means "off").
    prefix : str
        Put before the field's name in the message: the parameter namespace, e.g. ``'cable.'``.
    """
    for name in names:
        v = getattr(config, name)
        if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
            raise error(f'{prefix}{name} must be finite and {">=" if allow_zero else ">"} 0, '
                        f'got {v}')


def require_finite_values(config, names, count: int, error: type[Exception], *, labels: str,
                          prefix: str = '') -> None:
    """Check that the named sequence fields of ``config`` hold ``count`` finite numbers each.

    Parameters
    ----------
    config : object
        A config dataclass (any object with the named attributes).
    names : iterable of str
        The fields to check.
    count : int
        How many values each field holds.
    error : type of Exception
        Raised for the first field that fails, with ``"<prefix><name> needs <count> finite values
        <labels>, got [...]"``.
    labels : str
        What the values are, for the message, e.g. ``'[roll, pitch, yaw] (rad)'``.
    prefix : str
        Put before the field's name in the message: the parameter namespace.
    """
    for name in names:
        v = getattr(config, name)
        if len(v) != count or not all(map(math.isfinite, v)):
            raise error(f'{prefix}{name} needs {count} finite values {labels}, got {list(v)}')
