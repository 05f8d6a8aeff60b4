"""Benchmark: lockstep throughput over DDS (simulated seconds per wall second).

Run: scripts/bench_lockstep.sh [--sim-seconds 20] [--repeat 3] [--stack sim+controller|full|
full+recorder|composed|composed+recorder] [--floor] [--under-load N]. ``composed`` runs
simulator, controller and stabilizer in one process (``gimbal_bringup gimbal_stack``);
``--floor`` first measures the machine's ping-pong floor (``benchmarks/pingpong.py``). Each
repeat starts the nodes fresh, with the simulator in lockstep (it steps
only when the torque that answers its last joint state has arrived) and the standard shake. The
figure comes from the simulator's own ``/diagnostics`` (its ``sim_time_s`` against the wall
time at which each diagnostics message arrived), from the first message after the first step
to the last one before the run ends, so start-up is excluded. The probe subscribes to
``/diagnostics`` only, so it adds no load on the 1 kHz path. Prints each repeat and the median,
the lockstep timeouts (steps taken without an answer) and the CPU of each node.
"""
import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import NodeProcess, Probe, cpu_seconds  # noqa: E402
from gimbal_ros.runtime import executor_from_env  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), '..')
GAINS = os.path.join(ROOT, 'ros2_ws', 'src', 'gimbal_control', 'config', 'gains_tuned.yaml')
SHAKE = {'base_motion.profile': 'sinusoid', 'base_motion.amplitude_rad': [0.05, 0.05, 0.05],
         'base_motion.frequency_hz': [1.0, 1.0, 1.0], 'base_motion.phase_rad': [0.0, 1.0, 2.0]}


def one_run(stack: str, sim_seconds: float, out_dir: str):
    """One repeat on ``stack`` (the ``--stack`` choices): start its nodes fresh, measure
    ``sim_seconds`` of lockstep; returns ``(sim s per wall s, lockstep timeouts, CPU cores
    per node)``. A recorder's bag goes under ``out_dir``.
    """
    probe = Probe('bench_lockstep')
    samples = []  # (wall s, sim s, lockstep timeouts)

    def on_diag(msg):
        for st in msg.status:
            if st.name == 'gimbal_sim: plant':
                kv = {v.key: v.value for v in st.values}
                samples.append((time.perf_counter(), float(kv['sim_time_s']),
                                int(kv['lockstep_timeouts'])))

    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    sim_time = {'use_sim_time': True}
    sim_params = dict(SHAKE, mode='lockstep', duration_s=sim_seconds + 2.0, start_delay_s=1.5,
                      initial_position_rad=[0.3, 1.2])
    if stack.startswith('composed'):
        nodes = {}
        if stack == 'composed+recorder':
            nodes['recorder'] = NodeProcess('gimbal_analysis', 'bag_recorder', dict(
                sim_time, output_dir=os.path.join(out_dir, 'bag')))
        nodes['gimbal_stack'] = NodeProcess('gimbal_bringup', 'gimbal_stack', dict(
            sim_time, reference_sync=True, min_subscribers=3 if nodes else 2, **sim_params),
            params_file=GAINS)
        return _measure(probe, samples, nodes, sim_seconds)
    nodes = {'controller': NodeProcess('gimbal_control', 'gimbal_controller_node',
                                       dict(sim_time, reference_sync=stack != 'sim+controller'),
                                       params_file=GAINS)}
    if stack != 'sim+controller':
        nodes['stabilizer'] = NodeProcess('los_stabilizer', 'los_stabilizer_node', sim_time)
    if stack == 'full+recorder':
        nodes['recorder'] = NodeProcess('gimbal_analysis', 'bag_recorder',
                                        dict(sim_time, output_dir=os.path.join(out_dir, 'bag')))
    nodes['sim'] = NodeProcess('gimbal_sim', 'gimbal_sim_node', sim_params)
    return _measure(probe, samples, nodes, sim_seconds)


def _measure(probe, samples, nodes, sim_seconds):
    t_cpu, cpu0 = None, {}
    try:
        probe.wait_for(lambda: samples and samples[-1][1] > 0.5, timeout=60,
                       what='lockstep running')
        t_cpu = time.perf_counter()
        cpu0 = {n: cpu_seconds(p.proc.pid) for n, p in nodes.items()}
        first = len(samples) - 1
        probe.wait_for(lambda: samples[-1][1] >= sim_seconds, timeout=30 * sim_seconds,
                       what=f'{sim_seconds} s of sim time')
        wall = time.perf_counter() - t_cpu
        cpu = {n: (cpu_seconds(p.proc.pid) - cpu0[n]) / wall for n, p in nodes.items()}
        (w0, s0, k0), (w1, s1, k1) = samples[first], samples[-1]
        dead = [n for n, p in nodes.items() if not p.alive()]
        assert not dead, f'nodes died: {dead}'
    finally:
        for p in nodes.values():
            p.stop()
        probe.close()
    return (s1 - s0) / (w1 - w0), k1 - k0, cpu


def main():
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sim-seconds', type=float, default=20.0)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--stack', choices=('sim+controller', 'full', 'full+recorder', 'composed',
                                        'composed+recorder'), default='full')
    ap.add_argument('--floor', action='store_true',
                    help="measure the machine's ping-pong floor first (5 s)")
    args = ap.parse_args()
    if args.floor:
        import pingpong
        pingpong.measure(5.0)
    print(f'stack {args.stack}, executor {executor_from_env().__name__}, '
          f'{args.sim_seconds} s of sim time per repeat')
    ratios = []
    for i in range(args.repeat):
        out = tempfile.mkdtemp(prefix='gimbal-bench-lockstep-')
        try:
            ratio, timeouts, cpu = one_run(args.stack, args.sim_seconds, out)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        ratios.append(ratio)
        print(f'repeat {i + 1}: {ratio:.3f} x real time, {timeouts} lockstep timeouts; CPU '
              + ', '.join(f'{n} {c:.2f}' for n, c in cpu.items())
              + f' (total {sum(cpu.values()):.2f} cores)', flush=True)
    print(f'lockstep throughput median {statistics.median(ratios):.3f} x real time '
          f'(min {min(ratios):.3f}, max {max(ratios):.3f}, {args.repeat} repeats)')


if __name__ == '__main__':
    main()
