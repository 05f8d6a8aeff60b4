"""Validated, frozen configuration of the inner-loop control laws (paper section 5)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gimbal_model.checks import frozen_array, require_positive


class ControllerConfigError(ValueError):
    """A gain or setting of a control law is invalid (the message says which and why)."""


def _vec(value, n, name, **checks) -> np.ndarray:
    """``n`` gains (one number is taken for all): :func:`gimbal_model.checks.frozen_array`."""
    return frozen_array(value, n, name, ControllerConfigError, broadcast=True, **checks)


def pid_error_matrix(kp, kd, ki) -> np.ndarray:
    """Error-dynamics matrix ``H`` of eq. (26)-(27) for ``zeta = [e, e_dot, int e]`` (6x6).

    ``H = [[0, I, 0], [-K_P, -K_D, -K_I], [I, 0, 0]]`` with diagonal gains.
    """
    n = len(kp)
    eye, zero = np.eye(n), np.zeros((n, n))
    return np.block([[zero, eye, zero], [-np.diag(kp), -np.diag(kd), -np.diag(ki)],
                     [eye, zero, zero]])


@dataclass(frozen=True)
class CommonConfig:
    """Settings shared by every law.

    Attributes
    ----------
    torque_limit_nm : (2,)
        Symmetric saturation of the commanded torque (N m), > 0.
    friction_smoothing_rad_s : float
        Velocity scale of the smooth sign used in friction compensation (rad/s), > 0.
    max_position_error_rad : float
        Clamp of the position error the laws act on (rad), > 0. Never active in tracking; after
        a large upset (a restarted controller, a released gimbal) it turns the saturated PID's
        violent swing into an approach at about ``K_P e_max / K_D`` (adaptive: ``Lambda e_max``).
    """

    torque_limit_nm: np.ndarray = field(default_factory=lambda: np.array([1.5, 1.5]))
    friction_smoothing_rad_s: float = 0.005
    max_position_error_rad: float = 0.05

    def __post_init__(self):
        require_positive(self, ('max_position_error_rad', 'friction_smoothing_rad_s'),
                         ControllerConfigError)
        object.__setattr__(self, 'torque_limit_nm',
                           _vec(self.torque_limit_nm, 2, 'torque_limit_nm', positive=True))


@dataclass(frozen=True)
class PidGains:
    """Outer PID of the computed-torque laws, eq. (8)/(21)/(25): ``y = qdd_d + K_D e_dot + K_P e +
    K_I int e``.

    Attributes
    ----------
    kp : (2,)  (1/s^2), > 0
    kd : (2,)  (1/s), > 0
    ki : (2,)  (1/s^3), >= 0

    The error dynamics matrix ``H`` of eq. (27) must be Hurwitz; per axis this is the Routh
    condition ``K_D K_P > K_I``.
    """

    kp: np.ndarray = field(default_factory=lambda: np.array([20.0, 20.0]))
    kd: np.ndarray = field(default_factory=lambda: np.array([5.0, 5.0]))
    ki: np.ndarray = field(default_factory=lambda: np.array([0.4, 0.2]))

    def __post_init__(self):
        object.__setattr__(self, 'kp', _vec(self.kp, 2, 'kp', positive=True))
        object.__setattr__(self, 'kd', _vec(self.kd, 2, 'kd', positive=True))
        object.__setattr__(self, 'ki', _vec(self.ki, 2, 'ki', nonnegative=True))
        bad = [i for i in range(2) if not self.kd[i] * self.kp[i] > self.ki[i]]
        if bad:
            raise ControllerConfigError(
                f'H is not Hurwitz for kp={self.kp.tolist()}, kd={self.kd.tolist()}, '
                f'ki={self.ki.tolist()}: need kd*kp > ki on axis {bad} (Routh)')

    def require_hurwitz(self) -> None:
        """Raise unless ``H`` is strictly Hurwitz (needs ``K_I > 0``: the Lyapunov equation (31)
        has no solution when the integral states sit at eigenvalue 0)."""
        eig = np.linalg.eigvals(self.h_matrix)
        if not np.all(eig.real < 0):
            raise ControllerConfigError(
                f'H must be Hurwitz (ki > 0 on both axes); '
                f'eigenvalues {np.round(eig, 4).tolist()}')

    @property
    def h_matrix(self) -> np.ndarray:
        """``H`` (6x6) of the error dynamics ``zeta_dot = H zeta`` (eq. (26)-(27)),
        ``zeta = [e, e_dot, int e]``: :func:`pid_error_matrix`.
        """
        return pid_error_matrix(self.kp, self.kd, self.ki)


@dataclass(frozen=True)
class RobustConfig:
    """Robustifying term of eq. (28)-(33).

    Attributes
    ----------
    rho : float
        Bound ``rho >= |Gamma|`` on the uncertainty, in acceleration units (rad/s^2), > 0.
    epsilon : float
        Boundary-layer width on ``|G^T Q zeta|`` (eq. (33b)), > 0.
    p_scale : float
        ``P = p_scale I`` in the Lyapunov equation ``H^T Q + Q H = -P`` (eq. (31)), > 0.
    mass_matrix_estimate : str
        ``nominal`` (``D_hat = D(q)`` of the nominal model) or ``constant`` (eq. (14):
        ``D_hat = 2 / (d_min + d_max) I`` from the bounds of ``|D^-1|`` of the nominal model).
    """

    rho: float = 10.0
    epsilon: float = 0.04
    p_scale: float = 1.0
    mass_matrix_estimate: str = 'nominal'

    def __post_init__(self):
        require_positive(self, ('rho', 'epsilon', 'p_scale'), ControllerConfigError)
        if self.mass_matrix_estimate not in ('nominal', 'constant'):
            raise ControllerConfigError(
                f"mass_matrix_estimate must be 'nominal' or 'constant', got "
                f'{self.mass_matrix_estimate!r}')


@dataclass(frozen=True)
class AdaptiveConfig:
    """Slotine-Li adaptive law, eq. (35)-(43) in sign-consistent form.

    Attributes
    ----------
    lambda_ : (2,)
        Sliding-surface gain ``Lambda`` (1/s), > 0.
    kd : (2,)
        Damping gain ``K_D`` on ``s`` (N m s/rad), > 0.
    km : (16,) or scalar
        Adaptation weights ``K_m`` per parameter (``Gamma = K_m^-1``), > 0; the paper uses 0.01.
        ``inf`` freezes a parameter at its nominal value (``Gamma = 0``).
    bound_ratio : float
        Projection box around the nominal model, > 1: inertias within ``[nominal / r,
        nominal r]``, friction within ``[0, r nominal + 0.02]``, first moments within
        ``nominal +- r max(|nominal|, 1 mm kg)``. It stops noise-driven drift of ``pi_hat``
        (gyro noise in the reference makes ``Y^T s`` biased); the truth must lie inside.
    """

    lambda_: np.ndarray = field(default_factory=lambda: np.array([5.0, 5.0]))
    kd: np.ndarray = field(default_factory=lambda: np.array([2.5, 2.5]))
    km: np.ndarray = field(default_factory=lambda: np.full(16, 0.01))
    bound_ratio: float = 2.0

    def __post_init__(self):
        if not (np.isfinite(self.bound_ratio) and self.bound_ratio > 1.0):
            raise ControllerConfigError(f'bound_ratio must be > 1, got {self.bound_ratio}')
        object.__setattr__(self, 'lambda_', _vec(self.lambda_, 2, 'lambda', positive=True))
        object.__setattr__(self, 'kd', _vec(self.kd, 2, 'adaptive kd', positive=True))
        object.__setattr__(self, 'km', _vec(self.km, 16, 'km', positive=True, allow_inf=True))
