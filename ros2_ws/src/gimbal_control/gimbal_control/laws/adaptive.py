"""Slotine-Li adaptive control, paper eq. (34)-(43)."""
from __future__ import annotations

import numpy as np

from gimbal_model.dynamics import (NONNEGATIVE_PARAMETERS, PARAMETER_NAMES, POSITIVE_PARAMETERS,
                                   parameter_vector)
from gimbal_model.jit import kernel

from .base import ControlLaw, ControlOutput, as_vector, typed_entry
from .config import AdaptiveConfig, CommonConfig
from .kernels import OUT_SIZE, AdaptiveArgs, adaptive_kernel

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

    Written with ``e = q - q_d = -q~`` and ``s = -sigma`` (the paper's ``q~ = q_d - q``,
    ``sigma = q_dot_r - q_dot``; the same law, ``tests/test_paper_claims.py``):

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
        self.gamma = np.asarray(1.0 / adaptive.km, dtype=float)
        self.pi_initial = parameter_vector(nominal)
        self.pi_hat = self.pi_initial.copy()
        self._gravity_base = self.model.gravity_base
        self._y = np.zeros((2, len(PARAMETER_NAMES)))
        self._out = np.zeros(OUT_SIZE)
        self._kernel = kernel(adaptive_kernel)
        self._args = None  # kernel_args(), built once: frozen settings, state arrays in place
        self._lower, self._upper = parameter_box(self.pi_initial, adaptive.bound_ratio)

    def reset(self) -> None:
        """Return ``pi_hat`` to the nominal parameter vector (the adaptation starts over)."""
        self.pi_hat[:] = self.pi_initial

    def kernel_args(self) -> AdaptiveArgs:
        """Settings and state arrays of :func:`adaptive_kernel`."""
        a, c = self.adaptive, self.common
        return AdaptiveArgs(a.lambda_, a.kd, float(c.max_position_error_rad), c.torque_limit_nm,
                            float(c.friction_smoothing_rad_s), self._gravity_base, self.gamma,
                            self.pi_hat, self._lower, self._upper, self._y)

    def _build_args(self) -> AdaptiveArgs:
        self._args = self.kernel_args()
        self._kernel = typed_entry(adaptive_kernel, (), (self._args, self._out))
        return self._args

    def compute(self, state, reference, dt) -> ControlOutput:
        """Slotine-Li torque ``tau = Y pi_hat - K_D s`` (eq. (37)-(38)) and one adaptation step.

        ``pi_hat`` is integrated over ``dt`` with ``pi_hat_dot = -K_m^-1 Y^T s`` (eq. (43)), then
        projected onto :func:`parameter_box`; ``extra`` holds the updated ``pi_hat``
        (:attr:`extra_names`). Arguments as :meth:`ControlLaw.compute`.
        """
        q_d, qd_d, qdd_d = reference
        out = self._out
        self._kernel(as_vector(state[0]), as_vector(state[1]), as_vector(q_d), as_vector(qd_d),
                     as_vector(qdd_d), float(dt), self._args or self._build_args(), out)
        return self._output(out, self.pi_hat.copy())
