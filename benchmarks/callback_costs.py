"""Benchmark: where the composed real-time stack's cycle goes, callback by callback.

Run: scripts/bench_callbacks.sh [--duration 20] [--warmup 3] [--world NAME] [--rt-priority N]
[--recorder] [--monitor-rate HZ] [--floor] [--under-load N].

The three loop nodes run in this process exactly as ``ros2 run gimbal_bringup gimbal_stack``
runs them (the same classes, :func:`gimbal_ros.runtime.spin_nodes`, the executor of
``GIMBAL_EXECUTOR``), in real time at 1 kHz with the tuned gains; nothing else subscribes, or,
with ``--recorder``, a ``bag_recorder`` in a process of its own takes every topic (as in
``run_stack.sh``: the monitoring topics are then built and published, and every publish also
goes to another process). Every
callback the nodes register (``Node.create_subscription`` / ``create_timer``, rclpy's own
``/clock`` and parameter services included) and every ``Publisher.publish`` is timed with
``time.perf_counter`` around the call. After ``--warmup`` seconds of steps it prints, over the
next ``--duration`` seconds:

* per callback: calls per 1 ms cycle, mean / p50 / p99 / p99.9 (us) and its share of the wall
  time (the executor thread's duty), and the same per publishing topic;
* the steps the simulator counted stale (no torque since the last joint state) and late, and,
  for each stale step, the callback that ended last before it (within 3 ms): which callbacks
  the misses follow;
* the torque's turn-around: from the start of each step to the end of the simulator's next
  torque callback (p50 / p99 / p99.9), over the steps answered before the next one;
* the process CPU (cores) and the timing wrappers' own cost per call (measured here on an
  empty call: the figures include it once per timed call);
* the start-up, outside the window: the stale steps of the first second of steps and its
  longest calls (the simulator's verdict on the run counts them).

The figures are the machine's: print the floor beside them (``--floor``, the ping-pong of
``benchmarks/pingpong.py``, 5 s). This is instrumentation: the stack runs slower by the
wrappers' cost; compare runs made with it, not with ``bench_realtime.sh``.
"""
from __future__ import annotations

import argparse
import bisect
import collections
import os
import signal
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import _fmt  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), '..')
GAINS = os.path.join(ROOT, 'ros2_ws', 'src', 'gimbal_control', 'config', 'gains_tuned.yaml')
AFTER_S = 3e-3   #: a stale step is put down to the callback that ended at most this long before
STEP_TIMER = '_realtime_timer_step'   #: the simulator's step timer's callback (its label ends so)


class Timeline:
    """Start and end (``perf_counter`` s) of every timed call, by label."""

    def __init__(self):
        self.calls = collections.defaultdict(list)     # label -> [(t0, t1)]
        self.stale_at: list[float] = []
        self.window = (float('inf'), float('inf'))      # (start, end) s

    def timed(self, label: str, fn):
        """``fn`` wrapped so that each call's start and end go into :attr:`calls` under
        ``label``."""
        calls, pc = self.calls[label], time.perf_counter

        def call(*args, **kwargs):
            t0 = pc()
            try:
                return fn(*args, **kwargs)
            finally:
                calls.append((t0, pc()))
        return call

    def label(self, suffix: str, prefix: str = '') -> str | None:
        """The first label with this prefix and suffix, if any has been called."""
        return next((k for k in self.calls if k.startswith(prefix) and k.endswith(suffix)), None)

    def in_window(self, label: str) -> np.ndarray:
        """The ``(start, end)`` (s) of ``label``'s calls inside the measured window, (n, 2)."""
        a = np.array(self.calls[label]).reshape(-1, 2)
        lo, hi = self.window
        return a[(a[:, 0] >= lo) & (a[:, 1] <= hi)]


def instrument(timeline: Timeline) -> None:
    """Time every subscription, timer and publish the nodes create from now on, and note when
    the simulator counts a stale step."""
    from rclpy.node import Node
    from rclpy.publisher import Publisher

    from gimbal_sim.step_accounting import StepAccounting

    create_subscription, create_timer = Node.create_subscription, Node.create_timer

    def subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        return create_subscription(self, msg_type, topic,
                                   timeline.timed(f'{self.get_name()}: {topic}', callback),
                                   qos_profile, **kwargs)

    def timer(self, period, callback, *args, **kwargs):
        name = getattr(callback, '__name__', 'callback')
        return create_timer(self, period, timeline.timed(
            f'{self.get_name()}: timer {period:g} s {name}', callback), *args, **kwargs)

    Node.create_subscription, Node.create_timer = subscription, timer
    publish, pc = Publisher.publish, time.perf_counter
    by_publisher = {}

    def timed_publish(self, msg):
        calls = by_publisher.get(id(self))
        if calls is None:
            calls = by_publisher[id(self)] = timeline.calls[f'publish {self.topic_name}']
        t0 = pc()
        try:
            return publish(self, msg)
        finally:
            calls.append((t0, pc()))

    Publisher.publish = timed_publish
    count_step = StepAccounting.count_step

    def counted(self, stale: bool) -> None:
        if stale:
            timeline.stale_at.append(time.perf_counter())
        count_step(self, stale)

    StepAccounting.count_step = counted


