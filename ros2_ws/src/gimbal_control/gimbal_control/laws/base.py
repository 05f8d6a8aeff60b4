"""The interface every inner-loop law implements, and the shared computed-torque machinery."""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from gimbal_model.dynamics import ClosedFormDynamics
from gimbal_model.jit import fixed_type_kernel, kernel
from gimbal_model.params import GimbalParams

from .config import CommonConfig
from .kernels import (OUT_E, OUT_EDOT, OUT_SAT, OUT_SIZE, OUT_TAU, ComputedTorqueArgs,
                      computed_torque_kernel)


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

    def set_gravity_base(self, gravity_base_m_s2) -> None:
        """The gravity vector the model compensates from now on (m/s^2, base frame; default
        ``[0, 0, -g]``, the upright base): :mod:`gimbal_control.gravity`. Written in place into
        the array the kernels read."""
        self.model.gravity_base[:] = gravity_base_m_s2

    @abc.abstractmethod
    def compute(self, state, reference, dt: float) -> ControlOutput:
        """Torque for ``state`` tracking ``reference``, and the law's state advanced by ``dt``.

        Parameters
        ----------
        state : tuple of array_like (2,)
            ``(q, q_dot)``: joint angles (rad) and rates (rad/s), as measured.
        reference : tuple of array_like (2,)
            ``(q_d, qd_d, qdd_d)`` (rad, rad/s, rad/s^2).
        dt : float
            Time since the previous call (s), >= 0; 0 at the first call (nothing integrates).

        Returns
        -------
        ControlOutput
            Saturated torque, saturation flags, errors and the law's :attr:`extra_names`.
        """

    @staticmethod
    def _output(out, extra) -> ControlOutput:
        """:class:`ControlOutput` from a kernel's ``out`` array (:mod:`.kernels` offsets)."""
        return ControlOutput(out[OUT_TAU:OUT_TAU + 2].copy(), out[OUT_SAT:OUT_SAT + 2] != 0.0,
                             out[OUT_E:OUT_E + 2].copy(), out[OUT_EDOT:OUT_EDOT + 2].copy(),
                             extra)


#: Robust-term arguments that switch the term off (see
#: :meth:`ComputedTorqueLaw.robust_kernel_args`).
_INERT_ROBUST_ARGS = (False, np.zeros((2, 6)), 1.0, 1.0, False, np.eye(2))


def as_vector(v) -> np.ndarray:
    """A fresh writable float64 copy of a joint vector, shape (2,): every kernel call sees one
    argument type (the kernel is called at the entry point of that signature:
    :func:`gimbal_model.jit.fixed_type_kernel`), and no caller's array is aliased.

    Raises
    ------
    ValueError
        ``v`` does not hold two values.
    """
    return np.array(v, dtype=float).reshape(2)


def typed_entry(fn, lead: tuple, tail: tuple):
    """:func:`gimbal_model.jit.fixed_type_kernel` of a law kernel called as ``fn(*lead, q,
    qd, q_d, qd_d, qdd_d, dt, *tail)``, its five joint vectors :func:`as_vector`'s and ``dt``
    a float (the laws' ``_step`` / ``compute``)."""
    z = np.zeros(2)
    return fixed_type_kernel(fn, *lead, z, z, z, z, z, 0.0, *tail)


class ComputedTorqueLaw(ControlLaw):
    """Shared part of eq. (6)-(10)/(25): ``tau = D_hat(q) y + N_hat``, ``y`` a PID on
    ``e = q_d - q``.

    The position error is clamped to ``max_position_error_rad``. The error integral uses
    conditional integration (anti-windup): an axis whose torque is saturated does not integrate
    an error that would push it further into saturation, nor an error beyond the clamp. The
    step itself is :func:`gimbal_control.laws.kernels.computed_torque_kernel`.
    """

    def __init__(self, nominal, common, gains):
        super().__init__(nominal, common)
        self.gains = gains
        self.integral = np.zeros(2)
        self._last_saturated = np.zeros(2)
        self._last_tau = np.zeros(2)
        self._out = np.zeros(OUT_SIZE)
        self._kernel = kernel(computed_torque_kernel)
        self._args = None  # kernel_args(), built once: frozen settings, state arrays in place

    def reset(self) -> None:
        """Zero the error integral and forget the last torque and saturation (anti-windup)."""
        self.integral[:] = 0.0
        self._last_saturated[:] = 0.0
        self._last_tau[:] = 0.0

    def kernel_args(self) -> ComputedTorqueArgs:
        """Settings and state arrays of :func:`computed_torque_kernel`."""
        g, c = self.gains, self.common
        return ComputedTorqueArgs(g.kp, g.kd, g.ki, float(c.max_position_error_rad),
                                  c.torque_limit_nm, float(c.friction_smoothing_rad_s),
                                  self.model.gravity_base, self.integral, self._last_saturated,
                                  self._last_tau, *self.robust_kernel_args())

    def _build_args(self) -> ComputedTorqueArgs:
        self._args = self.kernel_args()
        self._kernel = typed_entry(computed_torque_kernel, (self.model.packed,),
                                   (self._args, self._out))
        return self._args

    def robust_kernel_args(self) -> tuple:
        """The kernel's robust-term arguments ``(enabled, G^T Q, rho, epsilon, constant D_hat?,
        D_hat)``: inert here (plain computed-torque PID); :class:`RobustLaw` gives its own."""
        return _INERT_ROBUST_ARGS

    def _step(self, state, reference, dt) -> np.ndarray:
        """Run the kernel; returns its ``out`` array (see :mod:`.kernels`)."""
        q_d, qd_d, qdd_d = reference
        self._kernel(self.model.packed, as_vector(state[0]), as_vector(state[1]),
                     as_vector(q_d), as_vector(qd_d), as_vector(qdd_d), float(dt),
                     self._args or self._build_args(), self._out)
        return self._out
