"""Benchmark: command-line tools joining a running real-time stack, and the watchdogs.

Run: ``scripts/bench_cli_join.sh [--clients 10] [--composed] [--rt-priority N] [--under-load N]``.
Starts the stack in real time (standard shake), lets it settle, then starts ``--clients``
processes one after another that do what ``ros2 param list/get`` and ``ros2 topic echo`` do: a
fresh rclpy participant discovers the graph, lists and reads every parameter of the three
nodes through their parameter services, subscribes to ``/gimbal/joint_states`` for 0.5 s and
exits. Prints per client its wall time, and at the end the watchdog trips the nodes logged
during the clients (the controller's 50 ms state watchdog: "no joint state for"; the
simulator's 100 ms command watchdog: "no torque command for") and the simulator's stale steps.

``python benchmarks/cli_join.py --client`` is one client (started by the benchmark).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests'))
from dds import NodeProcess, Probe  # noqa: E402

NODES = ('/gimbal_sim', '/gimbal_controller', '/los_stabilizer')
TRIPS = ('no joint state for', 'no torque command for')


def client_main() -> None:
    """One client (``--client``): discover the three nodes, list and read all their
    parameters, take ``/gimbal/joint_states`` for 0.5 s, print how many came and exit.
    """
    import rclpy
    from rcl_interfaces.srv import GetParameters, ListParameters
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node(f'cli_client_{os.getpid()}')
    t0 = time.monotonic()
    while not all(n.rsplit('/', 1)[-1] in node.get_node_names() for n in NODES):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() - t0 > 30:
            sys.exit('client: the stack was not discovered within 30 s')
    for name in NODES:
        lister = node.create_client(ListParameters, f'{name}/list_parameters')
        getter = node.create_client(GetParameters, f'{name}/get_parameters')
        for client in (lister, getter):
            if not client.wait_for_service(timeout_sec=10.0):
                sys.exit(f'client: {client.srv_name} not available')
        future = lister.call_async(ListParameters.Request())
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        names = list(future.result().result.names)
        future = getter.call_async(GetParameters.Request(names=names))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    seen = []
    node.create_subscription(JointState, '/gimbal/joint_states', seen.append, 10)
    t1 = time.monotonic()
    while time.monotonic() - t1 < 0.5:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    print(f'client: {len(seen)} joint states in 0.5 s')


def trips(text: str) -> int:
    """How many watchdog trips (:data:`TRIPS`) the log ``text`` holds."""
    return sum(text.count(t) for t in TRIPS)


def main() -> None:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--client', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--clients', type=int, default=10)
    ap.add_argument('--composed', action='store_true')
    ap.add_argument('--rt-priority', type=int, default=0)
    args = ap.parse_args()
    if args.client:
        client_main()
        return
    gains = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                         'config', 'gains_tuned.yaml')
    shake = {'mode': 'realtime', 'base_motion.profile': 'sinusoid',
             'base_motion.amplitude_rad': [0.05, 0.05, 0.05],
             'base_motion.phase_rad': [0.0, 1.0, 2.0], 'initial_position_rad': [0.3, 1.2]}

    def rt(offset):
        return ('chrt', '-f', str(args.rt_priority + offset)) if args.rt_priority else ()
    if args.composed:
        nodes = [NodeProcess('gimbal_bringup', 'gimbal_stack', shake, params_file=gains,
                             prefix=rt(0))]
    else:
        nodes = [NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=gains,
                             prefix=rt(0)),
                 NodeProcess('los_stabilizer', 'los_stabilizer_node', prefix=rt(-1)),
                 NodeProcess('gimbal_sim', 'gimbal_sim_node', shake, prefix=rt(1))]
    probe = Probe('cli_join_bench')
    try:
        probe.wait_for(lambda: all(n.rsplit('/', 1)[-1] in probe.node.get_node_names()
                                   for n in NODES), timeout=60, what='the stack')
        time.sleep(5.0)  # past the start-up transient
        before = sum(trips(n.output()) for n in nodes)
        for i in range(args.clients):
            t0 = time.monotonic()
            out = subprocess.run([sys.executable, os.path.abspath(__file__), '--client'],
                                 capture_output=True, text=True, timeout=120)
            print(f'client {i + 1}: {time.monotonic() - t0:.2f} s, rc {out.returncode}: '
                  f'{(out.stdout + out.stderr).strip().splitlines()[-1:]}', flush=True)
        time.sleep(1.0)
        logs = [n.output() for n in nodes]
        during = sum(trips(t) for t in logs) - before
        alive = all(n.alive() for n in nodes)
    finally:
        for n in nodes:
            n.stop()
        probe.close()
    print(f'watchdog trips while the {args.clients} clients ran: {during} '
          f"({', '.join(TRIPS)}); nodes alive throughout: {alive}")


if __name__ == '__main__':
    main()
