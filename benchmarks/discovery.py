"""Benchmark: how long a late-starting node waits for DDS discovery, with and without the
project's Fast DDS profile (``ros2_ws/src/gimbal_bringup/config/fastdds_discovery.xml``).

Run: ``scripts/bench_discovery.sh [--tries 6] [--gap 1.3] [--under-load N]``. Each try starts a
subscriber process (``std_msgs/Float64MultiArray`` on a topic of its own), waits ``--gap``
seconds, then starts a publisher process that polls ``get_subscription_count()`` and reports
the time from its publisher's creation to the match. This is the start of every run of the main
job: the scenario commander and the recorder are up a second or two before the stack. Prints
each try and the median and maximum, for the default Fast DDS announcement period (3 s; the
variable unset) and for the profile (0.2 s).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
PROFILE = os.path.join(ROOT, 'ros2_ws', 'src', 'gimbal_bringup', 'config',
                       'fastdds_discovery.xml')
CHILD = r'''
import sys, time, rclpy
from std_msgs.msg import Float64MultiArray
role, topic = sys.argv[1], sys.argv[2]
rclpy.init()
node = rclpy.create_node('discovery_' + role)
if role == 'sub':
    node.create_subscription(Float64MultiArray, topic, lambda m: None, 10)
    print('ready', flush=True)
    sys.stdin.readline()          # until the benchmark closes our stdin
else:
    pub = node.create_publisher(Float64MultiArray, topic, 10)
    t0 = time.monotonic()
    while pub.get_subscription_count() == 0 and time.monotonic() - t0 < 30.0:
        time.sleep(0.001)
    print(f'{time.monotonic() - t0:.4f}', flush=True)
'''


def one_try(env: dict, gap_s: float, topic: str) -> float:
    """Start a subscriber process, wait ``gap_s``, start a publisher process on ``topic``;
    return the publisher's time (s) from its creation to the match (environment ``env``).
    """
    sub = subprocess.Popen([sys.executable, '-c', CHILD, 'sub', topic], env=env,
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        if sub.stdout.readline().strip() != 'ready':
            raise RuntimeError('the subscriber process did not start')
        time.sleep(gap_s)
        out = subprocess.run([sys.executable, '-c', CHILD, 'pub', topic], env=env,
                             capture_output=True, text=True, timeout=60, check=True)
        return float(out.stdout.strip())
    finally:
        sub.stdin.close()
        sub.wait(timeout=10)


def main(argv=None) -> int:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--tries', type=int, default=6)
    ap.add_argument('--gap', type=float, default=1.3,
                    help='seconds between the subscriber and the publisher process')
    args = ap.parse_args(argv)
    for label, profile in (('Fast DDS default (3 s announcements)', None),
                           ('project profile (0.2 s announcements)', PROFILE)):
        env = dict(os.environ)
        env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
        if profile:
            env['FASTRTPS_DEFAULT_PROFILES_FILE'] = profile
        waits = [one_try(env, args.gap, f'/bench_discovery_{os.getpid()}_{i}')
                 for i in range(args.tries)]
        print(f'{label}: match after ' + ' '.join(f'{w:.3f}' for w in waits)
              + f' s; median {statistics.median(waits):.3f} s, max {max(waits):.3f} s',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
