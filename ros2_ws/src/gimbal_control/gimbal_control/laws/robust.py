"""Robust inverse dynamics control, paper eq. (10)-(33)."""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from .base import ComputedTorqueLaw, ControlOutput
from .config import CommonConfig, PidGains, RobustConfig
from .kernels import OUT_NORM, OUT_W


def lyapunov_q(gains: PidGains, p_scale: float) -> np.ndarray:
    """``Q`` solving ``H^T Q + Q H = -P`` with ``P = p_scale I`` (eq. (31)), symmetric PD.

    ``zeta = [e_az, e_el, e_dot_az, e_dot_el, int_az, int_el]``. With the paper's gains and
    ``P = I`` this reproduces the ``Q`` printed in section 6 (the text's ``P = diag(10)`` would
    give ten times that matrix).
    """
    gains.require_hurwitz()
    h = gains.h_matrix
    q = solve_continuous_lyapunov(h.T, -p_scale * np.eye(6))
    return 0.5 * (q + q.T)


def constant_mass_estimate(model, n_grid: int = 721) -> tuple[np.ndarray, float]:
    """``D_hat = 2 / (d_min + d_max) I`` of eq. (14) and the bound ``a`` of eq. (16).

    ``d_min``, ``d_max`` bound ``|D^-1(q)|``'s eigenvalues over a grid of the elevation angle (D
    does not depend on azimuth). Returns ``(D_hat, a)`` with ``a = (d_max - d_min) / (d_max +
    d_min) < 1`` (the paper's eq. (16) has a typo in the denominator).
    """
    eig = np.array([np.linalg.eigvalsh(np.linalg.inv(model.mass_matrix([0.0, t])))
                    for t in np.linspace(-math.pi, math.pi, n_grid)])
    d_min, d_max = float(eig.min()), float(eig.max())
    return 2.0 / (d_min + d_max) * np.eye(2), (d_max - d_min) / (d_max + d_min)


class RobustLaw(ComputedTorqueLaw):
    """``tau = D_hat y + N_hat`` with ``y = qdd_d + K_D e_dot + K_P e + K_I int e + w`` (eq. (25)).

    ``w = rho z / |z|`` for ``|z| >= epsilon`` and ``rho z / epsilon`` inside the boundary layer
    (eq. (33a)/(33b)), ``z = G^T Q zeta``, ``zeta = [e, e_dot, int e]``. With
    ``V = zeta^T Q zeta`` this gives ``V_dot = -zeta^T P zeta + 2 z^T (Gamma - w) < 0`` whenever
    ``rho >= |Gamma|`` and ``|z| >= epsilon`` (eq. (32)).
    """

    name = 'robust'
    extra_names = ('w_az', 'w_el', 'gtqz_norm', 'int_e_az', 'int_e_el')

    def __init__(self, nominal, common: CommonConfig, gains: PidGains, robust: RobustConfig):
        super().__init__(nominal, common, gains)
        self.robust = robust
        self.q_matrix = lyapunov_q(gains, robust.p_scale)
        # G^T Q: the rows of Q that belong to e_dot (G = [0; I; 0]).
        self._gtq = self.q_matrix[2:4, :].copy()
        self._rho, self._eps = float(robust.rho), float(robust.epsilon)
        # Eq. (14): a constant D_hat (the bound a of eq. (16) is not used by the law).
        self._d_const = (constant_mass_estimate(self.model)[0]
                         if robust.mass_matrix_estimate == 'constant' else None)

    def robust_kernel_args(self) -> tuple:
        """The kernel's robust-term arguments: enabled, ``G^T Q`` (2x6), ``rho``, ``epsilon``,
        whether ``D_hat`` is the constant of eq. (14), and that ``D_hat`` (else ``I``, unused).
        """
        const = self._d_const is not None
        return (True, self._gtq, self._rho, self._eps, const,
                self._d_const if const else np.eye(2))

    def compute(self, state, reference, dt) -> ControlOutput:
        """Robust inverse-dynamics torque (eq. (25)) with the robustifying term ``w`` of eq. (33);
        ``extra`` holds ``w``, ``|G^T Q zeta|`` and the error integral (:attr:`extra_names`).
        Arguments as :meth:`ControlLaw.compute`.
        """
        out = self._step(state, reference, dt)
        extra = np.array([out[OUT_W], out[OUT_W + 1], out[OUT_NORM], self.integral[0],
                          self.integral[1]])
        return self._output(out, extra)
