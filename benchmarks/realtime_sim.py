"""Benchmark: gimbal_sim in realtime mode at 1 kHz with the controller in the loop, over DDS.

Run: scripts/bench_realtime.sh [--duration 30]. Prints the achieved joint-state rate, the
inter-arrival jitter percentiles seen by a subscriber, the simulator's own step-period
percentiles and overruns (from /diagnostics), and the state-to-torque latency of the controller.
"""
import argparse
import os
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import RELIABLE, NodeProcess, Probe  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=30.0)
    args = ap.parse_args()
    probe = Probe('bench')
    arrivals, stamps, diags = [], [], {}

    def on_state(msg):
        arrivals.append(time.perf_counter())
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    def on_diag(msg):
        for st in msg.status:
            diags[st.name] = {kv.key: kv.value for kv in st.values}

    probe.node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    gains = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                         'config', 'gains_tuned.yaml')
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=gains)
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', {'mode': 'realtime'})
    try:
        probe.wait_for(lambda: len(arrivals) > 2000, timeout=30, what='joint states')
        arrivals.clear()
        stamps.clear()
        time.sleep(args.duration)
        a, s = np.array(arrivals), np.array(stamps)
    finally:
        sim.stop()
        ctl.stop()
        probe.close()
    dt = np.diff(a) * 1e3
    rate = (len(a) - 1) / (a[-1] - a[0])
    print(f'window {a[-1] - a[0]:.1f} s wall, {len(a)} joint states')
    print(f'achieved rate (subscriber): {rate:.1f} Hz ({100 * (rate / 1000 - 1):+.2f} % vs 1000)')
    print(f'sim-time rate: {(len(s) - 1) / (s[-1] - s[0]):.1f} Hz of sim time per wall s: '
          f'{(s[-1] - s[0]) / (a[-1] - a[0]):.4f}')
    print('inter-arrival ms p50/p90/p99/p99.9/max: ' +
          '/'.join(f'{v:.3f}' for v in np.percentile(dt, [50, 90, 99, 99.9, 100])))
    for name, values in diags.items():
        print(f'{name}: {values}')


if __name__ == '__main__':
    main()
