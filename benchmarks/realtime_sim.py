"""Benchmark: the stack in realtime mode at 1 kHz over DDS (sim + controller + stabilizer).

Run: scripts/bench_realtime.sh [--duration 30] [--rt-priority N] [--no-probe] [--world NAME].
Prints

* at a probe subscriber (raw bytes, arrival times only): the achieved joint-state rate, the
  inter-arrival jitter percentiles, the state-to-torque latency (each torque's arrival minus
  the arrival of the newest joint state before it) and the states answered before the next;
* from the nodes' /diagnostics: the simulator's step period, late deadlines and stale steps
  (steps integrated with no torque received since the last state: the lost cycles as the plant
  sees them), the controller's receive-to-publish latency and compute time;
* the CPU of every node (from /proc, in cores).

``--no-probe`` drops the 1 kHz subscriptions (which cost the stack cycles) and keeps the
diagnostics-based figures; ``--rt-priority N`` starts the nodes at SCHED_FIFO (``chrt -f``).
"""
import argparse
import os
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import RELIABLE, NodeProcess, Probe, cpu_seconds  # noqa: E402


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--rt-priority', type=int, default=0,
                    help='SCHED_FIFO via chrt: sim N+1, controller N, stabilizer N-1 (0: off)')
    ap.add_argument('--composed', action='store_true',
                    help='the three nodes in one process (ros2 run gimbal_bringup gimbal_stack)')
    ap.add_argument('--stepping', choices=('thread', 'executor'), default='executor',
                    help="with --composed: the simulator's realtime_stepping")
    ap.add_argument('--floor', action='store_true',
                    help='measure the machine floor (benchmarks/pingpong.py, 5 s) first')
    ap.add_argument('--no-probe', action='store_true',
                    help='no 1 kHz subscriptions here: figures from the nodes\' diagnostics only '
                         '(the probe itself costs the stack cycles)')
    ap.add_argument('--world', default='ideal',
                    help="the simulator's world preset (gimbal_sim.worlds: ideal, realistic, "
                         'harsh): every truth-side model of it on')
    args = ap.parse_args()
    from gimbal_sim.parameters import SIM_SCHEMA
    from gimbal_sim.worlds import world_values
    world = world_values(args.world)
    print(f'world: {args.world}')
    if args.floor:
        import pingpong
        pingpong.measure(5.0)
    probe = Probe('bench')
    arrivals, diags, torque_arrivals = [], {}, []
    # The 1 kHz subscriptions take the serialized bytes and note the arrival time only: a
    # deserializing Python probe cost enough CPU to make the stack it measures miss cycles.

    def on_diag(msg):
        for st in msg.status:
            diags[st.name] = {kv.key: kv.value for kv in st.values}

    if not args.no_probe:
        probe.node.create_subscription(JointState, '/gimbal/joint_states',
                                       lambda m: arrivals.append(time.perf_counter()), RELIABLE,
                                       raw=True)
        probe.node.create_subscription(Float64MultiArray, '/gimbal/torque_command',
                                       lambda m: torque_arrivals.append(time.perf_counter()),
                                       RELIABLE, raw=True)
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    gains = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                         'config', 'gains_tuned.yaml')

    def rt(offset):  # the plant's stepping above the inner loop above the outer loop
        return ('chrt', '-f', str(args.rt_priority + offset)) if args.rt_priority else ()
    if args.composed:
        stack = NodeProcess('gimbal_bringup', 'gimbal_stack',
                            {'mode': 'realtime', 'realtime_stepping': args.stepping, **world},
                            params_file=gains, prefix=rt(0))
        nodes = {'gimbal_stack (sim + controller + stabilizer)': stack}
    else:
        ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=gains,
                          prefix=rt(0))
        stab = NodeProcess('los_stabilizer', 'los_stabilizer_node', prefix=rt(-1))
        sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', {'mode': 'realtime', **world},
                          prefix=rt(1))
        nodes = {'gimbal_sim': sim, 'gimbal_controller': ctl, 'los_stabilizer': stab}
    try:
        if args.no_probe:
            probe.wait_for(lambda: int(diags.get('gimbal_sim: plant', {}).get('steps', 0))
                           > 2000, timeout=30, what='simulator diagnostics')
        else:
            probe.wait_for(lambda: len(arrivals) > 2000, timeout=30, what='joint states')
        arrivals.clear()
        torque_arrivals.clear()
        cpu0 = {n: cpu_seconds(p.proc.pid) for n, p in nodes.items()}
        sim0 = dict(diags.get('gimbal_sim: plant', {}))
        t_cpu = time.perf_counter()
        time.sleep(args.duration)
        a = np.array(arrivals)
        tq = np.array(torque_arrivals)
        cpu = {n: (cpu_seconds(p.proc.pid) - cpu0[n]) / (time.perf_counter() - t_cpu)
               for n, p in nodes.items()}
        sim1 = dict(diags.get('gimbal_sim: plant', {}))
    finally:
        for node in nodes.values():
            node.stop()
        probe.close()
    if not args.no_probe:
        subscriber_figures(a, tq)
    if sim0 and sim1:
        steps = int(sim1['steps']) - int(sim0['steps'])
        stale = int(sim1['stale_steps']) - int(sim0['stale_steps'])
        late = int(sim1['overruns']) - int(sim0['overruns'])
        invalid = int(sim1['invalid_steps']) - int(sim0['invalid_steps'])
        limit = SIM_SCHEMA.defaults['realtime_max_invalid_fraction']
        print(f'at the simulator (1 s diagnostics, same window): {steps} steps, {stale} '
              f'integrated with no torque since the last state '
              f'({100 * (1 - stale / steps):.3f} % of cycles completed), {late} late deadlines '
              f'(skipped slots included); late or stale '
              f'{100 * invalid / steps:.3f} % (valid real time: <= {100 * limit:.1f} %)')
    print('CPU (cores): ' + ', '.join(f'{n} {c:.2f}' for n, c in cpu.items()) +
          f'; stack total {sum(cpu.values()):.2f}')
    for name, values in diags.items():
        print(f'{name}: {values}')


def subscriber_figures(a, tq) -> None:
    """Rate, jitter, latency and answered cycles from the arrival times at the probe."""
    dt = np.diff(a) * 1e3
    rate = (len(a) - 1) / (a[-1] - a[0])
    print(f'window {a[-1] - a[0]:.1f} s wall, {len(a)} joint states')
    print(f'achieved rate (subscriber): {rate:.1f} Hz ({100 * (rate / 1000 - 1):+.2f} % vs 1000)')
    print('inter-arrival ms p50/p90/p99/p99.9/max: ' +
          '/'.join(f'{v:.3f}' for v in np.percentile(dt, [50, 90, 99, 99.9, 100])))
    idx = np.searchsorted(a, tq, side='right') - 1
    ok = idx >= 0
    lat = (tq[ok] - a[idx[ok]]) * 1e3
    print('state-to-torque latency at the subscriber ms p50/p99/p99.9/max: ' +
          '/'.join(f'{v:.3f}' for v in np.percentile(lat, [50, 99, 99.9, 100])))
    # A cycle is answered when a torque arrives before the next state (late torques count as
    # answering the state they followed, so a late answer to state k fills k + 1's slot).
    answered = np.unique(idx[ok]).size
    print(f'cycles: {len(a)} states, {len(tq)} torques: {100 * answered / len(a):.3f} % '
          f'answered before the next state ({len(a) - answered} lost or late)')


if __name__ == '__main__':
    main()
