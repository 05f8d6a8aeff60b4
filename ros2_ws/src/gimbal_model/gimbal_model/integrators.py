"""Fixed-step integrators, separate from the plants they integrate.

The plant is ``f(t, x, u, params) -> x_dot``. Both integrators also run inside numba-compiled
loops (:mod:`gimbal_model.jit`) when ``f`` is a compiled function; there the parameters must
travel as ``params``, since compiled code has no closures.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .jit import jitable

Derivative = Callable[..., np.ndarray]


@jitable
def rk4_step(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, dt: float,
             params=None) -> np.ndarray:
    """One classical RK4 step of ``x_dot = f(t, x, u, params)`` with ``u`` held (zero-order hold).

    Parameters
    ----------
    f : callable
        ``f(t, x, u, params) -> x_dot``.
    t : float
        Time at the start of the step (s).
    x : ndarray
        State at ``t``.
    u : ndarray
        Input, constant over the step.
    dt : float
        Step (s), > 0.
    params : optional
        Passed through to ``f`` (default ``None``).
    """
    k1 = f(t, x, u, params)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, u, params)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, u, params)
    k4 = f(t + dt, x + dt * k3, u, params)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_zoh(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, dt: float,
                  substeps: int = 1, params=None) -> np.ndarray:
    """Advance ``x`` by ``dt`` in ``substeps`` RK4 steps with ``u`` held (one control period)."""
    if substeps < 1:
        raise ValueError(f'substeps must be >= 1, got {substeps}')
    return integrate_zoh_unchecked(f, t, x, u, dt, substeps, params)


@jitable
def integrate_zoh_unchecked(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, dt: float,
                            substeps: int, params=None) -> np.ndarray:
    """:func:`integrate_zoh` for ``substeps >= 1`` (the compiled form)."""
    h = dt / substeps
    for i in range(substeps):
        x = rk4_step(f, t + i * h, x, u, h, params)
    return x
