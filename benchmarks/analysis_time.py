"""Benchmark: analysis time of a 60 s bag (issue 6 goal: under 5 s).

Run: scripts/bench_analysis.sh. Records one 60 s shake_hold run in lockstep (unless --bag is
given), then times the analysis (metrics + plots) N times and prints the median and spread.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from gimbal_analysis.analyze import analyze

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser()
    ap.add_argument('--bag', help='existing bag folder (default: record a 60 s run)')
    ap.add_argument('--repeat', type=int, default=5)
    args = ap.parse_args()
    bag = args.bag
    if bag is None:
        out = tempfile.mkdtemp(prefix='bench-analysis-')
        t0 = time.perf_counter()
        subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--scenario',
                        'shake_hold', '--duration', '60', '--out', out], check=True,
                       stdout=subprocess.DEVNULL)
        print(f'recorded a 60 s lockstep run in {time.perf_counter() - t0:.1f} s wall')
        bag = os.path.join(out, 'bag')
    times = []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as res:
            t0 = time.perf_counter()
            analyze([bag], res, plots=True, progress=False)
            times.append(time.perf_counter() - t0)
    size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
    print(f'bag {bag}: {size / 1e6:.1f} MB')
    print(f'analysis (metrics + 4 plots), {args.repeat} runs: '
          f'median {statistics.median(times):.2f} s,'
          f' min {min(times):.2f} s, max {max(times):.2f} s (goal < 5 s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
