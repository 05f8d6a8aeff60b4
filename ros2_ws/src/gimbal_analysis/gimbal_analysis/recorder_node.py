"""Bag recorder: ``ros2 run gimbal_analysis bag_recorder --ros-args -p output_dir:=BAG``.

Subscribes to the stack's topics as serialized messages (no deserialization) and writes a
rosbag2 bag with MCAP storage (``metadata.yaml`` + ``.mcap``, ``ros2msg`` schemas, ``cdr``
encoding) with rosbags, so ``ros2 bag info``/``play``, rosbags and Foxglove open it. The
callbacks only queue the bytes; a writer thread writes them. SIGINT/SIGTERM finalize the bag.
Every ``flush_period_s`` the writer closes the open MCAP chunk and flushes the file, so a
recorder killed with SIGKILL loses at most that much: ``reindex_bag BAG`` then makes the bag
readable (see :mod:`gimbal_analysis.bag_recovery`).
Timestamps are the recorder's receive time on its clock (sim time with ``use_sim_time``).
"""
from __future__ import annotations

import os
import threading
import time
from collections import deque

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from gimbal_analysis.bag_recovery import flush_chunk
from gimbal_ros.parameters import declare_all
from gimbal_ros.qos import RECORDER_QOS

#: Topic -> ROS 2 type of everything the stack publishes.
STACK_TOPICS = {
    '/gimbal/joint_states': 'sensor_msgs/msg/JointState',
    '/gimbal/torque_command': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/joint_reference': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/controller_state': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/base_imu': 'sensor_msgs/msg/Imu',
    '/sim/base_truth': 'sensor_msgs/msg/Imu',
    '/los/error': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/joint_target': 'std_msgs/msg/Float64MultiArray',
    '/los/target': 'std_msgs/msg/Float64MultiArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}

PARAMETERS = {
    'output_dir': ('Bag folder to create (must not exist)', 'bag', {'read_only': True}),
    'topics': ('Topics to record (default: every stack topic)', list(STACK_TOPICS),
               {'read_only': True}),
    'flush_period_s': ('Close the MCAP chunk and flush the file at this period (s, wall): the '
                       'most a killed recorder loses', 0.5,
                       {'read_only': True, 'minimum': 0.05, 'maximum': 60.0}),
    'wait_for_publishers': ('Topics whose publishers must be discovered before the recorder '
                            'subscribes to /gimbal/joint_states (the simulator starts once its '
                            'min_subscribers are in: so the bag has every stream from state 0)',
                            ['/gimbal/torque_command', '/gimbal/controller_state',
                             '/gimbal/joint_reference', '/los/error'], {'read_only': True}),
    'wait_for_publishers_timeout_s': ('Subscribe to /gimbal/joint_states anyway after this long '
                                      '(s, wall), naming the topics still without a publisher',
                                      10.0, {'read_only': True, 'minimum': 0.0,
                                             'maximum': 600.0}),
}
#: The topic whose subscription the recorder creates last (the simulator's start gate).
GATE_TOPIC = '/gimbal/joint_states'


def _msg_class(ros_type: str):
    pkg, _, name = ros_type.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[name])
    return getattr(module, name)


class BagRecorder(Node):
    """Serialized subscriptions -> queue -> writer thread -> rosbag2/MCAP."""

    def __init__(self, **kwargs):
        super().__init__('bag_recorder', **kwargs)
        v = declare_all(self, PARAMETERS)
        unknown = [t for t in (*v['topics'], *v['wait_for_publishers']) if t not in STACK_TOPICS]
        if unknown:
            raise SystemExit(f'bag_recorder: unknown topics {unknown}; known: {list(STACK_TOPICS)}')
        self.path = v['output_dir']
        self.flush_period_s = v['flush_period_s']
        if os.path.exists(self.path):
            raise SystemExit(f'bag_recorder: {self.path} exists; refusing to overwrite')
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.queue: deque = deque()
        self.counts = {}
        self.running = True
        self.connections = {}
        for topic in v['topics']:
            ros_type = STACK_TOPICS[topic]
            self.connections[topic] = self.writer.add_connection(topic, ros_type,
                                                                 typestore=typestore)
            self.counts[topic] = 0
            if topic != GATE_TOPIC:
                self._subscribe(topic)
        self.thread = threading.Thread(target=self._write_loop, daemon=True)
        self.thread.start()
        self.get_logger().info(f'recording {len(v["topics"])} topics to {self.path}')
        # DDS discovery between two peers can lag by seconds: the gate topic is subscribed last,
        # once the other streams' publishers are known, and the simulator waits for it.
        self.waiting = [t for t in v['wait_for_publishers'] if t in self.connections]
        self.wait_deadline = time.monotonic() + v['wait_for_publishers_timeout_s']
        self.gate_timer = None
        if GATE_TOPIC in self.connections:
            self.gate_timer = self.create_timer(0.05, self._open_gate,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._open_gate()

    def _subscribe(self, topic: str) -> None:
        ros_type = STACK_TOPICS[topic]
        self.create_subscription(_msg_class(ros_type), topic,
                                 self._callback(self.connections[topic], topic), RECORDER_QOS,
                                 raw=True)

    def _open_gate(self) -> None:
        """Subscribe to the gate topic once every ``wait_for_publishers`` topic has one."""
        if self.gate_timer is None:
            return
        self.waiting = [t for t in self.waiting if self.count_publishers(t) == 0]
        if self.waiting and time.monotonic() < self.wait_deadline:
            return
        if self.waiting:
            self.get_logger().warning(f'no publisher discovered on {self.waiting}; recording '
                                      f'{GATE_TOPIC} anyway')
        self.destroy_timer(self.gate_timer)
        self.gate_timer = None
        self._subscribe(GATE_TOPIC)

    def _callback(self, conn, topic):
        clock = self.get_clock()
        queue, counts = self.queue, self.counts

        def on_message(raw: bytes) -> None:
            queue.append((conn, clock.now().nanoseconds, raw))
            counts[topic] += 1
        return on_message

    def _write_loop(self) -> None:
        idle = threading.Event()
        next_flush = time.monotonic() + self.flush_period_s
        while self.running or self.queue:
            if time.monotonic() >= next_flush:
                flush_chunk(self.writer)
                next_flush = time.monotonic() + self.flush_period_s
            try:
                conn, stamp, raw = self.queue.popleft()
            except IndexError:
                idle.wait(0.002)
                continue
            self.writer.write(conn, stamp, raw)

    def close(self) -> None:
        """Drain the queue and finalize the bag (metadata.yaml, MCAP summary)."""
        self.running = False
        self.thread.join(timeout=30.0)
        self.writer.close()
        total = sum(self.counts.values())
        # The context may already be shut down (SIGINT): plain stderr, not rosout.
        import sys
        print(f'[bag_recorder] bag {self.path} finalized: {total} messages: '
              + ', '.join(f'{t}={n}' for t, n in self.counts.items() if n), file=sys.stderr)


def main(args=None) -> None:
    from gimbal_ros.runtime import spin_node
    spin_node(BagRecorder, args)


if __name__ == '__main__':
    main()