def wrapper_cost_us(n: int = 20000) -> float:
    """Median over 5 tries of the cost (us) of one timed call of an empty function."""
    runs = []
    for _ in range(5):
        tl = Timeline()
        f = tl.timed('x', lambda: None)
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        t1 = time.perf_counter()
        g = (lambda: None)
        for _ in range(n):
            g()
        runs.append(((t1 - t0) - (time.perf_counter() - t1)) / n * 1e6)
    return float(np.median(runs))


def report(timeline: Timeline, wall_s: float, cpu_s: float) -> None:
    """Print the window's figures: per callback and per publishing topic calls per cycle,
    mean / p50 / p99 / p99.9 (us) and share of the wall time, the executor thread's duty
    and the process CPU (``cpu_s`` over ``wall_s``), then the stale steps and what they follow.
    """
    rows = []
    for label in timeline.calls:
        a = timeline.in_window(label)
        if len(a):
            d = (a[:, 1] - a[:, 0]) * 1e6
            rows.append((label, len(a), d))
    rows.sort(key=lambda r: -r[2].sum())
    cycles = wall_s * 1e3
    callbacks = [r for r in rows if not r[0].startswith('publish ')]
    publishes = [r for r in rows if r[0].startswith('publish ')]
    for title, group in (('callbacks', callbacks), ('publish, per topic (inside the callbacks)',
                                                    publishes)):
        print(f'{title}:')
        print(f'  {"":58s} {"/cycle":>7s} {"mean":>7s} {"p50":>7s} {"p99":>7s} {"p99.9":>7s} '
              f'{"share":>6s}')
        for label, n, d in group:
            p50, p99, p999 = np.percentile(d, [50, 99, 99.9])
            print(f'  {label[:58]:58s} {n / cycles:7.3f} {d.mean():7.1f} {p50:7.1f} {p99:7.1f} '
                  f'{p999:7.1f} {d.sum() / (wall_s * 1e6) * 100:5.1f}%')
    busy = sum(d.sum() for _, _, d in callbacks) / (wall_s * 1e6)
    print(f'executor thread busy in callbacks: {busy * 100:.1f} % of the wall time; process CPU '
          f'{cpu_s / wall_s:.2f} cores')
    lo, hi = timeline.window
    stale = [t for t in timeline.stale_at if lo <= t <= hi]
    ends = sorted((t1, label) for label, _, _ in callbacks
                  for _, t1 in timeline.in_window(label))
    end_times = [e[0] for e in ends]
    after = collections.Counter()
    for t in stale:
        i = bisect.bisect_right(end_times, t) - 1
        # The step's own callback ends after the count: look at the ones that ended before it.
        after[ends[i][1] if i >= 0 and t - end_times[i] <= AFTER_S else '(none within 3 ms)'] += 1
    print(f'stale steps: {len(stale)} in {cycles:.0f} cycles '
          f'({100 * (1 - len(stale) / cycles):.3f} % completed); the callback that ended last '
          f'before each:')
    for label, n in after.most_common(8):
        print(f'  {n:6d}  {label}')
    turnaround(timeline)


def turnaround(timeline: Timeline) -> None:
    """The torque's turn-around: from the start of each step (the simulator's step timer) to
    the end of the first torque callback of the simulator after it, if that comes before the
    next step starts: how much of the 1 ms period the path back to the torque takes."""
    step, torque = (timeline.label(STEP_TIMER),
                    timeline.label('/gimbal/torque_command', prefix='gimbal_sim: '))
    if step is None or torque is None:
        return
    steps, torques = timeline.in_window(step), timeline.in_window(torque)
    if len(steps) < 2 or not len(torques):
        return
    starts, ends = steps[:, 0], np.sort(torques[:, 1])
    i = np.searchsorted(ends, starts[:-1])
    ok = i < len(ends)
    back = np.full(len(starts) - 1, np.inf)
    back[ok] = ends[i[ok]] - starts[:-1][ok]
    answered = back < np.diff(starts)
    p50, p99, p999 = np.percentile(back[answered] * 1e6, [50, 99, 99.9])
    print(f'torque turn-around (step start to the torque taken): p50 {p50:.0f} / p99 {p99:.0f} / '
          f'p99.9 {p999:.0f} us over the {answered.sum()} steps answered before the next '
          f'({len(starts) - 1 - answered.sum()} not)')


