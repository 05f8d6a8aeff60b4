"""Benchmark: offline closed loop (plant + controller + stabilizer, one process, no DDS).

Run: scripts/bench_offline.sh [--engine compiled|python|both] [--world NAME]
[--monte-carlo N ...]. Prints

* throughput: simulated seconds per wall second at 1 kHz for the standard shake (median of
  repeats) per law and engine. ``compiled`` is :mod:`gimbal_loop.compiled_loop` (the same
  kernels compiled with numba; its first call, compile or cache load, is timed separately, and
  the scenario set-up is split off); ``python`` is :func:`gimbal_loop.closed_loop.simulate`
  with the Pinocchio plant, with the split between plant, law and outer loop from a profile;
* Monte Carlo (``--monte-carlo N``): N runs per law of :mod:`gimbal_loop.monte_carlo`
  (perturbed inertia, friction, imbalance and IMU noise, seeded), on a local process pool or
  ``--mc-executor dask``; the LOS spread per law and the wall cost per run as N grows (2
  workers).
"""
import argparse
import cProfile
import math
import os
import pstats
import statistics
import sys
import time

import numba
import numpy as np

from gimbal_model.jit import kernel_cache_dir
from gimbal_loop.experiments import shake_scenario
from gimbal_loop.monte_carlo import draws, run_campaign, summarize, table
from gimbal_control.laws import LAW_NAMES
from gimbal_model.params import GimbalParams
from gimbal_sim.imu_config import ImuConfig


WORLD = None  # --world: every model of a world preset on (gimbal_sim.worlds)


def shake_run(law_name, truth, imu_cfg, duration_s=10.0, engine='python'):
    """The standard shake on ``engine`` (``python`` or ``compiled``), tuned gains, stabilized."""
    return shake_scenario(law_name, 'tuned', True, duration_s, truth=truth,
                          imu_cfg=None if WORLD else imu_cfg, engine=engine, world=WORLD)


def timed(fn, repeat):
    """Median wall time (s) of ``repeat`` calls of ``fn``."""
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


@numba.njit(cache=False)
def _floor_kernel(n):
    """A fixed compiled workload: ``n`` libm sines and ``n`` 4-element array allocations."""
    acc = 0.0
    for k in range(n):
        acc += math.sin(1e-3 * k)
        a = np.empty(4)
        a[0] = acc
        acc += a[0] * 1e-9
    return acc


def machine_floor(repeat=5, n=1_000_000):
    """Nanoseconds per (sine + small allocation) of :func:`_floor_kernel`, median of ``repeat``:
    the machine's speed in the same minutes as the throughput figures, to compare them across
    machines and days (the same code runs 1.5x apart on two days of one machine kind)."""
    _floor_kernel(10)
    return 1e9 * timed(lambda: _floor_kernel(n), repeat) / n


def bench_compiled(truth, repeat, duration_s):
    """Print the compiled loop's first-call time, then per law its throughput over the whole
    ``duration_s`` scenario and over the loop alone (set-up subtracted), medians of ``repeat``.
    """
    t0 = time.perf_counter()
    shake_run('robust', truth, ImuConfig(), 0.01, 'compiled')
    print(f'compiled: first call (numba compile, or load from the cache in '
          f'{kernel_cache_dir()}): {time.perf_counter() - t0:.2f} s')
    for law in LAW_NAMES:
        setup = timed(lambda: shake_run(law, truth, ImuConfig(), 0.001, 'compiled'), repeat)
        total = timed(lambda: shake_run(law, truth, ImuConfig(), duration_s, 'compiled'), repeat)
        loop = total - setup
        print(f'throughput compiled {law:17s} (world {WORLD or "ideal"}): '
              f'{duration_s / total:6.1f} x real time for the '
              f'whole {duration_s:.0f} s scenario (median of {repeat}; goal >= 50 x); loop alone '
              f'{duration_s / loop:6.1f} x ({1e6 * loop / (1000 * duration_s):.1f} us per 1 kHz '
              f'step), set-up {1e3 * setup:.0f} ms')


