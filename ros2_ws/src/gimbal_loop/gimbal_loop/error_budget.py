"""The LOS error budget of a world: each error source alone, then all together, per law.

``python -m gimbal_loop.error_budget [--world realistic] [--gains tuned|paper] [--out DIR]
[--duration S]`` runs the standard shake (0.05 rad at 1 Hz on roll, pitch and yaw, phases 0/1/2
rad; LOS held at azimuth 0.3, polar angle 1.2; the tuned gains by default, the paper's section-6
gains with ``--gains paper``; the controller's model 30 % off in inertia and the URDF's
friction) on the compiled offline loop (the nodes' kernels, :mod:`gimbal_loop.compiled_loop`)
with the ideal world plus one source of the chosen world at a time, then with the whole world
(on the IMU's attitude, and on the stabilizer's own estimate), and writes ``error_budget.md``,
``error_budget.json`` and ``error_budget.png`` (a bar chart).

The sources are groups of the world file's simulator parameters (:data:`SOURCES`); each is
applied alone on the ideal world. Two are split out of the friction group: the *mismatch*
(the world's sliding levels, no stiction: ``stribeck`` with the static level at the Coulomb
level) and the *stiction* (the controller's own sliding levels plus the world's breakaway and
bristles: ``lugre``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time

from gimbal_control.laws.settings import GAIN_SETS
from gimbal_model.checks import require_one_of
from gimbal_model.params import GimbalParams
from gimbal_sim.parameters import simulator_config
from gimbal_sim.simulator import SimulatorConfig
from gimbal_sim.worlds import apply_world, world_values

from los_stabilizer.attitude_source import AttitudeSourceConfig

from los_stabilizer.payload_reference import STABILIZATION_MODES

from .experiments import metrics, shake_scenario

LAWS = ('inverse_dynamics', 'robust', 'adaptive')


def _keys(values: dict, *prefixes) -> dict:
    return {k: v for k, v in values.items() if k.startswith(prefixes)}


def sources(world: dict) -> dict[str, dict]:
    """``{source: flat simulator parameters}`` of the world's flat ``world`` values, each to be
    applied alone on the ideal world."""
    urdf = GimbalParams.from_urdf()
    friction = _keys(world, 'friction.')
    imu_grade = world.get('imu.grade', 'custom')
    out = {}
    if friction.get('friction.model', 'nominal') != 'nominal':
        out['friction mismatch'] = {**friction, 'friction.model': 'stribeck',
                                    'friction.static_nm': friction['friction.coulomb_nm']}
        out['stiction'] = {**friction, 'friction.model': 'lugre',
                           'friction.coulomb_nm': urdf.coulomb_friction_nm.tolist(),
                           'friction.viscous_nm_s_rad': urdf.viscous_friction_nm_s_rad.tolist()}
    out['cable'] = _keys(world, 'cable.')
    out['drive lag, Kt, current limit'] = _keys(
        world, 'drive.current_loop', 'drive.torque_constant', 'drive.current_limit')
    out['ripple'] = _keys(world, 'drive.ripple')
    out['quantization (DAC)'] = _keys(world, 'drive.dac')
    out['vibration x imbalance'] = _keys(world, 'base_motion.vibration')
    if imu_grade != 'custom':
        from gimbal_sim.imu_config import IMU_PRESETS
        p = IMU_PRESETS[imu_grade]
        out['gyro noise'] = {'imu.gyro_noise_density': p['gyro_noise_density_rad_s_sqrt_hz'],
                             'imu.accel_noise_density': p['accel_noise_density_m_s2_sqrt_hz'],
                             'imu.bandwidth_hz': p['bandwidth_hz']}
        out['gyro bias'] = {'imu.gyro_bias_instability': p['gyro_bias_instability_rad_s'],
                            'imu.gyro_turn_on_bias': p['gyro_turn_on_bias_rad_s'],
                            'imu.gyro_scale_factor_error': p['gyro_scale_factor_error'],
                            'imu.gyro_misalignment_rad': p['gyro_misalignment_rad']}
        estimator = {'imu.attitude': 'estimated',
                     'imu.estimator_kp_rad_s': p['estimator_kp_rad_s'],
                     'imu.estimator_ki_rad_s2': p['estimator_ki_rad_s2'],
                     'imu.heading_gain_rad_s': p['heading_gain_rad_s'],
                     'imu.heading_noise_rad': 0.0}
        out['attitude estimate: filter'] = {
            **estimator, 'imu.accel_noise_density': p['accel_noise_density_m_s2_sqrt_hz']}
        out['attitude estimate: accelerometer bias'] = {
            **estimator, 'imu.accel_bias': p['accel_bias_m_s2']}
        out['attitude estimate: heading aid'] = {
            **estimator, 'imu.heading_noise_rad': p['heading_noise_rad']}
    out['encoder'] = _keys(world, 'encoder.')
    return {k: v for k, v in out.items() if v}


def run_budget(world_name: str = 'realistic', duration_s: float = 10.0, laws=LAWS,
               stabilization: str = 'indirect', gains: str = 'tuned') -> list[dict]:
    """One row per (source, law): ``none`` (the ideal world), each source alone, ``all``, and
    ``all`` with the stabilizer estimating the attitude itself from the raw gyro and
    accelerometer (``attitude.source: estimate``) instead of taking the IMU's. In the
    ``direct`` and ``hybrid`` modes the payload gyro of the world is one more source.
    ``gains``: the gain set of every law (:data:`GAIN_SETS`)."""
    require_one_of('gains', gains, GAIN_SETS, ValueError)
    world = world_values(world_name)
    extra = {}
    if stabilization in ('direct', 'hybrid'):
        extra['payload gyro'] = {'payload_imu.grade': world.get('payload_imu.grade', 'tactical')}
    cases = {'none (ideal world)': {}, **sources(world), **extra, f'all ({world_name})': world}
    own = f"all ({world_name}), the stabilizer's own attitude estimate"
    rows = []
    for name, flat in {**cases, own: world}.items():
        cfg = apply_world(SimulatorConfig(), simulator_config(flat))
        attitude = AttitudeSourceConfig('estimate' if name == own else 'imu')
        for law in laws:
            t0 = time.perf_counter()
            m = metrics(shake_scenario(law, gains, stabilization, duration_s, engine='compiled',
                                       world=cfg, attitude=attitude))
            rows.append(dict(source=name, law=law, gains=gains,
                             wall_s=time.perf_counter() - t0, parameters=flat, **m))
    return rows


def table(rows, laws=LAWS) -> str:
    """LOS error RMS / jitter RMS (mrad) per source and law."""
    lines = ['| source | ' + ' | '.join(f'{law}: LOS RMS / jitter (mrad)' for law in laws) + ' |',
             '|---|' + '---:|' * len(laws)]
    by = {(r['source'], r['law']): r for r in rows}
    for source in dict.fromkeys(r['source'] for r in rows):
        cells = [f"{by[(source, law)]['los_rms_mrad']:.3f} / "
                 f"{by[(source, law)]['los_jitter_rms_mrad']:.3f}" if (source, law) in by else '-'
                 for law in laws]
        lines.append(f'| {source} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def bar_chart(rows, path: str, laws=LAWS, gains: str = 'tuned') -> None:
    """Horizontal bar chart of the budget's LOS RMS (mrad) per source and law, saved to
    ``path`` (PNG); ``gains`` names the gain set on the axis.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    names = list(dict.fromkeys(r['source'] for r in rows))
    by = {(r['source'], r['law']): r['los_rms_mrad'] for r in rows}
    fig, ax = plt.subplots(figsize=(10, 5))
    width = 0.8 / len(laws)
    y = np.arange(len(names))
    for i, law in enumerate(laws):
        ax.barh(y + i * width, [by.get((n, law), math.nan) for n in names], width, label=law)
    ax.set_yticks(y + 0.4 - width / 2, names)
    ax.invert_yaxis()
    ax.set_xscale('log')
    ax.set_xlabel(f'true LOS error RMS (mrad), standard shake, {gains} gains')
    ax.axvline(1.0, color='k', lw=0.8, ls='--')
    ax.legend()
    ax.grid(True, axis='x', which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Command line of ``python -m gimbal_loop.error_budget``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--world', default='realistic',
                    help='world preset or file (default realistic)')
    ap.add_argument('--duration', type=float, default=10.0, help='sim seconds per run (10)')
    ap.add_argument('--stabilization', default='indirect', choices=STABILIZATION_MODES[1:],
                    help='the stabilizer mode (default indirect, the paper\'s)')
    ap.add_argument('--gains', default='tuned', choices=GAIN_SETS,
                    help='gain set of every law (default tuned; paper: section 6)')
    ap.add_argument('--out', default=os.path.join('runs', time.strftime('%Y%m%d-%H%M%S')),
                    help='output folder (default runs/<timestamp>)')
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    rows = run_budget(args.world, args.duration, stabilization=args.stabilization,
                      gains=args.gains)
    options = ''.join(f' --{k} {v}' for k, v, default in (
        ('world', args.world, None), ('gains', args.gains, 'tuned'),
        ('stabilization', args.stabilization, 'indirect')) if v != default)
    text = (f'# LOS error budget: world {args.world}, standard shake, {args.duration:g} s, '
            f'{args.gains} gains, stabilization {args.stabilization}\n\nEach source of the world '
            f'alone on the ideal world, then all of them (compiled offline loop; '
            f'`python -m gimbal_loop.error_budget{options}`). LOS RMS: the true LOS against the '
            f'world target; jitter: the same error about its mean (the constant pointing offset '
            f'removed).\n\n' + table(rows) + '\n')
    with open(os.path.join(args.out, 'error_budget.md'), 'w', encoding='utf-8') as fh:
        fh.write(text)
    with open(os.path.join(args.out, 'error_budget.json'), 'w', encoding='utf-8') as fh:
        json.dump(rows, fh, indent=2)
    bar_chart(rows, os.path.join(args.out, 'error_budget.png'), gains=args.gains)
    print(text)
    print(f'wrote {args.out}/error_budget.{{md,json,png}} ({time.perf_counter() - t0:.0f} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
