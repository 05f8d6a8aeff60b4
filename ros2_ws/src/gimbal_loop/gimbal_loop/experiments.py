"""The paper's section-6 experiments as offline closed-loop scenarios, and a summary table.

``python -m gimbal_loop.experiments [--out DIR]`` runs every scenario with every relevant law
(truth model with Coulomb friction and mass imbalance; controller model 30 % off in inertia),
prints the table and writes ``metrics.json``. This is the offline (no DDS) harness; the
recorded DDS runs with bags are not part of it.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import time

import numpy as np

from gimbal_control.laws import LAW_NAMES, make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.encoder import EncoderConfig
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import ImuConfig
from gimbal_sim.joint_world import JointWorld
from gimbal_sim.payload_imu import PayloadImuConfig
from gimbal_sim.simulator import SimulatorConfig
from gimbal_sim.worlds import apply_world, world_config
from los_stabilizer.attitude_source import AttitudeSourceConfig
from los_stabilizer.outer_loop import OuterLoop
from los_stabilizer.payload_reference import PAYLOAD_MODES, stabilization_mode
from los_stabilizer.stabilization import LosStabilizer, StabilizerConfig, world_target_derivatives
from los_stabilizer.trajectories import MultiAxisTrapezoid

from .closed_loop import simulate
from gimbal_analysis.metrics import high_frequency_rms, los_jitter_rms, rms, total_variation

STANDARD_SHAKE = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                                  frequency_hz=(1.0, 1.0, 1.0), phase_rad=(0.0, 1.0, 2.0))
LOS_TARGET = (0.3, 1.2)


def plant_and_model(inertia_error: float = 1.3):
    """``(truth, model)``: the URDF's gimbal, and the controller's model of it with every
    inertia scaled by ``inertia_error`` (the paper's 30 % model error by default).
    """
    truth = GimbalParams.from_urdf()
    return truth, truth.scaled_inertia(inertia_error)


def trapezoid_scenario(law_name: str, gains: str, duration_s: float = 4.0,
                       encoder: EncoderConfig | None = None, world: str | None = None):
    """Fig. 9-12: 1 rad at 0.5 rad/s and 0.8 rad/s^2 on both axes (starts at 0.2 s).

    ``encoder``: the joint encoder the law reads (default: the world's; ideal without a
    world). ``world``: a world preset (:mod:`gimbal_sim.worlds`; default the ideal one).
    """
    truth, nominal = plant_and_model()
    traj = MultiAxisTrapezoid([0.0, 0.5], [1.0, 1.5], 0.5, 0.8)
    law = make_law(law_name, nominal, load_gain_set(gains))
    return simulate(truth, law, lambda t, x: traj.sample(t - 0.2), duration_s, encoder=encoder,
                    world=world, plant_backend='closed_form' if world else 'pinocchio')


def shake_scenario(law_name: str, gains: str, stabilize, duration_s: float = 10.0,
                   motion_cfg: BaseMotionConfig = STANDARD_SHAKE, truth=None,
                   imu_cfg: ImuConfig | None = None,
                   stabilizer_cfg: StabilizerConfig | None = None, engine: str = 'python',
                   world: str | SimulatorConfig | None = None,
                   gravity_compensation: str = 'upright',
                   attitude: AttitudeSourceConfig | None = None,
                   payload_imu: PayloadImuConfig | None = None):
    """LOS held at ``LOS_TARGET`` (world frame) while the base moves; IMU-driven outer loop.

    ``stabilize``: the ``stabilization`` mode (``off``, ``indirect``, ``direct``, ``hybrid``;
    ``True``/``False`` for ``indirect``/``off``). ``payload_imu``: the payload IMU of the
    payload modes (default: the world's grade, enabled; the simulator's default grade,
    tactical, without a world).

    ``truth`` (default: the URDF) and ``imu_cfg`` (default: ``ImuConfig()``) let the Monte Carlo
    benchmark perturb the plant; the controller's model is always the URDF 30 % off.
    ``stabilizer_cfg`` (default ``StabilizerConfig()``) sets the outer loop. ``engine``:
    ``'python'`` (:func:`.closed_loop.simulate`: the nodes' cores on the one wiring, Pinocchio
    plant) or ``'compiled'``
    (:func:`.compiled_loop.simulate_los_hold`, the same kernels compiled with numba).
    ``world``: a world preset or a :class:`SimulatorConfig` whose truth side (friction, cable,
    drive, vibration, IMU, encoder) is used (default: the ideal world, ``imu_cfg``).
    ``gravity_compensation``: the controller's gravity from the IMU
    (:mod:`gimbal_control.gravity`). ``attitude``: the outer loop's attitude source (default: the
    IMU's attitude); with ``estimate`` its heading starts at the base's true initial heading, as
    after a transfer alignment (its tilt comes from the first accelerometer sample).
    """
    if engine not in ('python', 'compiled'):
        raise ValueError(f"engine must be 'python' or 'compiled', got {engine!r}")
    stabilizer_cfg = stabilizer_cfg or StabilizerConfig()
    urdf_truth, nominal = plant_and_model()
    truth = urdf_truth if truth is None else truth
    sim_cfg = None
    if world is not None:
        world_cfg = world if isinstance(world, SimulatorConfig) else world_config(world)
        sim_cfg = apply_world(SimulatorConfig(base_motion=motion_cfg), world_cfg)
        motion_cfg = sim_cfg.base_motion
        imu_cfg = imu_cfg or sim_cfg.imu
    motion = BaseMotion(motion_cfg, truth.gravity_m_s2)
    u_w, ud, udd = world_target_derivatives(np.array(LOS_TARGET), np.zeros(2), np.zeros(2))
    # Start on the reference of t = 0 (the true base attitude), at its rate.
    base0 = motion(0.0)
    q0, qd0, _ = LosStabilizer(stabilizer_cfg, LOS_TARGET[0]).reference(
        u_w, ud, udd, base0.rotation_world_from_base, base0.angular_velocity_base_rad_s, 0.0)
    law = make_law(law_name, nominal, load_gain_set(gains))
    x0 = np.concatenate((q0, qd0))
    attitude = attitude or AttitudeSourceConfig()
    if attitude.estimate:
        r0 = base0.rotation_world_from_base
        attitude = dataclasses.replace(
            attitude, initial_heading_rad=float(math.atan2(r0[1, 0], r0[0, 0])))
    mode = stabilization_mode(stabilize)
    if payload_imu is None:
        payload_imu = dataclasses.replace(sim_cfg.payload_imu if sim_cfg else
                                          PayloadImuConfig(), enabled=True)
    if engine == 'compiled':
        from .compiled_loop import simulate_los_hold  # numba compiles on first use
        imu = ImuModel(imu_cfg or ImuConfig(), truth.gravity_m_s2, motion)
        extra = {} if sim_cfg is None else dict(
            encoder=sim_cfg.encoder,
            joint_world=JointWorld(truth, sim_cfg.friction, sim_cfg.cable, sim_cfg.drive))
        return simulate_los_hold(truth, law, motion, imu, stabilizer_cfg, u_w, ud, udd,
                                 duration_s, stabilize=mode, x0=x0,
                                 initial_azimuth_rad=LOS_TARGET[0],
                                 gravity_compensation=gravity_compensation,
                                 attitude=attitude, payload_imu=payload_imu, **extra)
    # The outer loop of the stabilizer node, holding the LOS target from the start.
    outer = OuterLoop(stabilizer_cfg, stabilization=mode, attitude=attitude)
    outer.initialize(0.0, q0, base0.rotation_world_from_base)
    payload = payload_imu if mode in PAYLOAD_MODES else None
    if sim_cfg is None:
        return simulate(truth, law, outer, duration_s, x0=x0, base_motion=motion_cfg,
                        imu=imu_cfg, gravity_compensation=gravity_compensation,
                        payload_imu=payload)
    return simulate(truth, law, outer, duration_s, x0=x0, base_motion=motion_cfg, imu=imu_cfg,
                    plant_backend='closed_form', world=sim_cfg,
                    gravity_compensation=gravity_compensation, payload_imu=payload)


def metrics(run) -> dict:
    """Per-axis tracking error, LOS error, torque RMS / total variation, saturation fraction."""
    err = run.error_rad
    out = {'tracking_rms_mrad': (rms(err) * 1e3).tolist(),
           'tracking_max_mrad': (np.abs(err).max(0) * 1e3).tolist(),
           'tracking_p95_mrad': (np.percentile(np.abs(err), 95, axis=0) * 1e3).tolist(),
           'torque_rms_nm': rms(run.torque_nm).tolist(),
           'torque_total_variation_nm': total_variation(run.torque_nm).tolist(),
           'torque_hf_rms_nm': high_frequency_rms(run.torque_nm).tolist(),
           'saturation_fraction': float(run.saturated.any(axis=1).mean())}
    if run.los_error_rad is not None:
        los = run.los_error_rad
        out.update({'los_rms_mrad': float(rms(los) * 1e3), 'los_max_mrad': float(los.max() * 1e3),
                    'los_p95_mrad': float(np.percentile(los, 95) * 1e3)})
        if run.los_error_vector is not None:
            v = run.los_error_vector
            out.update({'los_jitter_rms_mrad': los_jitter_rms(v) * 1e3,
                        'los_offset_mrad': float(np.linalg.norm(v.mean(axis=0)) * 1e3)})
    return out


def run_all() -> list[dict]:
    """Every experiment of the offline suite: the trapezoid with both gain sets and every
    law, the shake with and without stabilization; one metrics row each, with its wall time.
    """
    rows = []
    for gains in ('paper', 'tuned'):
        for law in LAW_NAMES:
            t0 = time.perf_counter()
            m = metrics(trapezoid_scenario(law, gains))
            rows.append(dict(scenario='trapezoid', gains=gains, law=law,
                             wall_s=time.perf_counter() - t0, **m))
    for law in LAW_NAMES:
        for stabilize in (True, False):
            t0 = time.perf_counter()
            m = metrics(shake_scenario(law, 'tuned', stabilize))
            rows.append(dict(scenario='shake_hold' + ('' if stabilize else '_unstabilized'),
                             gains='tuned', law=law, wall_s=time.perf_counter() - t0, **m))
    return rows


#: Encoders of the study: ideal, then 19 and 16 bits per revolution (velocity from the
#: differenced counts through a 2 ms low-pass). 16 bits is a low-cost gimbal encoder or a
#: resolver-to-digital converter; 19-23 bits a precision one.
ENCODER_STUDY = (('ideal', None), ('19 bit', EncoderConfig(19, 0.002)),
                 ('16 bit', EncoderConfig(16, 0.002)))


def encoder_study(gains: str = 'paper') -> list[dict]:
    """Torque high-frequency activity per law on the trapezoid, per joint encoder.

    The paper attributes the robust law's busier torque (Fig. 10b, 12b) to its high-gain
    rejection acting on what the model misses; this study shows how much of it appears with an
    ideal sensor and with quantized encoders (the angle to 1 count, the rate differenced).
    """
    rows = []
    for label, enc in ENCODER_STUDY:
        for law in LAW_NAMES:
            m = metrics(trapezoid_scenario(law, gains, encoder=enc))
            rows.append(dict(scenario=f'trapezoid, encoder {label}', gains=gains, law=law, **m))
    return rows


def filter_study(taus_s=(0.005, 0.01, 0.02, 0.04, 0.08), duration_s: float = 6.0) -> list[dict]:
    """LOS error against torque activity for the stabilizer's angular-acceleration filter.

    The feedforward ``u_B_ddot`` needs the base angular acceleration, a dirty derivative of the
    gyro with time constant ``tau`` (``accel_filter_time_constant_s``): a short ``tau`` passes
    gyro noise into the torque, a long one delays the feedforward. Standard shake, tuned gains.
    """
    rows = []
    for tau in taus_s:
        cfg = StabilizerConfig(accel_filter_time_constant_s=tau)
        for law in ('robust', 'adaptive'):
            m = metrics(shake_scenario(law, 'tuned', True, duration_s, stabilizer_cfg=cfg))
            rows.append(dict(scenario=f'shake, accel filter {tau * 1e3:g} ms', gains='tuned',
                             law=law, **m))
    return rows


def table(rows) -> str:
    """The rows of :func:`run_all` as a fixed-width text table."""
    head = (f"{'scenario':26s} {'gains':6s} {'law':17s} {'trk rms az/el mrad':>20s} "
            f"{'LOS rms mrad':>12s} {'tau TV az/el N m':>18s} {'tau HF az/el N m':>17s} "
            f"{'sat':>5s}")
    lines = [head, '-' * len(head)]
    for r in rows:
        trk = '{:.4f}/{:.4f}'.format(*r['tracking_rms_mrad'])
        tv = '{:.2f}/{:.2f}'.format(*r['torque_total_variation_nm'])
        los = f"{r['los_rms_mrad']:.3f}" if 'los_rms_mrad' in r else '-'
        hf = '{:.4f}/{:.4f}'.format(*r['torque_hf_rms_nm'])
        lines.append(f"{r['scenario']:26s} {r['gains']:6s} {r['law']:17s} {trk:>20s} {los:>12s} "
                     f"{tv:>18s} {hf:>17s} {r['saturation_fraction']:5.3f}")
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_loop paper_experiments_offline``; returns the status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=os.path.join('runs', time.strftime('%Y%m%d-%H%M%S')),
                    help='output folder (default runs/<timestamp>)')
    study = ap.add_mutually_exclusive_group()
    study.add_argument('--encoder-study', action='store_true',
                       help='only the torque activity per law with ideal, 19- and 16-bit encoders')
    study.add_argument('--filter-study', action='store_true',
                       help="only LOS error vs torque activity over the stabilizer's "
                            'acceleration filter time constant')
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    rows = encoder_study() if args.encoder_study else \
        filter_study() if args.filter_study else run_all()
    with open(os.path.join(args.out, 'metrics.json'), 'w') as fh:
        json.dump(rows, fh, indent=2)
    text = table(rows)
    with open(os.path.join(args.out, 'summary.txt'), 'w') as fh:
        fh.write(text + '\n')
    print(text)
    print(f'\nwrote {args.out}/metrics.json and summary.txt')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
