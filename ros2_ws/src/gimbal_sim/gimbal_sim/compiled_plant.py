"""The gimbal on its prescribed moving base as kernels: ``f(t, x, u, params)`` and one step.

The truth dynamics in closed form (:func:`gimbal_model.moving_base.moving_base_joint_dynamics`,
Newton-Euler about the gimbal centre, tested against Pinocchio to 1e-10) with the joint elements of
:mod:`gimbal_sim.joint_world`, on the base motion of
:func:`gimbal_sim.base_motion.base_state_kernel`, integrated by :mod:`gimbal_model.integrators`.
The simulator node steps with :class:`CompiledPlant` (``plant_backend: closed_form``) and the
offline compiled loop inlines the same functions. ``plant_backend: pinocchio`` keeps
:class:`gimbal_model.plant.GimbalPlant`.
"""
from __future__ import annotations

import numpy as np

from gimbal_model.dynamics import model_array
from gimbal_model.moving_base import moving_base_joint_dynamics
from gimbal_model.jit import jitable, kernel
from gimbal_model.params import GimbalParams

from .base_motion import BaseMotion, BaseMotionConfig, base_state_kernel
from .joint_world import JointWorld, integrate_with_joint_world, joint_torque


@jitable
def memoized_base_state(t, memo, args) -> tuple:
    """:func:`base_state_kernel` with a one-instant memo ``(t (1,), R (3, 3), w (3,), alpha (3,),
    a (3,))``.

    RK4 asks for the same instant twice in a row (stages 2-3, and a substep's end and the
    next one's start), and an IMU sample and the first stage share ``t_k``. The returned arrays
    are the memo's own: copy them to keep them past the next call.
    """
    mt, mr, mw, mal, ma = memo
    if mt[0] != t:
        rot, omega, alpha, accel = base_state_kernel(t, args)
        mt[0] = t
        mr[:, :] = rot
        mw[:] = omega
        mal[:] = alpha
        ma[0], ma[1], ma[2] = accel
    return mr, mw, mal, ma


@jitable
def moving_base_plant(t, x, u, params):
    """``x_dot = f(t, x, u, params)`` of the gimbal on the prescribed base (paper eq. (5)).

    ``x = [q, q_dot]`` (rad, rad/s), ``u`` the torque command (N m), saturated at the effort
    limit as in :class:`gimbal_model.plant.GimbalPlant`, then through the joint elements of
    :mod:`gimbal_sim.joint_world` (drive, friction, cable); ``params = (model array, torque
    limit (2,), base memo, joint-world settings, joint-world state, base-motion arguments)``
    (:attr:`CompiledPlant.params`).
    """
    m, limit, memo, w, state, base_args = params
    rot, omega, alpha, accel = memoized_base_state(t, memo, base_args)
    tau = np.empty(2)
    for i in range(2):
        tau[i] = min(max(u[i], -limit[i]), limit[i])
    tau_joint = joint_torque(w, state, t, x[:2], x[2:], tau)
    qdd = moving_base_joint_dynamics(m, x[:2], x[2:], tau_joint, rot, omega, alpha, accel)
    return np.array([x[2], x[3], qdd[0], qdd[1]])


@jitable
def plant_step_kernel(t, x, u, dt, substeps, params):
    """``x(t + dt)`` with ``u`` held, ``substeps`` RK4 steps of :func:`moving_base_plant` (the
    joint elements' memory carried across each, :func:`integrate_with_joint_world`)."""
    tau = np.empty(2)
    for i in range(2):
        tau[i] = min(max(u[i], -params[1][i]), params[1][i])
    return integrate_with_joint_world(moving_base_plant, t, x, tau, dt, substeps, params,
                                      params[3], params[4])


class CompiledPlant:
    """The simulator's plant step on the closed-form dynamics (compiled with numba by default).

    Parameters
    ----------
    params : GimbalParams
        The truth model.
    motion : BaseMotion or None
        Prescribed base motion (``None``: static, upright).
    world : JointWorld, optional
        Friction, cable and drive (default: the ideal ones, the URDF's friction); its state
        array is advanced in place.
    """

    def __init__(self, params: GimbalParams, motion: BaseMotion | None,
                 world: JointWorld | None = None):
        motion = motion or BaseMotion(BaseMotionConfig(), params.gravity_m_s2)
        world = world or JointWorld(params)
        memo = (np.full(1, np.nan), np.zeros((3, 3)), np.zeros(3), np.zeros(3), np.zeros(3))
        self.world = world
        self.params = (model_array(params), np.array(params.effort_limit_nm, dtype=float),
                       memo, world.settings, world.state, motion.kernel_args)
        self._step = kernel(plant_step_kernel)

    def step(self, t: float, x, u, dt: float, substeps: int) -> np.ndarray:
        """State after one control period ``dt`` (s) from ``x`` at ``t`` with torque ``u``."""
        return self._step(float(t), np.array(x, dtype=float), np.array(u, dtype=float),
                          float(dt), int(substeps), self.params)
