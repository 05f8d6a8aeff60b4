"""The interface every inner-loop law implements, and the shared computed-torque machinery."""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from gimbal_model.dynamics import ClosedFormDynamics
from gimbal_model.params import GimbalParams

from .config import CommonConfig


@dataclass
class ControlOutput:
    """Result of one control step.

    Attributes
    ----------
    torque_nm : ndarray (2,)
        Commanded torque after saturation (N m).
    saturated : ndarray (2,) of bool
        Which axes hit the torque limit.
    error_rad : ndarray (2,)
        Tracking error ``q_d - q`` (rad).
    error_rate_rad_s : ndarray (2,)
        ``qd_d - q_dot`` (rad/s).
    extra : ndarray
        Law-specific state (``w`` of the robust law, ``pi_hat`` of the adaptive law, ...), named
        by the law's :attr:`ControlLaw.extra_names`.
    """

    torque_nm: np.ndarray
    saturated: np.ndarray
    error_rad: np.ndarray
    error_rate_rad_s: np.ndarray
    extra: np.ndarray


class ControlLaw(abc.ABC):
    """One inner-loop torque law: ``reset()`` and ``compute(state, reference, dt)``.

    ``state = (q, q_dot)`` (rad, rad/s), ``reference = (q_d, qd_d, qdd_d)`` (rad, rad/s, rad/s^2),
    ``dt`` the time since the previous call (s). Laws are ROS-free and allocate little per step.
    """

    #: Registry name (the ``controller`` parameter value).
    name: str = ''
    #: Names of the entries of :attr:`ControlOutput.extra`.
    extra_names: tuple[str, ...] = ()

    def __init__(self, nominal: GimbalParams, common: CommonConfig):
        self.nominal = nominal
        self.common = common
        self.model = ClosedFormDynamics(nominal)

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget all internal state (integrals, adapted parameters return to the nominal)."""

    @abc.abstractmethod
    def compute(self, state, reference, dt: float) -> ControlOutput:
        """Torque for ``state`` tracking ``reference``; ``dt`` (s) >= 0 since the last call."""

    def _saturate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        limit = self.common.torque_limit_nm
        saturated = np.abs(tau) >= limit
        return np.clip(tau, -limit, limit), saturated

    def _friction_compensation(self, qd) -> np.ndarray:
        """Nominal friction with the law's own smooth sign (N m)."""
        p = self.nominal
        return p.coulomb_friction_nm * np.tanh(np.asarray(qd) / self.common.friction_smoothing_rad_s) \
            + p.viscous_friction_nm_s_rad * np.asarray(qd)

    def nominal_bias(self, q, qd) -> np.ndarray:
        """``N_hat(q, q_dot) = C_hat q_dot + F_hat + g_hat`` of the nominal model (eq. (10))."""
        m = self.model
        return m.coriolis_matrix(q, qd) @ qd + self._friction_compensation(qd) + m.gravity_torque(q)


class ComputedTorqueLaw(ControlLaw):
    """Shared part of eq. (6)-(10)/(25): ``tau = D_hat(q) y + N_hat``, ``y`` a PID on ``e = q_d - q``.

    The position error is clamped to ``max_position_error_rad``. The error integral uses
    conditional integration (anti-windup): an axis whose torque is saturated does not integrate
    an error that would push it further into saturation, nor an error beyond the clamp.
    """

    def __init__(self, nominal, common, gains):
        super().__init__(nominal, common)
        self.gains = gains
        self.integral = np.zeros(2)
        self._last_saturated = np.zeros(2, dtype=bool)
        self._last_tau = np.zeros(2)

    def reset(self) -> None:
        self.integral[:] = 0.0
        self._last_saturated[:] = False
        self._last_tau[:] = 0.0

    def _errors(self, state, reference, dt):
        q, qd = np.asarray(state[0], dtype=float), np.asarray(state[1], dtype=float)
        q_d, qd_d, qdd_d = (np.asarray(r, dtype=float) for r in reference)
        e_max = self.common.max_position_error_rad
        raw = q_d - q
        e = np.clip(raw, -e_max, e_max)
        e_dot = qd_d - qd
        # Conditional integration: freeze axes saturated in the direction the error pushes, and
        # axes whose error is clamped (a large upset is not an offset to integrate away).
        winding = (self._last_saturated & (np.sign(e) == np.sign(self._last_tau))) | \
            (np.abs(raw) > e_max)
        self.integral += np.where(winding, 0.0, e * dt)
        return q, qd, qdd_d, e, e_dot

    def mass_matrix_estimate(self, q) -> np.ndarray:
        return self.model.mass_matrix(q)

    def _finish(self, q, qd, y, e, e_dot, extra) -> ControlOutput:
        tau_raw = self.mass_matrix_estimate(q) @ y + self.nominal_bias(q, qd)
        tau, saturated = self._saturate(tau_raw)
        self._last_saturated = saturated
        self._last_tau = tau_raw
        return ControlOutput(tau, saturated, e, e_dot, extra)

    def pid_acceleration(self, qdd_d, e, e_dot) -> np.ndarray:
        g = self.gains
        return qdd_d + g.kd * e_dot + g.kp * e + g.ki * self.integral