def bench_python(truth, repeat):
    """Print the Python loop's throughput per law (5 s runs, medians of ``repeat``), then the
    share of a step each part takes in one profiled robust run (cProfile, cumulative).
    """
    for law in LAW_NAMES:
        med = timed(lambda: shake_run(law, truth, ImuConfig(), 5.0), repeat)
        print(f'throughput python   {law:17s}: {5.0 / med:6.2f} x real time (median of {repeat}, '
              f'{1e6 * med / 5000:.0f} us per 1 kHz step)')
    prof = cProfile.Profile()
    prof.enable()
    shake_run('robust', truth, ImuConfig(), 2.0)
    prof.disable()
    stats = pstats.Stats(prof)
    # (file suffix, function) of each part; cumulative times overlap (the plant calls the
    # base motion, the outer loop calls the kinematics), so the shares do not sum to 100 %.
    parts = {'plant (truth RK4)': ('integrators.py', 'rk4_step'),
             'law': ('', 'compute'), 'outer loop': ('stabilization.py', 'reference'),
             'IMU': ('imu.py', 'measure'), 'base motion': ('base_motion.py', '__call__')}
    cum = {k: max((v[3] for (f, l, fn), v in stats.stats.items()
                   if fn == name and f.endswith(suffix)), default=None)
           for k, (suffix, name) in parts.items()}
    run_total = max(v[3] for (f, l, fn), v in stats.stats.items() if fn == 'simulate')
    # A part whose function the run no longer calls says so, rather than 0 %.
    print('profile of one python robust run (cumulative share of simulate): ' +
          ', '.join(f'{k} ' + ('not in the profile' if c is None
                               else f'{100 * c / run_total:.0f} %') for k, c in cum.items()))


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser()
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--engine', choices=('compiled', 'python', 'both'), default='both')
    ap.add_argument('--duration', type=float, default=20.0,
                    help='simulated seconds per compiled throughput run')
    ap.add_argument('--monte-carlo', type=int, nargs='*', default=[],
                    help='Monte Carlo sizes N (e.g. 4 8 16)')
    ap.add_argument('--mc-duration', type=float, default=4.0)
    ap.add_argument('--mc-executor', choices=('local', 'dask'), default='local',
                    help='Monte Carlo on a local process pool or a dask LocalCluster')
    ap.add_argument('--world', default=None,
                    help='world preset (ideal, realistic, harsh): its friction, cable, drive, '
                         'vibration, IMU grade and encoder on (default: the ideal models)')
    args = ap.parse_args()
    global WORLD
    WORLD = args.world
    truth = GimbalParams.from_urdf()
    print(f'machine: {os.cpu_count()} cores, python {sys.version.split()[0]}, '
          f'numba {numba.__version__}')
    if args.engine in ('compiled', 'both'):
        print(f'machine floor: {machine_floor():.1f} ns per sine + 4-element allocation '
              f'(compiled, median of 5; lower is faster)')
        bench_compiled(truth, args.repeat, args.duration)
        print(f'machine floor after: {machine_floor():.1f} ns')
    if args.engine in ('python', 'both'):
        bench_python(truth, args.repeat)
    for n in args.monte_carlo:
        campaign = draws(LAW_NAMES, WORLD or 'ideal', n)
        t0 = time.perf_counter()
        results = run_campaign(campaign, args.mc_duration, executor=args.mc_executor,
                               workers=2, progress=False)
        wall = time.perf_counter() - t0
        print(f'\nMonte Carlo N={n} per law ({len(campaign)} runs of {args.mc_duration} s, '
              f'{args.mc_executor}, 2 workers, gimbal_loop.monte_carlo): {wall:.1f} s wall, '
              f'{wall / len(campaign):.3f} s per run')
        print(table(summarize(results)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
