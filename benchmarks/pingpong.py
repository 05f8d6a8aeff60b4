"""Benchmark: the machine's floor for a Python ROS 2 loop, a two-process ping-pong at 1 kHz.

Run: ``scripts/bench_pingpong.sh [--duration 8] [--rate 1000]``. One process (this one) sends a
``sensor_msgs/JointState`` every period from a timing thread; an echo node in a second process
answers each with a ``std_msgs/Float64MultiArray``; both reliable, depth 10, the executor of the
stack (``GIMBAL_EXECUTOR``). Prints the round-trip time p50/p99/p99.9, the share answered
before the next ping, and the echo process's CPU (cores).

It is the same shape as one hop of the stack (state out, torque back) with no work on either
side: a real-time figure of the stack means something only beside this floor, measured on the
same machine in the same minutes (these machines differ by 2x from day to day). The other
benchmarks print it first (``--floor``).

``python benchmarks/pingpong.py --echo`` is the echo node (started by the benchmark itself).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))
from dds import cpu_seconds  # noqa: E402


def echo_main(raw: bool = False) -> None:
    """The echo process (``--echo``): answer each ping with a Float64MultiArray (``raw``: take
    and publish serialized messages, ``--raw``)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from gimbal_ros.runtime import executor_from_env
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = Node('pingpong_echo')
    pub = node.create_publisher(Float64MultiArray, '/pingpong/pong', qos)
    reply = Float64MultiArray()

    from rclpy.serialization import serialize_message
    import struct
    reply.data = [0.0]
    template = bytearray(serialize_message(reply))

    def on_ping(msg: JointState) -> None:
        reply.data = [float(msg.header.stamp.nanosec)]
        pub.publish(reply)

    def on_ping_raw(msg: bytes) -> None:
        nanosec = struct.unpack_from('<I', msg, 8)[0]  # the stamp's nanosec: the ping's number
        struct.pack_into('<d', template, len(template) - 8, float(nanosec))
        pub.publish(bytes(template))
    node.create_subscription(JointState, '/pingpong/ping', on_ping_raw if raw else on_ping, qos,
                             raw=raw)
    executor = executor_from_env()()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001  (shutdown)
        pass
    finally:
        rclpy.try_shutdown()


def measure(duration_s: float = 8.0, rate_hz: float = 1000.0, quiet: bool = False,
            raw: bool = False) -> dict:
    """Run the ping-pong; return the figures (also used by the other benchmarks)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from gimbal_ros.runtime import executor_from_env
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if not rclpy.ok():
        rclpy.init()
    node = Node('pingpong')
    pub = node.create_publisher(JointState, '/pingpong/ping', qos)
    sent: dict[int, float] = {}
    rtt: list[tuple[int, float]] = []

    def on_pong(msg: Float64MultiArray) -> None:
        t = time.perf_counter()
        k = int(msg.data[0])
        if k in sent:
            rtt.append((k, t - sent[k]))
    node.create_subscription(Float64MultiArray, '/pingpong/pong', on_pong, qos)
    executor = executor_from_env()()
    executor.add_node(node)
    run = True

    def spin():
        while run:
            executor.spin_once(timeout_sec=0.01)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    echo = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--echo',
                             *(['--raw'] if raw else [])],
                            env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'))
    try:
        t0 = time.monotonic()
        while pub.get_subscription_count() == 0 or node.count_publishers('/pingpong/pong') == 0:
            if time.monotonic() - t0 > 30:
                raise RuntimeError('echo node not discovered within 30 s')
            time.sleep(0.01)
        time.sleep(0.5)
        msg = JointState()
        msg.name = ['azimuth', 'elevation']
        msg.position, msg.velocity, msg.effort = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        period = 1.0 / rate_hz
        n = int(duration_s * rate_hz)
        cpu0, w0 = cpu_seconds(echo.pid), time.monotonic()
        deadline = time.perf_counter() + period
        for k in range(1, n + 1):
            remaining = deadline - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            msg.header.stamp.nanosec = k
            sent[k] = time.perf_counter()
            pub.publish(msg)
            deadline += period
        time.sleep(0.3)
        cpu = (cpu_seconds(echo.pid) - cpu0) / (time.monotonic() - w0)
    finally:
        run = False
        echo.terminate()
        echo.wait(10)
        spinner.join(2)
        executor.remove_node(node)
        node.destroy_node()
    times = np.array([r for _, r in rtt]) * 1e3
    before_next = np.count_nonzero(times < period * 1e3)
    out = {'pings': n, 'answered_pct': 100.0 * len(times) / n,
           'answered_before_next_pct': 100.0 * before_next / n,
           'rtt_ms_p50': float(np.percentile(times, 50)) if len(times) else float('nan'),
           'rtt_ms_p99': float(np.percentile(times, 99)) if len(times) else float('nan'),
           'rtt_ms_p999': float(np.percentile(times, 99.9)) if len(times) else float('nan'),
           'echo_cpu_cores': cpu}
    if not quiet:
        print(floor_line(out))
    return out


def floor_line(f: dict) -> str:
    """The one-line summary of :func:`measure`'s figures ``f`` that the other benchmarks print."""
    executor = os.environ.get('GIMBAL_EXECUTOR', 'events')
    return (f"machine floor (rclpy ping-pong at 1 kHz, {executor} executor): RTT p50 "
            f"{f['rtt_ms_p50']:.3f} ms, p99 {f['rtt_ms_p99']:.3f} ms, "
            f"p99.9 {f['rtt_ms_p999']:.3f} ms; answered {f['answered_pct']:.2f} % "
            f"({f['answered_before_next_pct']:.2f} % before the next ping); echo process "
            f"{f['echo_cpu_cores']:.2f} cores")


def main() -> None:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--raw', action='store_true', help='echo with serialized messages')
    ap.add_argument('--duration', type=float, default=8.0)
    ap.add_argument('--rate', type=float, default=1000.0)
    args = ap.parse_args()
    if args.echo:
        echo_main(args.raw)
        return
    measure(args.duration, args.rate, raw=args.raw)


if __name__ == '__main__':
    main()
