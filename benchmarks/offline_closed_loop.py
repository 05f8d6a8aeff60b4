"""Benchmark: offline closed loop (plant + controller + stabilizer, one process, no DDS).

Run: scripts/bench_offline.sh [--monte-carlo N ...]. Prints

* throughput: simulated seconds per wall second at 1 kHz for the standard shake (median of
  repeats), with the split between plant, law and outer loop from a profile of one run;
* Monte Carlo (``--monte-carlo N``): N runs per law with perturbed inertia (+-20 %), Coulomb
  friction (0.02-0.06 N m), imbalance (CoM offsets +-3 mm) and IMU noise (x0.5-2), seeded;
  spread of tracking and LOS error per law, and the wall cost per run as N grows (2 workers).
"""
import argparse
import cProfile
import os
import pstats
import statistics
import sys
import time
from multiprocessing import Pool

import numpy as np

from gimbal_analysis.closed_loop import rms
from gimbal_analysis.experiments import shake_scenario
from gimbal_control.laws import LAW_NAMES
from gimbal_model.params import GimbalParams
from gimbal_sim.imu import ImuConfig


def shake_run(law_name, truth, imu_cfg, duration_s=10.0):
    return shake_scenario(law_name, 'tuned', True, duration_s, truth=truth, imu_cfg=imu_cfg)


def perturbed(seed):
    rng = np.random.default_rng(seed)
    p = GimbalParams.from_urdf().scaled_inertia(rng.uniform(0.8, 1.2))
    for i in range(2):
        p = p.with_link(i, com_m=rng.uniform(-0.003, 0.003, 3))
        p = p.with_joint(i, coulomb_friction_nm=rng.uniform(0.02, 0.06))
    imu = ImuConfig(gyro_noise_density_rad_s_sqrt_hz=1e-4 * rng.uniform(0.5, 2.0), seed=seed)
    return p, imu


def mc_job(args):
    law, seed, duration = args
    truth, imu = perturbed(seed)
    t0 = time.perf_counter()
    r = shake_run(law, truth, imu, duration)
    wall = time.perf_counter() - t0
    return law, float(np.max(rms(r.error_rad))), float(rms(r.los_error_rad)), \
        bool(r.saturated.any()), wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--monte-carlo', type=int, nargs='*', default=[],
                    help='Monte Carlo sizes N (e.g. 4 8 16)')
    ap.add_argument('--mc-duration', type=float, default=4.0)
    args = ap.parse_args()
    truth = GimbalParams.from_urdf()
    print(f'machine: {os.cpu_count()} cores, python {sys.version.split()[0]}')
    for law in LAW_NAMES:
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            shake_run(law, truth, ImuConfig(), 5.0)
            walls.append(time.perf_counter() - t0)
        med = statistics.median(walls)
        print(f'throughput {law:17s}: {5.0 / med:6.2f} x real time (median of {args.repeat}, '
              f'{1e6 * med / 5000:.0f} us per 1 kHz step; goal >= 50 x)')
    prof = cProfile.Profile()
    prof.enable()
    shake_run('robust', truth, ImuConfig(), 2.0)
    prof.disable()
    stats = pstats.Stats(prof)
    total = sum(v[3] for v in stats.stats.values() if v[3] > 0) or 1.0
    # (file suffix, function) of each part; cumulative times overlap (the plant calls the
    # base motion, the outer loop calls the kinematics), so the shares do not sum to 100 %.
    parts = {'plant (truth RK4)': ('integrators.py', 'integrate_zoh'),
             'law': ('', 'compute'), 'outer loop': ('stabilization.py', 'reference'),
             'IMU': ('imu.py', 'measure'), 'base motion': ('base_motion.py', '__call__')}
    cum = {k: max((v[3] for (f, l, fn), v in stats.stats.items()
                   if fn == name and f.endswith(suffix)), default=0.0)
           for k, (suffix, name) in parts.items()}
    run_total = max(v[3] for (f, l, fn), v in stats.stats.items() if fn == 'simulate')
    print('profile of one robust run (cumulative share of simulate): ' +
          ', '.join(f'{k} {100 * c / run_total:.0f} %' for k, c in cum.items()))
    for n in args.monte_carlo:
        jobs = [(law, 1000 + i, args.mc_duration) for law in LAW_NAMES for i in range(n)]
        t0 = time.perf_counter()
        with Pool(2) as pool:
            res = pool.map(mc_job, jobs)
        wall = time.perf_counter() - t0
        print(f'\nMonte Carlo N={n} per law ({len(jobs)} runs of {args.mc_duration} s, 2 workers):'
              f' {wall:.1f} s wall, {wall / len(jobs):.2f} s per run')
        for law in LAW_NAMES:
            trk = np.array([r[1] for r in res if r[0] == law]) * 1e3
            los = np.array([r[2] for r in res if r[0] == law]) * 1e3
            sat = sum(r[3] for r in res if r[0] == law)
            print(f'  {law:17s} tracking RMS (worse axis) mrad median/p90/max '
                  f'{np.median(trk):.3f}/{np.percentile(trk, 90):.3f}/{trk.max():.3f}; LOS RMS '
                  f'mrad {np.median(los):.3f}/{np.percentile(los, 90):.3f}/{los.max():.3f}; '
                  f'runs saturating {sat}/{n}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
