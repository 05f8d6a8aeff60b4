"""The offline closed loop in Python, without DDS: the nodes' cores (simulator, outer loop,
law) in one process, stepped by the one wiring of :mod:`gimbal_loop.wiring`.

The timing matches the lockstep stack exactly: at step ``k`` the law sees the state at
``t_k = k dt``, its torque is held over ``[t_k, t_k+1)`` while the plant is integrated with
``substeps`` RK4 steps. Used by the closed-loop tests, the experiments and tuning; the
Monte Carlo runs on the compiled loop (:mod:`gimbal_loop.compiled_loop`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from gimbal_control.gravity import GravityCompensation
from gimbal_model.kinematics import los_vector
from gimbal_model.vec3 import angle_between
from gimbal_sim.base_motion import BaseMotionConfig
from gimbal_sim.encoder import EncoderConfig
from gimbal_sim.imu_config import ImuConfig
from gimbal_sim.payload_imu import PayloadImuConfig
from gimbal_sim.simulator import Simulator, SimulatorConfig
from gimbal_sim.worlds import apply_world, world_config
from los_stabilizer.outer_loop import OuterLoop

from .wiring import ClosedLoop, FunctionReference, OuterLoopReference


@dataclass
class ClosedLoopRun:
    """Sampled signals of one run (rows = control steps)."""

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    q_ref_rad: np.ndarray
    qd_ref_rad_s: np.ndarray
    torque_nm: np.ndarray
    saturated: np.ndarray
    extra: np.ndarray
    los_error_rad: np.ndarray | None = None
    los_error_vector: np.ndarray | None = None   #: true LOS minus target, world frame (n, 3)

    @property
    def error_rad(self) -> np.ndarray:
        """Joint tracking error ``q_ref - q`` per step (rad), shape (n, 2)."""
        return self.q_ref_rad - self.q_rad


def simulate(truth_params, law, reference, duration_s: float, *, dt_s: float = 1e-3,
             substeps: int = 2, x0=None, base_motion: BaseMotionConfig | None = None,
             imu: ImuConfig | None = None, encoder: EncoderConfig | None = None,
             plant_backend: str = 'pinocchio', world: str | SimulatorConfig | None = None,
             gravity_compensation: str = 'upright',
             los_target_world: Callable[[float], np.ndarray] | None = None,
             step_hook: Callable | None = None,
             payload_imu: PayloadImuConfig | None = None) -> ClosedLoopRun:
    """Run ``law`` on the truth model for ``duration_s``, wired as :mod:`gimbal_loop.wiring`.

    Parameters
    ----------
    truth_params : GimbalParams
        The plant (the law carries its own, possibly wrong, nominal model).
    law : ControlLaw or LawSelector
        Any law of :mod:`gimbal_control.laws`.
    reference : OuterLoop or callable
        The outer loop (IMU-driven, as the stabilizer node runs it), or a prescribed joint
        reference ``reference(t, [q, q_dot]) -> (q_d, qd_d, qdd_d)`` of the measured state.
    duration_s, dt_s : float
        Run length and control period (s).
    substeps : int
        RK4 substeps per period.
    x0 : array (4,), optional
        Initial ``[q, q_dot]``; default (prescribed reference only) the reference at ``t = 0``
        at rest.
    base_motion, imu, encoder : BaseMotionConfig, ImuConfig, EncoderConfig, optional
        Configs of the simulator's base motion (default: static), IMU (default ``ImuConfig()``)
        and joint encoder (default ideal: the true state). The recorded ``q_rad`` is the true
        angle.
    plant_backend : str
        ``pinocchio`` (default: the oracle) or ``closed_form`` (the simulator node's default).
    world : str or SimulatorConfig, optional
        A world preset (:mod:`gimbal_sim.worlds`: ``ideal``, ``realistic``, ``harsh`` or a
        file), or a config whose truth side is taken: the truth's friction, cable, drive, base
        vibration, IMU and encoder; an ``imu`` or ``encoder`` given here wins over the world's.
    gravity_compensation : str
        The controller's gravity: ``upright`` (default), ``attitude`` or ``specific_force``
        (:mod:`gimbal_control.gravity`, from the IMU samples).
    los_target_world : callable, optional
        ``t -> u_w`` desired LOS in the world frame; when given (or the reference is an
        ``OuterLoop``: its target), the true LOS error angle is recorded.
    step_hook : callable, optional
        ``step_hook(k, t, x, output)`` after each control step (for Lyapunov checks etc.).
    payload_imu : PayloadImuConfig, optional
        The simulator's payload IMU (``direct``/``hybrid`` stabilization read it); default the
        world's (off).
    """
    outer = reference if isinstance(reference, OuterLoop) else None
    if outer is not None:
        source = OuterLoopReference(outer)
        if los_target_world is None:
            los_target_world = outer.los_target_world
    else:
        source = FunctionReference(reference)
    n = int(round(duration_s / dt_s))
    if x0 is None:
        if outer is not None:
            raise ValueError('x0 is required with an outer loop')
        r0 = reference(0.0, np.zeros(4))
        x0 = np.concatenate((np.asarray(r0[0], dtype=float), np.zeros(2)))
    cfg = SimulatorConfig(rate_hz=1.0 / dt_s, substeps=substeps, plant_backend=plant_backend,
                          command_timeout_s=math.inf,
                          initial_position_rad=tuple(float(v) for v in x0[:2]),
                          initial_velocity_rad_s=tuple(float(v) for v in x0[2:]),
                          base_motion=base_motion or BaseMotionConfig(), imu=ImuConfig(),
                          encoder=EncoderConfig(resolution_bits=0))
    if isinstance(world, SimulatorConfig):
        cfg = apply_world(cfg, world)
    elif world is not None:
        cfg = world_config(world, cfg)
    if imu is not None:
        cfg = replace(cfg, imu=imu)
    if encoder is not None:
        cfg = replace(cfg, encoder=encoder)
    if payload_imu is not None:
        cfg = replace(cfg, payload_imu=payload_imu)
    sim = Simulator(cfg, truth_params)
    gravity = None if gravity_compensation == 'upright' else GravityCompensation(
        gravity_compensation, law.nominal.gravity_m_s2)
    loop = ClosedLoop(sim, source, law, gravity)
    rec = {k: np.zeros((n, 2)) for k in ('q', 'qd', 'qr', 'qdr', 'tau')}
    sat = np.zeros((n, 2), dtype=bool)
    extra = np.zeros((n, len(law.extra_names)))
    los_err = np.zeros(n) if los_target_world is not None else None
    los_vec = np.zeros((n, 3)) if los_target_world is not None else None
    t_axis = np.arange(n) * dt_s
    law.reset()
    for k in range(n):
        step = loop.step()
        x, ref, out = step.x, step.reference, step.control
        rec['q'][k], rec['qd'][k] = x[:2], x[2:]
        rec['qr'][k], rec['qdr'][k] = ref[0], ref[1]
        rec['tau'][k], sat[k], extra[k] = out.torque_nm, out.saturated, out.extra
        if los_err is not None:
            u_true = sim.base_state(step.t_s).rotation_world_from_base @ los_vector(x[:2])
            target = los_target_world(step.t_s)
            los_err[k] = angle_between(u_true, target)
            los_vec[k] = u_true - target
        if step_hook is not None:
            step_hook(k, step.t_s, x, out)
    return ClosedLoopRun(t_axis, rec['q'], rec['qd'], rec['qr'], rec['qdr'], rec['tau'], sat,
                         extra, los_err, los_vec)
