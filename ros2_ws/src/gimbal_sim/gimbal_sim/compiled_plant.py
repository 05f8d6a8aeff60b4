"""The gimbal on its prescribed moving base as kernels: ``f(t, x, u, params)`` and one step.

The truth dynamics in closed form (:func:`gimbal_model.moving_base.moving_base_joint_dynamics`,
Newton-Euler about the gimbal centre, tested against Pinocchio to 1e-10) with the joint elements of
:mod:`gimbal_sim.joint_world`, on the base motion of
:func:`gimbal_sim.base_motion.base_state_kernel` (a control step's stages read from
:mod:`gimbal_sim.base_stages`), integrated by :mod:`gimbal_model.integrators`.
The simulator node steps with :class:`CompiledPlant` (``plant_backend: closed_form``) and the
offline compiled loop inlines the same functions. ``plant_backend: pinocchio`` keeps
:class:`gimbal_model.plant.GimbalPlant`.
"""
from __future__ import annotations

import numpy as np

from gimbal_model.dynamics import model_array
from gimbal_model.moving_base import moving_base_accel_tuple
from gimbal_model.jit import fixed_type_kernel, jitable
from gimbal_model.params import GimbalParams

from .base_motion import BaseMotion, BaseMotionConfig, base_state_kernel
from .base_stages import fill_base_stages, make_base_stages, stage_row
from .joint_world import JointWorld, integrate_with_joint_world, joint_torque


@jitable
def plant_derivative(t, x, u, m, limit, w, state, rot, omega, alpha, accel) -> np.ndarray:
    """``x_dot`` at ``t`` (paper eq. (5) on the moving base) for the base state ``rot``
    (``R_WB``), ``omega``, ``alpha`` (base frame) and ``accel`` (``a_W``) at ``t``.

    ``x = [q, q_dot]`` (rad, rad/s), ``u`` the torque command (N m), saturated at the effort
    ``limit`` as in :class:`gimbal_model.plant.GimbalPlant`, then through the joint elements of
    :mod:`gimbal_sim.joint_world` (``w`` settings, ``state`` memory: drive, friction, cable).
    """
    tau = (min(max(u[0], -limit[0]), limit[0]), min(max(u[1], -limit[1]), limit[1]))
    tau_az, tau_el = joint_torque(w, state, t, x[:2], x[2:], tau)
    qdd1, qdd2 = moving_base_accel_tuple(m, x[0], x[1], x[2], x[3], tau_az, tau_el, rot, omega,
                                         alpha, accel)
    out = np.empty(4)
    out[0], out[1], out[2], out[3] = x[2], x[3], qdd1, qdd2
    return out


@jitable
def moving_base_plant(t, x, u, params):
    """``x_dot = f(t, x, u, params)`` of the gimbal on the prescribed base, at any ``t``:
    :func:`plant_derivative` with the base state evaluated at ``t``
    (:func:`gimbal_sim.base_motion.base_state_kernel`); ``params = (model array, torque limit
    (2,), joint-world settings, joint-world state, base-motion arguments)``."""
    m, limit, w, state, base_args = params
    rot, omega, alpha, accel = base_state_kernel(t, base_args)
    return plant_derivative(t, x, u, m, limit, w, state, rot, omega, alpha, accel)


@jitable
def staged_plant(t, x, u, params):
    """:func:`moving_base_plant` with the base state read from the stage table of the step being
    integrated (:func:`gimbal_sim.base_stages.fill_base_stages`); ``params = (model array,
    torque limit, joint-world settings, joint-world state, and the table's times, count, rot,
    omega, alpha, accel)``. Each array is passed on its own: numba reference-counts every array
    of a tuple handed to a function, and the full tables cost more than the dynamics.

    Defined at the table's instants only: any other ``t`` gives NaN (caught by the callers'
    finiteness checks), never a stale row.
    """
    m, limit, w, state, times, count, rot, omega, alpha, accel = params
    j = stage_row(t, times, count)
    if j < 0:
        return np.full(4, np.nan)
    return plant_derivative(t, x, u, m, limit, w, state, rot[j], omega[j], alpha[j], accel[j])


@jitable
def plant_step_kernel(t, x, u, dt, substeps, params):
    """``x(t + dt)`` with ``u`` held: ``substeps`` RK4 steps of the plant (the joint elements'
    memory carried across each, :func:`integrate_with_joint_world`) on ``params`` =
    :attr:`CompiledPlant.params`. The base state of every stage is evaluated first
    (:func:`gimbal_sim.base_stages.fill_base_stages`) and read by :func:`staged_plant`; a table
    sized for another ``substeps`` leaves it to :func:`moving_base_plant`."""
    m, limit, stages, w, state, base_args = params
    tau = np.empty(2)
    for i in range(2):
        tau[i] = min(max(u[i], -limit[i]), limit[i])
    if fill_base_stages(t, dt, substeps, stages, base_args):
        staged = (m, limit, w, state, stages.times, stages.count, stages.rot, stages.omega,
                  stages.alpha, stages.accel)
        return integrate_with_joint_world(staged_plant, t, x, tau, dt, substeps, staged, w,
                                          state)
    return integrate_with_joint_world(moving_base_plant, t, x, tau, dt, substeps,
                                      (m, limit, w, state, base_args), w, state)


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
    substeps : int
        The RK4 substeps per step that the base stage table is sized for (a step with another
        count is served without it, more slowly).
    """

    def __init__(self, params: GimbalParams, motion: BaseMotion | None,
                 world: JointWorld | None = None, substeps: int = 2):
        motion = motion or BaseMotion(BaseMotionConfig(), params.gravity_m_s2)
        world = world or JointWorld(params)
        self.world = world
        self.params = (model_array(params), np.array(params.effort_limit_nm, dtype=float),
                       make_base_stages(motion.kernel_args, substeps), world.settings,
                       world.state, motion.kernel_args)
        # step() converts every argument: one signature, called at its entry point
        self._step = fixed_type_kernel(plant_step_kernel, 0.0, np.zeros(4), np.zeros(2), 0.0, 0,
                                       self.params)

    def step(self, t: float, x, u, dt: float, substeps: int) -> np.ndarray:
        """State after one control period ``dt`` (s) from ``x`` at ``t`` with torque ``u``."""
        return self._step(float(t), np.array(x, dtype=float), np.array(u, dtype=float),
                          float(dt), int(substeps), self.params)