def startup_report(timeline: Timeline, first_s: float = 1.0, most: int = 10) -> None:
    """The longest calls of the first ``first_s`` seconds after the first step (start-up is
    outside the window, but the simulator's run verdict counts it)."""
    step = timeline.label(STEP_TIMER)
    if step is None or not timeline.calls[step]:
        return
    t_first = timeline.calls[step][0][0]
    calls = sorted(((t1 - t0, t0 - t_first, label) for label, v in timeline.calls.items()
                    if not label.startswith('publish ') for t0, t1 in v
                    if t_first <= t0 < t_first + first_s), reverse=True)[:most]
    stale = sum(t_first <= t < t_first + first_s for t in timeline.stale_at)
    print(f'start-up, the first {first_s:g} s of steps: {stale} stale steps; the longest calls:')
    for d, at, label in calls:
        print(f'  {d * 1e3:7.2f} ms at {at * 1e3:7.1f} ms  {label}')


def main() -> None:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=20.0, help='measured window (s)')
    ap.add_argument('--warmup', type=float, default=3.0,
                    help='steps before the window (s): start-up, first compiles')
    ap.add_argument('--world', default='ideal', help="the simulator's world preset")
    ap.add_argument('--rt-priority', type=int, default=0,
                    help="every node's realtime_priority (SCHED_FIFO; 0: default scheduler)")
    ap.add_argument('--recorder', action='store_true',
                    help='a bag_recorder process subscribed to every topic (the bag is removed)')
    ap.add_argument('--floor', action='store_true', help='the ping-pong floor first (5 s)')
    ap.add_argument('--monitor-rate', type=float, default=0.0,
                    help="every node's monitor_rate_hz: the monitoring topics at most this many "
                         'samples a second (0: every sample)')
    args = ap.parse_args()
    if args.floor:
        import pingpong
        import rclpy
        pingpong.measure(5.0)
        rclpy.try_shutdown()  # the stack below initializes its own context, as gimbal_stack does
    from gimbal_bringup import composed
    from gimbal_sim.worlds import world_values
    ros_args = ['--ros-args', '--params-file', GAINS, '-p', 'mode:=realtime',
                '-p', f'realtime_priority:={args.rt_priority}',
                '-p', f'monitor_rate_hz:={args.monitor_rate!r}']
    for k, v in world_values(args.world).items():
        ros_args += ['-p', f'{k}:={_fmt(v)}']
    recorder = None
    if args.recorder:
        import tempfile

        from dds import NodeProcess
        bag_dir = tempfile.mkdtemp(prefix='bench_callbacks_')
        recorder = NodeProcess('gimbal_analysis', 'bag_recorder',
                               {'output_dir': os.path.join(bag_dir, 'bag')})
        # The first step waits for the controller, the stabilizer and the recorder.
        ros_args += ['-p', 'min_subscribers:=3', '-p', 'min_imu_subscribers:=2']
    print(f'wrapper cost {wrapper_cost_us():.2f} us per timed call')
    timeline = Timeline()
    instrument(timeline)
    state = {}

    def clock():
        # The window opens `warmup` s after the simulator's first step.
        steps = timeline.calls
        while not steps.get(timeline.label(STEP_TIMER)):
            time.sleep(0.05)
        time.sleep(args.warmup)
        state['cpu0'], t0 = time.process_time(), time.perf_counter()
        timeline.window = (t0, float('inf'))
        time.sleep(args.duration)
        t1 = time.perf_counter()
        state['cpu'], state['wall'] = time.process_time() - state['cpu0'], t1 - t0
        timeline.window = (t0, t1)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=clock, daemon=True).start()
    try:
        composed.main(ros_args)
    finally:
        if recorder is not None:
            recorder.stop(timeout=30.0)
            import shutil
            shutil.rmtree(bag_dir, ignore_errors=True)
    if 'wall' not in state:
        sys.exit('the stack stopped before the window ended')
    report(timeline, state['wall'], state['cpu'])
    startup_report(timeline)


if __name__ == '__main__':
    main()
