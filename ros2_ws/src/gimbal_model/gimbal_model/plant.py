"""The gimbal plant ``x_dot = f(t, x, u, params)`` on a prescribed moving base, plus outputs.

State ``x = [q_az, q_el, q_az_dot, q_el_dot]`` (rad, rad/s); input ``u = [tau_az, tau_el]`` (N m).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .base_state import BaseState
from .truth import TruthModel

BaseMotion = Callable[[float], BaseState]


@dataclass(frozen=True)
class PlantParams:
    """What the plant derivative needs besides ``t, x, u``.

    Attributes
    ----------
    truth : TruthModel
        Pinocchio truth dynamics.
    base_motion : callable
        ``base_motion(t) -> BaseState``; ``None`` is a static upright base.
    torque_limit_nm : ndarray (2,)
        Actuator saturation applied to ``u`` (N m).
    joint_torque : callable, optional
        ``joint_torque(t, q, q_dot, tau) -> tau_joint``: the net joint torque (N m) for the
        saturated motor command ``tau`` (drive, friction and any other joint load, e.g.
        :func:`gimbal_sim.joint_world.joint_torque`); ``None``: ``tau`` minus the truth
        model's own friction.
    """

    truth: TruthModel
    base_motion: BaseMotion | None
    torque_limit_nm: np.ndarray
    joint_torque: Callable | None = None


class GimbalPlant:
    """The plant ``x_dot = f(t, x, u, params=None)`` on Pinocchio's dynamics (paper eq. (5)), for
    the integrators: ``q_ddot`` from the truth model with ``u`` saturated at the torque limit (its
    own :class:`PlantParams` are bound; ``params`` is ignored).

    The base motion callable is expected to memoize repeated instants (``BaseMotion`` does).
    """

    def __init__(self, params: PlantParams):
        self.params = params
        self._static = BaseState.static()

    def base_state(self, t: float) -> BaseState:
        """Base state at ``t`` (static and upright without a base motion)."""
        if self.params.base_motion is None:
            return self._static
        return self.params.base_motion(t)

    def __call__(self, t: float, x: np.ndarray, u: np.ndarray, params=None) -> np.ndarray:
        """``x_dot = [q_dot, q_ddot]``, ``q_ddot = D(q)^-1 (tau_j - b(q, q_dot, base))`` (eq. (5)).

        ``D`` from CRBA, the bias ``b`` (Coriolis, gravity and the base motion's terms) from
        RNEA (:meth:`TruthModel.forward_dynamics`); ``tau_j`` the joint torque of the saturated
        ``u`` (``joint_torque``, else ``u`` minus the truth model's friction).

        Parameters
        ----------
        t : float
            Time (s): the base motion's instant.
        x : ndarray (4,)
            ``[q_az, q_el, q_dot_az, q_dot_el]`` (rad, rad/s).
        u : ndarray (2,)
            Motor torque command (N m), saturated at ``torque_limit_nm``.
        params : object, optional
            Ignored: the plant's own :class:`PlantParams` are bound.

        Returns
        -------
        ndarray (4,)
            ``x_dot`` (rad/s, rad/s^2).
        """
        p = self.params
        tau = np.clip(u, -p.torque_limit_nm, p.torque_limit_nm)
        if p.joint_torque is None:
            qdd = p.truth.forward_dynamics(x[:2], x[2:], tau, self.base_state(t))
        else:
            qdd = p.truth.forward_dynamics(x[:2], x[2:], p.joint_torque(t, x[:2], x[2:], tau),
                                           self.base_state(t), friction=False)
        return np.concatenate((x[2:], qdd))
