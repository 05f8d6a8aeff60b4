"""The closed loop, wired once: plant <- controller <- outer loop <- sensors.

One control step ``k`` (``t_k = k dt``), the order every path follows:

1. **sensors**: the IMU samples due at ``t_k`` (:meth:`Simulator.imu_due`, ``imu_ready``: the
   base truth through the IMU error model) and the joint state ``x(t_k)`` through the encoder
   model (:meth:`Simulator.joint_measurement`);
2. **outer loop**: each IMU sample gives the base attitude (the IMU's or the loop's own estimate:
   ``attitude.source``) and a joint reference ``(q_d, qd_d, qdd_d)``; in the ``direct`` and
   ``hybrid`` modes with the payload gyro sample and the joint state of the same stamp
   (:meth:`Simulator.payload_imu_ready`)
   (:class:`los_stabilizer.outer_loop.OuterLoop`, initialized on the first sample with the first
   measured joint angles: it holds the LOS where the gimbal points); between samples the last
   reference holds; a command scheduled for ``t`` (:meth:`OuterLoop.schedule`; the node's
   ``command_timing`` ``at_stamp``) acts within the step of the first sample at or after ``t``;
3. **controller**: the law's torque for the measured state and the reference, with ``dt`` the
   time since the last state (0 at the first); with ``gravity_compensation`` other than
   ``upright``, the model's gravity from the step's newest IMU sample first
   (:class:`gimbal_control.gravity.GravityCompensation`);
4. **plant**: the torque is held over ``[t_k, t_k+1)`` and the plant integrated
   (:meth:`Simulator.command`, :meth:`Simulator.step`).

Who runs it:

* the nodes, over DDS: ``gimbal_sim`` does 1 and 4 (publishing ``/gimbal/base_imu`` and
  ``/gimbal/joint_states``, taking ``/gimbal/torque_command``), ``los_stabilizer`` does 2
  (``/gimbal/joint_reference``), ``gimbal_controller`` does 3; in lockstep with
  ``reference_sync`` the controller waits for the reference of the same step, so the nodes
  compute exactly this sequence (the IMU attitude crosses as a quaternion: a 1e-16 round trip);
* :func:`gimbal_loop.closed_loop.simulate`, in Python, with these very objects
  (:class:`ClosedLoop`);
* :func:`gimbal_loop.compiled_loop.simulate_los_hold`, in one numba function calling the same
  kernels in this order, for the LOS-hold scenario.

``tests/test_one_wiring.py`` runs one scenario all three ways and gets the same trajectory to
1e-9.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from gimbal_control.gravity import GravityCompensation
from gimbal_sim.simulator import Simulator

Reference = tuple  # (q_d, qd_d, qdd_d), each (2,): rad, rad/s, rad/s^2


class StepOutput(NamedTuple):
    """What one step of :class:`ClosedLoop` saw and did."""

    t_s: float
    x: np.ndarray             #: true state at t_k (analysis only)
    measured: tuple           #: (q, q_dot) the controller saw
    reference: Reference
    control: object           #: the law's ControlOutput


class OuterLoopReference:
    """Stage 2 as the stabilizer node runs it: an :class:`OuterLoop` fed by the IMU samples."""

    def __init__(self, outer_loop):
        self.loop = outer_loop
        self.last = None

    def __call__(self, t_s: float, imu_samples, measured, payload_samples=()) -> Reference:
        """Feed ``imu_samples`` (base IMU) to the outer loop, the one of stamp ``t_s`` (s) with
        the payload gyro sample of that stamp if any; return the reference after the last.

        Raises
        ------
        RuntimeError
            No IMU sample has come yet: there is no reference.
        """
        payload = {p.t_s: p.angular_velocity_rad_s for p in payload_samples}
        for s in imu_samples:
            rot = self.loop.base_attitude(s.t_s, s.rotation_world_from_base,
                                          s.angular_velocity_rad_s, s.specific_force_m_s2)
            if not self.loop.initialized:
                self.loop.initialize(s.t_s, measured[0], rot)
            gyro = payload.get(s.t_s) if s.t_s == t_s else None  # the joint state is t_s's
            self.last = self.loop.step(s.t_s, rot, s.angular_velocity_rad_s,
                                       None if gyro is None else (gyro, *measured))
        if self.last is None:
            raise RuntimeError(f'no IMU sample by t = {t_s} s: the outer loop has no reference')
        return self.last


class FunctionReference:
    """Stage 2 as a prescribed joint reference ``fn(t, [q, q_dot]) -> (q_d, qd_d, qdd_d)`` (the
    paper's joint-space slews; the IMU is not used)."""

    def __init__(self, fn: Callable):
        self.fn = fn

    def __call__(self, t_s: float, imu_samples, measured, payload_samples=()) -> Reference:
        """``fn(t_s, [q, q_dot])`` of the measured state; the samples are not used."""
        return self.fn(t_s, np.concatenate(measured))


class ClosedLoop:
    """The four stages of the module docstring, stepped in order.

    Parameters
    ----------
    sim : Simulator
        Plant, base motion, IMU and encoder (stages 1 and 4).
    reference : callable
        Stage 2: ``reference(t, imu_samples, measured) -> (q_d, qd_d, qdd_d)``
        (:class:`OuterLoopReference` or :class:`FunctionReference`).
    controller : ControlLaw or LawSelector
        Stage 3: ``compute(state, reference, dt)``.
    gravity : GravityCompensation, optional
        The controller's gravity from the IMU (default: the upright base).
    """

    def __init__(self, sim: Simulator, reference: Callable, controller,
                 gravity: GravityCompensation | None = None):
        self.sim, self.reference, self.controller = sim, reference, controller
        self.gravity = gravity

    def step(self) -> StepOutput:
        """One step of the loop, in the order every path follows.

        1. sensors: the base IMU samples due, the encoder's joint measurement and the payload
           IMU samples of the current state; 2. the outer loop's reference from them; 3. the
           controller's torque (its gravity from the last IMU sample, if any); 4. the plant
           steps with that torque.

        Returns
        -------
        StepOutput
            The step's time, true state before the step, measurement, reference and output.

        Raises
        ------
        FloatingPointError
            The plant state became non-finite.
        """
        sim = self.sim
        k, t, x = sim.k, sim.t_s, sim.x.copy()
        sim.imu_due(k)                                        # 1. sensors
        samples = sim.imu_ready(k)
        measured = sim.joint_measurement()
        payload = sim.payload_imu_ready(k)
        ref = self.reference(t, samples, measured, payload)   # 2. outer loop
        if samples and self.gravity is not None:
            s = samples[-1]
            self.gravity.update(self.controller, s.rotation_world_from_base,
                                s.specific_force_m_s2)
        out = self.controller.compute(measured, ref, sim.dt if k > 0 else 0.0)  # 3. controller
        sim.command(out.torque_nm)                            # 4. plant
        events = sim.step()
        if events.diverged:
            raise FloatingPointError(f'plant state became non-finite at t = {t:.4f} s')
        return StepOutput(t, x, measured, ref, out)
