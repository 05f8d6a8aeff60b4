"""The offline closed loop of :mod:`.closed_loop`, compiled: plant + law + stabilizer + IMU in
one numba function.

It calls the very kernels the nodes and the Python loop run (:mod:`gimbal_model.jit`): the base
motion (:func:`gimbal_sim.base_motion.base_state_kernel`), the IMU error model
(:func:`gimbal_sim.imu.imu_measure_kernel`), the outer loop
(:mod:`los_stabilizer.stabilization` kernels), the laws (:mod:`gimbal_control.laws.kernels`,
state arrays shared with the law object) and the plant step of :mod:`gimbal_sim.compiled_plant`
(the simulator's ``plant_backend: closed_form``). The plant is the closed-form moving-base
Newton-Euler dynamics (:func:`gimbal_model.moving_base.moving_base_forward_dynamics`); Pinocchio
stays the oracle it is tested against (``tests/test_compiled_loop.py``: the same trajectories
as the Python loop on Pinocchio to 1e-9).

Scope: the LOS-hold scenario of :func:`gimbal_loop.experiments.shake_scenario` (world LOS
target fixed, IMU-driven outer loop in any ``stabilization`` mode, on the IMU's attitude or its
own estimate (:mod:`los_stabilizer.attitude_source`); in ``direct`` and ``hybrid`` the payload
gyro of :mod:`gimbal_sim.payload_imu` every step (:mod:`los_stabilizer.payload_reference`);
the encoder model, the truth's joint elements and base vibration; no IMU latency). The first call
in a fresh cache compiles (about 20 s); later processes load it from
:func:`gimbal_model.jit.kernel_cache_dir`.
"""
from __future__ import annotations

import numpy as np

from gimbal_control.gravity import GRAVITY_COMPENSATION, GRAVITY_UPRIGHT, gravity_base_kernel
from gimbal_control.laws import (LAW_CODE_ADAPTIVE, LAW_CODE_ROBUST, LAWS, AdaptiveLaw,
                                 ControlLaw)
from gimbal_control.laws.base import ComputedTorqueLaw
from gimbal_control.laws.kernels import (OUT_NORM, OUT_SAT, OUT_SIZE, OUT_TAU, OUT_W,
                                         AdaptiveArgs, ComputedTorqueArgs, adaptive_kernel,
                                         computed_torque_kernel)
from gimbal_model.checks import require_one_of
from gimbal_model.frames import GimbalFrames
from gimbal_model.jit import compiled
from gimbal_model.kinematics import los_vector
from gimbal_model.params import GimbalParams
from gimbal_model.vec3 import angle_between
from gimbal_sim.base_motion import BaseMotion
from gimbal_sim.base_stages import base_stage_row, fill_base_stages
from gimbal_sim.compiled_plant import CompiledPlant, plant_step_kernel
from gimbal_sim.encoder import Encoder, EncoderConfig, encoder_kernel
from gimbal_sim.flight_path import flight_path_kernel
from gimbal_sim.imu import ImuModel, imu_measure_kernel
from gimbal_sim.joint_world import JointWorld
from los_stabilizer.attitude_source import (AttitudeSource, AttitudeSourceConfig,
                                            attitude_estimate_kernel)
from gimbal_model.kinematics import camera_motion
from gimbal_sim.payload_imu import PayloadImu, PayloadImuConfig
from los_stabilizer.payload_reference import (PAYLOAD_MODES, camera_attitude,
                                              payload_attitude_kernel, payload_reference_kernel,
                                              stabilization_mode)
from los_stabilizer.stabilization import (StabilizerConfig, dirty_derivative_kernel,
                                          los_reference_kernel)

from .closed_loop import ClosedLoopRun


#: ``payload_mode`` codes of the loop: no payload gyro, ``direct``, ``hybrid``.
PAYLOAD_NONE, PAYLOAD_DIRECT, PAYLOAD_HYBRID = 0, 1, 2


class CompiledLoopError(ValueError):
    """A configuration the compiled loop does not cover (the message says which)."""


