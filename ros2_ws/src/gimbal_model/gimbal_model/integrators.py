"""Fixed-step integrators, separate from the plants they integrate."""
from __future__ import annotations

from typing import Callable

import numpy as np

Derivative = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def rk4_step(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta 4 step of ``x_dot = f(t, x, u)`` with ``u`` held (zero-order hold).

    Parameters
    ----------
    f : callable
        ``f(t, x, u) -> x_dot``.
    t : float
        Time at the start of the step (s).
    x : ndarray
        State at ``t``.
    u : ndarray
        Input, constant over the step.
    dt : float
        Step (s), > 0.
    """
    k1 = f(t, x, u)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, u)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, u)
    k4 = f(t + dt, x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_zoh(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, dt: float,
                  substeps: int = 1) -> np.ndarray:
    """Advance ``x`` by ``dt`` in ``substeps`` RK4 steps with ``u`` held (one control period)."""
    if substeps < 1:
        raise ValueError(f'substeps must be >= 1, got {substeps}')
    h = dt / substeps
    for i in range(substeps):
        x = rk4_step(f, t + i * h, x, u, h)
    return x
