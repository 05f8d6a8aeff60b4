"""Benchmark: the bag round trip's timing, beside the machine's floor (issue #16).

Run: ``scripts/bench_replay.sh [--duration 10] [--runs 3] [--rate 1] [--bag BAG] [--spin-us US]
[--sched-slice-us US] [--rt-priority N] [--under-load N]``. Records a lockstep run of the
standard shake (``run_stack.sh --scenario shake_hold``; or takes ``--bag``), then ``--runs``
times plays it with ``bag_player --clock`` (the six 1 kHz topics the round-trip test plays) into
a fresh ``bag_recorder`` and compares the copy with the original
(:mod:`gimbal_analysis.round_trip`): every payload identical and in order, and the timing error
of the copy's log times (the recorder's DDS reception times) about their median shift,
p50/p99/max per run, for the joint states and the worst played topic; the player's own publish
lateness beside it; and in how many runs every topic met the goal (1 ms p99). The machine's
floor (the ping-pong of ``benchmarks/pingpong.py``, 5 s) is measured before and after the runs,
in the same minutes: a timing figure means something only beside it. ``--rt-priority N`` runs the
player (``--rt-priority``) and the recorder (``realtime_priority``) at SCHED_FIFO N; ``--spin-us``
goes to the player, ``--sched-slice-us`` to the player and the recorder (their defaults otherwise).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import NodeProcess, executable  # noqa: E402
from gimbal_analysis.round_trip import ROUND_TRIP_TOPICS as TOPICS, compare  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
ENV = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
#: The round trip's timing goal (#16): the copy's timing error about its median shift, p99, on
#: every played topic. Checked here, beside the floor, not by a timed test.
GOAL_P99_MS = 1.0


def record(out: Path, duration_s: float) -> Path:
    """Record a ``duration_s`` s lockstep ``shake_hold`` run under ``out``; returns its bag."""
    proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                           str(out), '--scenario', 'shake_hold', '--duration', str(duration_s)],
                          capture_output=True, text=True, env=ENV)
    if proc.returncode != 0:
        raise SystemExit(f'run_stack.sh failed:\n{proc.stdout}\n{proc.stderr}')
    return out / 'bag'


def one_round_trip(bag: Path, out: Path, rate: float, player_args, rt_priority=0,
                   recorder_slice_us=None) -> tuple:
    """Play ``bag`` at ``rate`` with ``--clock`` into a fresh ``bag_recorder`` writing under
    ``out``; returns the per-topic comparison of copy and original and the player's lateness
    line.
    """
    params = {'output_dir': str(out), 'wait_for_publishers_timeout_s': 0.0,
              'realtime_priority': rt_priority}
    if recorder_slice_us is not None:
        params['sched_slice_us'] = float(recorder_slice_us)
    recorder = NodeProcess('gimbal_analysis', 'bag_recorder', params)
    try:
        player = subprocess.run([executable('gimbal_analysis', 'bag_player'), str(bag),
                                 '--wait-for-subscribers', '1', '--clock', '--rate', str(rate),
                                 '--rt-priority', str(rt_priority), '--topics', *TOPICS,
                                 *player_args],
                                capture_output=True, text=True, env=ENV)
    finally:
        rc = recorder.stop(timeout=30)
    if player.returncode != 0 or rc != 0:
        raise SystemExit(f'round trip failed (player {player.returncode}, recorder {rc}):\n'
                         f'{player.stderr}\n{recorder.output()}')
    late = [ln.split(': ', 1)[1] for ln in player.stderr.splitlines()
            if 'publish time after the recorded time' in ln
            or 'garbage collections while playing' in ln]
    return compare(bag, out, TOPICS, rate), ('; '.join(late) if late else '?')


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=10.0, help='bag seconds to record')
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--rate', type=float, default=1.0)
    ap.add_argument('--bag', default=None, help='play this bag instead of recording one')
    ap.add_argument('--spin-us', type=float, default=None, help="the player's --spin-us")
    ap.add_argument('--delay', type=float, default=0.5,
                    help="the player's --delay (default 0.5 s, as in tests/test_bag_player.py: "
                         'the recorder matches the writers back before the first message)')
    ap.add_argument('--sched-slice-us', type=float, default=None,
                    help="the player's --sched-slice-us and the recorder's sched_slice_us "
                         "(default: theirs, 0: the kernel's)")
    ap.add_argument('--rt-priority', type=int, default=0,
                    help='SCHED_FIFO priority of the player and the recorder (0: default)')
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix='gimbal-bench-replay-'))
    try:
        run(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run(args, work: Path) -> None:
    """The benchmark in ``work``: record (or take ``--bag``), ``--runs`` round trips between two
    floor measurements, then the medians and whether the goal was met.
    """
    import pingpong
    bag = Path(args.bag) if args.bag else record(work / 'original', args.duration)
    player_args = ['--delay', str(args.delay)]
    if args.spin_us is not None:
        player_args += ['--spin-us', str(args.spin_us)]
    if args.sched_slice_us is not None:
        player_args += ['--sched-slice-us', str(args.sched_slice_us)]
    pingpong.measure(5.0)
    p99s, worst_p99s, lost = [], [], 0
    for i in range(args.runs):
        rows, late = one_round_trip(bag, work / f'copy{i}', args.rate, player_args,
                                    args.rt_priority, args.sched_slice_us)
        bad = [t for t, r in rows.items() if not r['identical']]
        lost += len(bad)
        js = rows['/gimbal/joint_states']
        if bad:
            print(f'run {i + 1}: NOT IDENTICAL: ' + ', '.join(
                f"{t} {rows[t]['count']} of {rows[t]['expected']}" for t in bad), flush=True)
            continue
        worst = max(rows.values(), key=lambda r: r['p99_ms'])
        p99s.append(js['p99_ms'])
        worst_p99s.append(worst['p99_ms'])
        print(f"run {i + 1}: {js['count']} joint states, every payload of the {len(TOPICS)} "
              f"topics identical and in order; timing error p50 {js['p50_ms']:.3f} ms, p99 "
              f"{js['p99_ms']:.3f} ms, max {js['max_ms']:.3f} ms (worst topic p99 "
              f"{worst['p99_ms']:.3f} ms); player publish lateness {late}", flush=True)
    pingpong.measure(5.0)
    if p99s:
        print(f'round trip at --rate {args.rate:g}: joint-state timing error p99 median '
              f'{statistics.median(p99s):.3f} ms (min {min(p99s):.3f}, max {max(p99s):.3f}; '
              f'{len(p99s)} runs); {lost} topic copies not identical')
        met = sum(p <= GOAL_P99_MS for p in worst_p99s)
        print(f'goal (#16, every played topic within {GOAL_P99_MS:g} ms p99 at --rate 1): met in '
              f'{met} of {len(worst_p99s)} runs (worst topic p99 median '
              f'{statistics.median(worst_p99s):.3f} ms); read it beside the floor above'
              + ('' if args.rate == 1 else f' (this run is at --rate {args.rate:g})'))
    if lost:
        raise SystemExit(1)


if __name__ == '__main__':
    main()