def _los_hold_loop(n, dt, substeps, x0, plant_params, imu_z, imu_args, enc_args, att_args,
                   u_w, u_w_dot, u_w_ddot, stab_args, stabilize, gravity_mode, gravity, law_code,
                   law_model,
                   ct_args, ad_args, payload_mode, payload_z, payload_imu_args, r_2c, r_wc,
                   hybrid_gain,
                   rec_q, rec_qd, rec_qr, rec_qdr, rec_tau, rec_sat, rec_extra, rec_los,
                   rec_los_err):
    """The loop of :func:`simulate_los_hold` (compiled by it); fills the ``rec_*`` arrays and
    returns the number of steps done (``< n`` if the state became non-finite)."""
    stages, base_args = plant_params[2], plant_params[5]
    (tau_filter, omega_f, filter_state, previous_azimuth, el_lo, el_hi, max_rate, max_acc,
     damping0, region) = stab_args
    integral, pi_hat = ct_args.integral, ad_args.pi_hat
    estimate, est_rot, est_bias, est_state, est_kp, est_ki, est_heading = att_args
    out = np.zeros(OUT_SIZE)
    x = x0.copy()
    t_prev = -1.0
    for k in range(n):
        t = k * dt
        # IMU sample of the base truth at t (the first row of the step's stage table), then
        # the outer loop.
        fill_base_stages(t, dt, substeps, stages, base_args)
        j = base_stage_row(t, stages, base_args)
        rot, omega, accel = stages.rot[j], stages.omega[j], stages.accel[j]
        vel = flight_path_kernel(t, base_args.path)[1] if imu_args.ins else (0.0, 0.0, 0.0)
        rot_hat, gyro, f_meas = imu_measure_kernel(rot, omega, accel, np.array(vel), imu_z[k],
                                                   imu_args)
        h = 0.0 if t_prev < 0.0 else t - t_prev
        t_prev = t
        if estimate:  # attitude.source estimate: los_stabilizer.attitude_source
            attitude_estimate_kernel(est_rot, est_bias, est_state, gyro, f_meas, h, est_kp,
                                     est_ki, est_heading)
            rot_hat = est_rot.copy()
        q_m, qd_m = encoder_kernel(x[:2], x[2:], dt, enc_args[0], enc_args[1], enc_args[2])
        if payload_mode == PAYLOAD_NONE:
            q_d, qd_d, qdd_d = los_reference_kernel(u_w, u_w_dot, u_w_ddot, rot_hat, gyro, h,
                                                    stabilize, tau_filter, omega_f, filter_state,
                                                    previous_azimuth, el_lo, el_hi, max_rate,
                                                    max_acc, damping0, region)
        else:  # direct / hybrid: the payload gyro of this step and the encoders
            rot_c, omega_c = camera_motion(rot, omega, x[:2], x[2:], r_2c)
            _, gyro_c, _ = imu_measure_kernel(rot_c, omega_c, accel, np.array(vel),
                                              payload_z[k], payload_imu_args)
            if k == 0:
                r_wc[:, :] = camera_attitude(rot_hat, q_m, r_2c)
            else:
                ref = camera_attitude(rot_hat, q_m, r_2c) if hybrid_gain > 0.0 else r_wc
                payload_attitude_kernel(r_wc, gyro_c, h, ref, hybrid_gain)
            dirty_derivative_kernel(gyro, h, tau_filter, omega_f, filter_state)
            q_d, qd_d, qdd_d = payload_reference_kernel(u_w, u_w_dot, u_w_ddot, r_wc, gyro_c,
                                                        q_m, qd_m, r_2c, previous_azimuth,
                                                        el_lo, el_hi, max_rate, max_acc,
                                                        damping0, region)
        previous_azimuth = q_d[0]
        # The model's gravity from this IMU sample, then the inner loop on the joint state
        # through the encoder model.
        if gravity_mode != GRAVITY_UPRIGHT:
            gravity_base_kernel(gravity_mode, rot_hat, f_meas, gravity, ct_args.gravity_base)
            gravity_base_kernel(gravity_mode, rot_hat, f_meas, gravity, ad_args.gravity_base)
        law_dt = dt if k > 0 else 0.0
        if law_code == LAW_CODE_ADAPTIVE:
            adaptive_kernel(q_m, qd_m, q_d, qd_d, qdd_d, law_dt, ad_args, out)
            rec_extra[k, :] = pi_hat
        else:
            computed_torque_kernel(law_model, q_m, qd_m, q_d, qd_d, qdd_d, law_dt, ct_args,
                                   out)
            if law_code == LAW_CODE_ROBUST:  # RobustLaw.extra_names: w, |G^T Q zeta|, integral
                rec_extra[k, 0] = out[OUT_W]
                rec_extra[k, 1] = out[OUT_W + 1]
                rec_extra[k, 2] = out[OUT_NORM]
                rec_extra[k, 3] = integral[0]
                rec_extra[k, 4] = integral[1]
            else:
                rec_extra[k, 0] = integral[0]
                rec_extra[k, 1] = integral[1]
        tau = out[OUT_TAU:OUT_TAU + 2].copy()
        rec_q[k, :] = x[:2]
        rec_qd[k, :] = x[2:]
        rec_qr[k, :] = q_d
        rec_qdr[k, :] = qd_d
        rec_tau[k, :] = tau
        rec_sat[k, 0] = out[OUT_SAT] != 0.0
        rec_sat[k, 1] = out[OUT_SAT + 1] != 0.0
        # True LOS error (rot is the stage table's row: used before the plant step refills it).
        u_true = np.empty(3)
        lv = los_vector(x[:2])
        for i in range(3):
            u_true[i] = rot[i, 0] * lv[0] + rot[i, 1] * lv[1] + rot[i, 2] * lv[2]
        rec_los[k] = angle_between(u_true, u_w)
        for i in range(3):
            rec_los_err[k, i] = u_true[i] - u_w[i]
        x = plant_step_kernel(t, x, tau, dt, substeps, plant_params)
        if not np.all(np.isfinite(x)):
            return k
    return n


