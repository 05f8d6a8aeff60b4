"""Soak: the whole stack in realtime mode for N minutes (default 10); memory and rate over time.

Run: scripts/soak.sh [--minutes 10]. Every 10 s it samples each node's RSS (from /proc) and the
simulator's achieved rate (joint states counted at a subscriber); it prints the table and the
memory growth from the first sample after warm-up (60 s) to the end, and the rate's min/median.
"""
import argparse
import os
import statistics
import sys
import time

from sensor_msgs.msg import JointState

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import RELIABLE, NodeProcess, Probe  # noqa: E402


def rss_mb(pid: int) -> float:
    """Resident memory (MiB) of process ``pid`` (``/proc/PID/status``)."""
    for line in open(f'/proc/{pid}/status'):
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser()
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--period', type=float, default=10.0)
    args = ap.parse_args()
    gains = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                         'config', 'gains_tuned.yaml')
    probe = Probe('soak')
    count = [0]
    probe.node.create_subscription(JointState, '/gimbal/joint_states',
                                   lambda m: count.__setitem__(0, count[0] + 1), RELIABLE)
    nodes = {
        'controller': NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=gains),
        'stabilizer': NodeProcess('los_stabilizer', 'los_stabilizer_node'),
        'sim': NodeProcess('gimbal_sim', 'gimbal_sim_node', {
            'mode': 'realtime', 'initial_position_rad': [0.3, 1.2],
            'base_motion.profile': 'random_swing', 'base_motion.rms_rad': 0.02}),
    }
    rows = []
    try:
        probe.wait_for(lambda: count[0] > 1000, timeout=30, what='stack running')
        t0 = time.monotonic()
        last_n, last_t = count[0], t0
        while time.monotonic() - t0 < args.minutes * 60:
            time.sleep(args.period)
            now, n = time.monotonic(), count[0]
            dead = [k for k, p in nodes.items() if not p.alive()]
            if dead:
                print(f'node(s) died: {dead}')
                return 1
            row = {'t_s': now - t0, 'rate_hz': (n - last_n) / (now - last_t)}
            row.update({k: rss_mb(p.proc.pid) for k, p in nodes.items()})
            rows.append(row)
            print(f"t={row['t_s']:6.0f} s  rate {row['rate_hz']:7.1f} Hz  RSS MB " +
                  '  '.join(f'{k} {row[k]:6.1f}' for k in nodes), flush=True)
            last_n, last_t = n, now
    finally:
        for p in nodes.values():
            p.stop()
        probe.close()
    warm = [r for r in rows if r['t_s'] >= 60.0] or rows
    print('\nmemory growth from t=60 s to the end: ' + ', '.join(
        f"{k} {100 * (warm[-1][k] / warm[0][k] - 1):+.1f} %" for k in nodes) + ' (goal <= 10 %)')
    rates = [r['rate_hz'] for r in rows]
    print(f'rate per {args.period:.0f} s window: min {min(rates):.1f} Hz, median '
          f'{statistics.median(rates):.1f} Hz, max {max(rates):.1f} Hz')
    return 0


if __name__ == '__main__':
    sys.exit(main())
