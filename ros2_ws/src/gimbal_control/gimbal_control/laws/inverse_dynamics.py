"""Computed-torque (inverse dynamics) PID baseline, paper eq. (6)-(9)."""
from __future__ import annotations

from .base import ComputedTorqueLaw, ControlOutput


class InverseDynamicsLaw(ComputedTorqueLaw):
    """``tau = D_hat(q) y + N_hat(q, q_dot)``, ``y = qdd_d + K_D e_dot + K_P e + K_I int e``.

    With a perfect model this linearizes the loop to ``e_ddot + K_D e_dot + K_P e + K_I int e = 0``
    (eq. (9)); with model error the residual ``Gamma`` of eq. (20) drives the error.
    """

    name = 'inverse_dynamics'
    extra_names = ('int_e_az', 'int_e_el')

    def compute(self, state, reference, dt) -> ControlOutput:
        """Computed-torque PID ``tau = D_hat(q) y + N_hat(q, q_dot)`` (eq. (6)-(8)); ``extra``
        holds the error integral. Arguments as :meth:`ControlLaw.compute`.
        """
        return self._output(self._step(state, reference, dt), self.integral.copy())
