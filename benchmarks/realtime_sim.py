"""Benchmark: the stack in realtime mode at 1 kHz over DDS (sim + controller + stabilizer).

Run: scripts/bench_realtime.sh [--duration 30]. Prints the achieved joint-state rate, the
inter-arrival jitter percentiles seen by a subscriber, the simulator's own step-period
percentiles and overruns (from /diagnostics), the state-to-torque latency (at the subscriber:
each torque's arrival minus the arrival of the newest joint state before it; and the
controller's own receive-to-publish figure), lost cycles (states without a torque), and the CPU
of every node (from /proc, in cores).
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


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s), from /proc."""
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=30.0)
    args = ap.parse_args()
    probe = Probe('bench')
    arrivals, stamps, diags, torque_arrivals = [], [], {}, []

    def on_state(msg):
        arrivals.append(time.perf_counter())
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    def on_diag(msg):
        for st in msg.status:
            diags[st.name] = {kv.key: kv.value for kv in st.values}

    probe.node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    from std_msgs.msg import Float64MultiArray
    probe.node.create_subscription(Float64MultiArray, '/gimbal/torque_command',
                                   lambda m: torque_arrivals.append(time.perf_counter()),
                                   RELIABLE)
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    gains = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                         'config', 'gains_tuned.yaml')
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=gains)
    stab = NodeProcess('los_stabilizer', 'los_stabilizer_node')
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', {'mode': 'realtime'})
    nodes = {'gimbal_sim': sim, 'gimbal_controller': ctl, 'los_stabilizer': stab}
    try:
        probe.wait_for(lambda: len(arrivals) > 2000, timeout=30, what='joint states')
        arrivals.clear()
        stamps.clear()
        torque_arrivals.clear()
        cpu0 = {n: cpu_seconds(p.proc.pid) for n, p in nodes.items()}
        t_cpu = time.perf_counter()
        time.sleep(args.duration)
        a, s = np.array(arrivals), np.array(stamps)
        tq = np.array(torque_arrivals)
        cpu = {n: (cpu_seconds(p.proc.pid) - cpu0[n]) / (time.perf_counter() - t_cpu)
               for n, p in nodes.items()}
    finally:
        sim.stop()
        stab.stop()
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
    idx = np.searchsorted(a, tq, side='right') - 1
    ok = idx >= 0
    lat = (tq[ok] - a[idx[ok]]) * 1e3
    print('state-to-torque latency at the subscriber ms p50/p99/max: ' +
          '/'.join(f'{v:.3f}' for v in np.percentile(lat, [50, 99, 100])))
    print(f'cycles: {len(a)} states, {len(tq)} torques: '
          f'{100 * min(len(tq), len(a)) / len(a):.3f} % answered')
    print('CPU (cores): ' + ', '.join(f'{n} {c:.2f}' for n, c in cpu.items()) +
          f'; stack total {sum(cpu.values()):.2f}')
    for name, values in diags.items():
        print(f'{name}: {values}')


if __name__ == '__main__':
    main()