def simulate_los_hold(truth_params: GimbalParams, law: ControlLaw, motion: BaseMotion,
                      imu: ImuModel, stabilizer_cfg: StabilizerConfig, u_w, u_w_dot, u_w_ddot,
                      duration_s: float, *, stabilize=True, x0=None, dt_s: float = 1e-3,
                      substeps: int = 2, initial_azimuth_rad: float = 0.0,
                      encoder: EncoderConfig | None = None,
                      joint_world: JointWorld | None = None,
                      gravity_compensation: str = 'upright',
                      attitude: AttitudeSourceConfig | None = None,
                      payload_imu: PayloadImuConfig | None = None) -> ClosedLoopRun:
    """Compiled LOS-hold run: the law holds the world LOS ``u_w`` from IMU samples.

    Same timing and semantics as :func:`gimbal_loop.closed_loop.simulate` driven by
    :func:`gimbal_loop.experiments.shake_scenario`: at step ``k`` the IMU samples the base at
    ``t_k``, the stabilizer turns it into ``(q_d, qd_d, qdd_d)``, the law sees the encoder's
    measurement of the state, and its torque is held over the step (``substeps`` RK4 steps).
    ``law`` and ``imu`` are advanced in place (integrals, ``pi_hat``, the IMU bias walk and
    random stream).

    Parameters
    ----------
    truth_params : GimbalParams
        The plant.
    law : ControlLaw
        A law of :mod:`gimbal_control.laws` (its own nominal model); reset first.
    motion : BaseMotion
        Prescribed base motion.
    imu : ImuModel
        IMU error model (``latency_s`` must be 0).
    stabilizer_cfg : StabilizerConfig
        Outer-loop settings.
    u_w, u_w_dot, u_w_ddot : array (3,)
        World LOS target and its derivatives (1, 1/s, 1/s^2).
    duration_s, dt_s : float
        Run length and control period (s).
    substeps : int
        RK4 substeps per period.
    stabilize : bool or str
        The ``stabilization`` mode (:data:`los_stabilizer.payload_reference.STABILIZATION_MODES`;
        ``True``/``False``: ``indirect``/``off``). ``direct`` and ``hybrid`` take the payload
        gyro of ``payload_imu`` (sampled every step, no latency) from the first step on.
    x0 : array (4,), optional
        Initial ``[q, q_dot]``; default the reference at ``t = 0`` at rest.
    initial_azimuth_rad : float
        Azimuth the IK starts continuous with.
    encoder : EncoderConfig, optional
        The joint encoder the law reads (default ideal: the true state).
    joint_world : JointWorld, optional
        The truth's friction, cable and drive (:mod:`gimbal_sim.joint_world`; its state array
        is advanced in place); default the ideal ones, the URDF's friction.
    gravity_compensation : str
        The law's gravity: ``upright`` (default), ``attitude`` or ``specific_force``
        (:mod:`gimbal_control.gravity`, from the IMU samples).
    attitude : AttitudeSourceConfig, optional
        The outer loop's ``attitude.*`` (default: the IMU's attitude).
    payload_imu : PayloadImuConfig, optional
        The payload IMU of ``direct``/``hybrid`` (default ``PayloadImuConfig()``: tactical).

    Raises
    ------
    CompiledLoopError
        For an IMU with latency or a law this loop does not know.
    FloatingPointError
        If the plant state becomes non-finite.
    """
    mode = stabilization_mode(stabilize)
    payload = PayloadImu(payload_imu or PayloadImuConfig(enabled=True),
                         GimbalFrames.from_urdf().camera.rotation, truth_params.gravity_m_s2)
    if mode in PAYLOAD_MODES and (payload.model.cfg.latency_s != 0.0 or
                                  abs(payload.model.cfg.rate_hz * dt_s - 1.0) > 1e-9):
        raise CompiledLoopError('the compiled loop samples the payload IMU every step without '
                                'latency: payload_imu.rate_hz = 1 / dt_s, latency 0')
    if imu.cfg.latency_s != 0.0:
        raise CompiledLoopError('the compiled loop has no IMU latency queue; use latency_s = 0')
    require_one_of('law', law.name, tuple(LAWS), CompiledLoopError)
    require_one_of('gravity_compensation', gravity_compensation, GRAVITY_COMPENSATION,
                   CompiledLoopError)
    n = int(round(duration_s / dt_s))
    law.reset()
    plant_params = CompiledPlant(truth_params, motion, joint_world, substeps).params
    enc = Encoder(encoder or EncoderConfig())
    imu_z = imu.rng.standard_normal((n, imu.cfg.draws_per_sample))
    imu_args = imu.kernel_args
    lo, hi = stabilizer_cfg.elevation_limits_rad
    stab_args = (float(stabilizer_cfg.accel_filter_time_constant_s), np.zeros(3), np.zeros(1),
                 float(initial_azimuth_rad), float(lo), float(hi),
                 float(stabilizer_cfg.max_rate_rad_s),
                 float(stabilizer_cfg.max_acceleration_rad_s2),
                 float(stabilizer_cfg.singularity_damping),
                 float(stabilizer_cfg.singularity_region))
    f = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    dummy_ct, dummy_ad = _dummy_args()
    ct_args = _writable(law.kernel_args()) if isinstance(law, ComputedTorqueLaw) else dummy_ct
    ad_args = _writable(law.kernel_args()) if isinstance(law, AdaptiveLaw) else dummy_ad
    if x0 is None:
        raise CompiledLoopError('x0 is required (the reference at t = 0)')
    rec = {k: np.zeros((n, 2)) for k in ('q', 'qd', 'qr', 'qdr', 'tau')}
    sat = np.zeros((n, 2), dtype=np.bool_)
    extra = np.zeros((n, len(law.extra_names)))
    los, los_err = np.zeros(n), np.zeros((n, 3))
    att_args = AttitudeSource(attitude or AttitudeSourceConfig()).kernel_args()
    payload_code = PAYLOAD_HYBRID if mode == 'hybrid' else (
        PAYLOAD_DIRECT if mode == 'direct' else PAYLOAD_NONE)
    payload_z = (payload.model.rng.standard_normal((n, payload.model.cfg.draws_per_sample))
                 if payload_code != PAYLOAD_NONE else np.zeros((1, imu_z.shape[1])))
    hybrid_gain = (1.0 / stabilizer_cfg.hybrid_time_constant_s if mode == 'hybrid' else 0.0)
    done = compiled(_los_hold_loop)(
        n, float(dt_s), int(substeps), f(x0), plant_params, imu_z, imu_args, enc.kernel_args,
        att_args, f(u_w), f(u_w_dot), f(u_w_ddot), stab_args, mode == 'indirect',
        GRAVITY_COMPENSATION.index(gravity_compensation), float(law.nominal.gravity_m_s2),
        LAWS[law.name].code, law.model.packed, ct_args, ad_args, payload_code, payload_z,
        payload.model.kernel_args, f(payload.camera_rotation), np.eye(3), float(hybrid_gain),
        rec['q'], rec['qd'], rec['qr'], rec['qdr'], rec['tau'], sat, extra, los, los_err)
    if done < n:
        raise FloatingPointError(f'plant state became non-finite at t = {done * dt_s:.4f} s')
    return ClosedLoopRun(np.arange(n) * dt_s, rec['q'], rec['qd'], rec['qr'], rec['qdr'],
                         rec['tau'], sat, extra, los, los_err)


def _writable(args):
    """Read-only settings arrays (frozen configs) copied, so that every law compiles to one
    signature; the writable state arrays are passed as they are (updated in place)."""
    return type(args)(*(np.array(a, dtype=float) if isinstance(a, np.ndarray) and
                        not a.flags.writeable else a for a in args))


def _dummy_args():
    """Typed placeholders for the law kernel not in use (numba needs both argument tuples)."""
    z2, z16 = np.zeros(2), np.zeros(16)
    ct = ComputedTorqueArgs(z2, z2, z2, 1.0, np.ones(2), 1.0, np.zeros(3), z2.copy(), z2.copy(),
                            z2.copy(), False, np.zeros((2, 6)), 1.0, 1.0, False, np.eye(2))
    ad = AdaptiveArgs(z2, z2, 1.0, np.ones(2), 1.0, np.zeros(3), z16, z16.copy(), z16.copy(),
                      z16.copy(), np.zeros((2, 16)))
    return ct, ad
