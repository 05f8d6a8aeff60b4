"""Slotine-Li adaptive control, paper eq. (34)-(43), in sign-consistent form."""
from __future__ import annotations

import numpy as np

from gimbal_model.dynamics import (NONNEGATIVE_PARAMETERS, PARAMETER_NAMES, POSITIVE_PARAMETERS,
                                   parameter_vector, regressor)

from .base import ControlLaw, ControlOutput
from .config import AdaptiveConfig, CommonConfig

#: Smallest value the inertia-like parameters may take under projection (kg m^2).
MIN_INERTIA_KGM2 = 1e-4


def parameter_box(nominal: np.ndarray, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Projection box ``(lower, upper)`` around the nominal parameters (see AdaptiveConfig)."""
    lower = nominal - ratio * np.maximum(np.abs(nominal), 1e-3)
    upper = nominal + ratio * np.maximum(np.abs(nominal), 1e-3)
    pos = list(POSITIVE_PARAMETERS)
    lower[pos] = np.maximum(nominal[pos] / ratio, MIN_INERTIA_KGM2)
    upper[pos] = nominal[pos] * ratio
    fr = list(NONNEGATIVE_PARAMETERS)
    lower[fr] = 0.0
    upper[fr] = ratio * nominal[fr] + 0.02
    return lower, upper


class AdaptiveLaw(ControlLaw):
    """Slotine-Li adaptive computed torque.

    With ``e = q - q_d`` (the paper's signs are inconsistent; this is the stable form):

    - reference rates ``q_dot_r = qd_d - Lambda e``, ``q_ddot_r = qdd_d - Lambda e_dot``;
    - sliding variable ``s = q_dot - q_dot_r = e_dot + Lambda e``;
    - torque ``tau = Y(q, q_dot, q_dot_r, q_ddot_r) pi_hat - K_D s`` (eq. (37)-(38));
    - adaptation ``pi_hat_dot = -Gamma Y^T s``, ``Gamma = K_m^-1`` (eq. (43)), followed by
      projection onto a box around the nominal model (:func:`parameter_box`: inertias positive
      and within a factor ``bound_ratio``, friction non-negative).

    Along the closed loop ``V = 1/2 s^T D s + e^T Lambda K_D e + 1/2 pi_tilde^T K_m pi_tilde``
    (eq. (40)) has ``V_dot = -e_dot^T K_D e_dot - e^T Lambda K_D Lambda e <= 0`` (eq. (41)).
    ``pi`` is the base-parameter vector of :func:`gimbal_model.dynamics.parameter_vector`.
    """

    name = 'adaptive'
    extra_names = tuple('pi_hat.' + n for n in PARAMETER_NAMES)

    def __init__(self, nominal, common: CommonConfig, adaptive: AdaptiveConfig):
        super().__init__(nominal, common)
        self.adaptive = adaptive
        self.gamma = 1.0 / adaptive.km
        self.pi_initial = parameter_vector(nominal)
        self.pi_hat = self.pi_initial.copy()
        self._gravity_base = self.model.gravity_base
        self._y = np.zeros((2, len(PARAMETER_NAMES)))
        self._lower, self._upper = parameter_box(self.pi_initial, adaptive.bound_ratio)

    def reset(self) -> None:
        self.pi_hat[:] = self.pi_initial

    def sliding_variable(self, state, reference) -> np.ndarray:
        """``s = (q_dot - qd_d) + Lambda (q - q_d)`` (rad/s)."""
        return (np.asarray(state[1]) - reference[1]) + self.adaptive.lambda_ * \
            (np.asarray(state[0]) - reference[0])

    def compute(self, state, reference, dt) -> ControlOutput:
        q, qd = np.asarray(state[0], dtype=float), np.asarray(state[1], dtype=float)
        q_d, qd_d, qdd_d = (np.asarray(r, dtype=float) for r in reference)
        lam = self.adaptive.lambda_
        e_max = self.common.max_position_error_rad
        e, e_dot = np.clip(q - q_d, -e_max, e_max), qd - qd_d
        qd_r = qd_d - lam * e
        qdd_r = qdd_d - lam * e_dot
        s = qd - qd_r
        y = regressor(q, qd, qd_r, qdd_r, self._gravity_base,
                      self.common.friction_smoothing_rad_s, out=self._y)
        tau_raw = y @ self.pi_hat - self.adaptive.kd * s
        tau, saturated = self._saturate(tau_raw)
        if dt > 0.0:
            self.pi_hat -= dt * self.gamma * (y.T @ s)
            np.clip(self.pi_hat, self._lower, self._upper, out=self.pi_hat)
        return ControlOutput(tau, saturated, -e, -e_dot, self.pi_hat.copy())
