"""Per-step kernels of the inner-loop laws (plain Python from the law classes, compiled inside
the offline loop :mod:`gimbal_loop.compiled_loop`). The classes in this package hold the
state arrays and validated settings and call these; the equations live only here.

Every kernel writes its result into ``out`` (float64, :data:`OUT_SIZE`) at the ``OUT_*``
offsets: torque after saturation (N m), saturation flags (1.0/0.0), the error the law reports
and its rate, and the robust term ``w`` with ``|G^T Q zeta|`` (zero for the other laws).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from gimbal_model.dynamics import mass_matrix_entries, nonlinear_kernel, regressor_into
from gimbal_model.jit import jitable

OUT_TAU, OUT_SAT, OUT_E, OUT_EDOT, OUT_W, OUT_NORM = 0, 2, 4, 6, 8, 10
OUT_SIZE = 11


class ComputedTorqueArgs(NamedTuple):
    """Settings and state of :func:`computed_torque_kernel` (numba takes named tuples).

    Gains ``kp``, ``kd``, ``ki`` (2,) (1/s^2, 1/s, 1/s^3); ``max_error_rad``; ``torque_limit_nm``
    (2,); ``friction_smoothing_rad_s``; ``gravity_base`` (3,) (m/s^2, base frame); state
    ``integral``, ``last_saturated``, ``last_tau`` (2,), updated in place; the robust term:
    ``robust`` (on/off), ``gtq`` (2, 6) ``G^T Q``, ``rho``, ``epsilon``, and
    ``use_constant_mass`` with ``d_const`` (2, 2).
    """

    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    max_error_rad: float
    torque_limit_nm: np.ndarray
    friction_smoothing_rad_s: float
    gravity_base: np.ndarray
    integral: np.ndarray
    last_saturated: np.ndarray
    last_tau: np.ndarray
    robust: bool
    gtq: np.ndarray
    rho: float
    epsilon: float
    use_constant_mass: bool
    d_const: np.ndarray


class AdaptiveArgs(NamedTuple):
    """Settings and state of :func:`adaptive_kernel`: ``lam`` and ``kd`` (2,) (1/s, N m s/rad),
    ``max_error_rad``, ``torque_limit_nm`` (2,), ``friction_smoothing_rad_s``, ``gravity_base``
    (3,), ``gamma`` (16,) = 1/K_m, the adapted ``pi_hat`` (16,) and its box ``lower``/``upper``,
    and the regressor buffer ``y`` (2, 16); ``pi_hat`` and ``y`` are updated in place."""

    lam: np.ndarray
    kd: np.ndarray
    max_error_rad: float
    torque_limit_nm: np.ndarray
    friction_smoothing_rad_s: float
    gravity_base: np.ndarray
    gamma: np.ndarray
    pi_hat: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    y: np.ndarray


@jitable
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jitable
def _saturate_into(tau_raw, torque_limit, out) -> None:
    for i in range(2):
        lim = torque_limit[i]
        out[OUT_SAT + i] = 1.0 if abs(tau_raw[i]) >= lim else 0.0
        out[OUT_TAU + i] = min(max(tau_raw[i], -lim), lim)


@jitable
def computed_torque_kernel(m, q, qd, q_d, qd_d, qdd_d, dt: float, args, out) -> None:
    """Computed torque with PID (eq. (6)-(10)) and, if ``robust``, the Lyapunov term (eq. (25)).

    ``e = clip(q_d - q, +-e_max)``, ``e_dot = qd_d - q_dot``; the integral advances by ``e dt``
    except on axes saturated last step in the direction ``e`` pushes, or whose raw error
    exceeds the clamp (conditional integration). Then

        y = qdd_d + K_D e_dot + K_P e + K_I int e  (+ w),   tau = D_hat(q) y + N_hat(q, q_dot),

    ``w = rho z / max(|z|, epsilon)``, ``z = G^T Q zeta``, ``zeta = [e, e_dot, int e]``
    (eq. (33a)/(33b)); ``D_hat`` is the nominal ``D(q)`` or ``d_const`` (eq. (14)).
    ``args`` is a :class:`ComputedTorqueArgs`; its ``integral``, ``last_saturated`` and
    ``last_tau`` (2,) are updated in place.
    """
    kp, kd, ki, e_max = args.kp, args.kd, args.ki, args.max_error_rad
    integral, last_saturated, last_tau = args.integral, args.last_saturated, args.last_tau
    gtq, rho, eps = args.gtq, args.rho, args.epsilon
    e = np.empty(2)
    e_dot = np.empty(2)
    for i in range(2):
        raw = q_d[i] - q[i]
        e[i] = min(max(raw, -e_max), e_max)
        e_dot[i] = qd_d[i] - qd[i]
        winding = (last_saturated[i] != 0.0 and _sign(e[i]) == _sign(last_tau[i])) or \
            abs(raw) > e_max
        if not winding:
            integral[i] += e[i] * dt
    y = np.empty(2)
    for i in range(2):
        y[i] = qdd_d[i] + kd[i] * e_dot[i] + kp[i] * e[i] + ki[i] * integral[i]
    w0, w1, norm = 0.0, 0.0, 0.0
    if args.robust:
        z0 = (gtq[0, 0] * e[0] + gtq[0, 1] * e[1] + gtq[0, 2] * e_dot[0] + gtq[0, 3] * e_dot[1]
              + gtq[0, 4] * integral[0] + gtq[0, 5] * integral[1])
        z1 = (gtq[1, 0] * e[0] + gtq[1, 1] * e[1] + gtq[1, 2] * e_dot[0] + gtq[1, 3] * e_dot[1]
              + gtq[1, 4] * integral[0] + gtq[1, 5] * integral[1])
        norm = math.hypot(z0, z1)
        gain = rho / norm if norm >= eps else rho / eps
        w0, w1 = z0 * gain, z1 * gain
        y[0] += w0
        y[1] += w1
    if args.use_constant_mass:
        d_const = args.d_const
        d11, d12, d22 = d_const[0, 0], d_const[0, 1], d_const[1, 1]
    else:
        d11, d12, d22 = mass_matrix_entries(m, q[1])
    bias = nonlinear_kernel(m, q, qd, args.friction_smoothing_rad_s, args.gravity_base)
    tau_raw = np.array([d11 * y[0] + d12 * y[1] + bias[0], d12 * y[0] + d22 * y[1] + bias[1]])
    _saturate_into(tau_raw, args.torque_limit_nm, out)
    for i in range(2):
        last_saturated[i] = out[OUT_SAT + i]
        last_tau[i] = tau_raw[i]
        out[OUT_E + i] = e[i]
        out[OUT_EDOT + i] = e_dot[i]
    out[OUT_W], out[OUT_W + 1], out[OUT_NORM] = w0, w1, norm


@jitable
def adaptive_kernel(q, qd, q_d, qd_d, qdd_d, dt: float, args, out) -> None:
    """Slotine-Li adaptive torque and one adaptation step (eq. (34)-(43); ``e = -q~``,
    ``s = -sigma``).

    ``e = clip(q - q_d, +-e_max)``, ``q_dot_r = qd_d - Lambda e``, ``q_ddot_r = qdd_d - Lambda
    e_dot``, ``s = q_dot - q_dot_r``; ``tau = Y(q, q_dot, q_dot_r, q_ddot_r) pi_hat - K_D s``;
    for ``dt > 0``: ``pi_hat -= dt Gamma Y^T s`` then projection on ``[lower, upper]``.
    ``pi_hat`` (16,) and the regressor buffer ``y`` (2, 16) are updated in place; the reported
    error is ``q_d - q`` (the sign the other laws use). ``args``: an :class:`AdaptiveArgs`.
    """
    lam, kd, e_max, pi_hat, y = args.lam, args.kd, args.max_error_rad, args.pi_hat, args.y
    e = np.empty(2)
    e_dot = np.empty(2)
    qd_r = np.empty(2)
    qdd_r = np.empty(2)
    s = np.empty(2)
    for i in range(2):
        e[i] = min(max(q[i] - q_d[i], -e_max), e_max)
        e_dot[i] = qd[i] - qd_d[i]
        qd_r[i] = qd_d[i] - lam[i] * e[i]
        qdd_r[i] = qdd_d[i] - lam[i] * e_dot[i]
        s[i] = qd[i] - qd_r[i]
    regressor_into(q, qd, qd_r, qdd_r, args.gravity_base, args.friction_smoothing_rad_s, y)
    tau_raw = y @ pi_hat - kd * s
    _saturate_into(tau_raw, args.torque_limit_nm, out)
    if dt > 0.0:
        pi_hat -= dt * args.gamma * (y.T @ s)
        pi_hat[:] = np.minimum(np.maximum(pi_hat, args.lower), args.upper)
    for i in range(2):
        out[OUT_E + i] = -e[i]
        out[OUT_EDOT + i] = -e_dot[i]
    out[OUT_W], out[OUT_W + 1], out[OUT_NORM] = 0.0, 0.0, 0.0
