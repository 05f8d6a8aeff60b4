"""How much of the LOS error to a region of interest the base IMU's attitude alone causes, per
IMU seed and estimator: the simulator's IMU (no gimbal, no controller) over a scenario's flight,
and the pointing error of an ideal gimbal aimed with the IMU's attitude instead of the truth's.

For a base attitude estimate ``R_hat`` and the unit vector ``d`` from the vehicle to the ROI
(world), an ideal gimbal points the body direction ``R_hat^T d``, which is ``R R_hat^T d`` in
the world: the error is ``angle(R R_hat^T d, d)``. ROS-free; reads the world and scenario files
the nodes read.

    python -m gimbal_loop.attitude_study --world realistic --scenario orbit_roi --seeds 1-16 \\
        [--estimator complementary|gnss_ins] [--duration 8] [--settle 2] [-p imu.NAME=VALUE]
"""
from __future__ import annotations

import argparse
import math
import os
import statistics

import numpy as np
import yaml

from gimbal_model.params import GimbalParams
from gimbal_sim.parameters import simulator_config
from gimbal_sim.simulator import Simulator
from gimbal_sim.worlds import world_values


def scenario_values(name: str) -> dict:
    """The simulator parameters of scenario ``name`` (``gimbal_analysis`` share)."""
    from ament_index_python.packages import get_package_share_directory
    path = os.path.join(get_package_share_directory('gimbal_analysis'), 'config', 'scenarios',
                        f'{name}.yaml')
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    return dict((data.get('gimbal_sim') or {}).get('ros__parameters') or {})


def roi_attitude_error(values: dict, roi=(0.0, 0.0, 0.0), duration_s: float = 8.0,
                       settle_s: float = 2.0) -> dict:
    """RMS and max (rad) over ``[settle_s, duration_s]`` of the ROI pointing error of the
    module docstring, and the world-frame tilt RMS of the attitude estimate (rad), for the flat
    simulator parameters ``values``."""
    cfg = simulator_config(values)
    sim = Simulator(cfg, GimbalParams.from_urdf())
    roi = np.asarray(roi, dtype=float)
    errors, tilts = [], []
    for k in range(int(round(duration_s * cfg.rate_hz)) + 1):
        if sim.imu_due(k) is None:
            continue
        for s in sim.imu_ready(k):
            if s.t_s < settle_s:
                continue
            rot = np.asarray(sim.base_state(s.t_s).rotation_world_from_base)
            d = roi - np.asarray(sim.base_position(s.t_s)[0])
            d /= np.linalg.norm(d)
            e = rot @ (s.rotation_world_from_base.T @ d)
            errors.append(math.acos(min(1.0, float(e @ d))))
            m = s.rotation_world_from_base @ rot.T
            tilts.append(math.hypot(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0]) / 2)
    errors = np.array(errors)
    return {'rms_rad': math.sqrt(float(np.mean(errors ** 2))), 'max_rad': float(errors.max()),
            'tilt_rms_rad': math.sqrt(float(np.mean(np.square(tilts))))}


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv=None) -> int:
    """Command line of ``python -m gimbal_loop.attitude_study``; returns the exit status."""
    ap = argparse.ArgumentParser(prog='python -m gimbal_loop.attitude_study',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--world', default='realistic')
    ap.add_argument('--scenario', default='orbit_roi')
    ap.add_argument('--seeds', default='7', help='e.g. 1-16 or 3,7')
    ap.add_argument('--estimator', action='append', choices=('complementary', 'gnss_ins'),
                    help='repeat to compare (default: the scenario\'s)')
    ap.add_argument('--duration', type=float, default=8.0)
    ap.add_argument('--settle', type=float, default=2.0)
    ap.add_argument('-p', action='append', default=[], metavar='NAME=VALUE',
                    help='another simulator parameter (YAML value)')
    args = ap.parse_args(argv)
    values = world_values(args.world)
    values.update(scenario_values(args.scenario))
    for item in args.p:
        name, _, value = item.partition('=')
        values[name] = yaml.safe_load(value)
    estimators = args.estimator or [values.get('imu.estimator', 'complementary')]
    print(f'ROI pointing error from the base attitude alone, {args.world} + {args.scenario}, '
          f'{args.settle}-{args.duration} s (mrad RMS / max, tilt RMS)')
    summary = {}
    for est in estimators:
        rows = []
        for seed in _seeds(args.seeds):
            r = roi_attitude_error({**values, 'imu.estimator': est, 'imu.seed': seed},
                                   duration_s=args.duration, settle_s=args.settle)
            rows.append(r['rms_rad'])
            print(f'  {est:13s} seed {seed:3d}: {r["rms_rad"] * 1e3:7.3f} / '
                  f'{r["max_rad"] * 1e3:7.3f}, tilt {r["tilt_rms_rad"] * 1e3:7.3f}', flush=True)
        summary[est] = rows
    for est, rows in summary.items():
        ok = sum(r <= 2e-3 for r in rows)
        print(f'{est}: median {statistics.median(rows) * 1e3:.3f} mrad RMS, range '
              f'{min(rows) * 1e3:.3f}-{max(rows) * 1e3:.3f}, <= 2 mrad in {ok} of {len(rows)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
