"""Bag recorder: ``ros2 run gimbal_analysis bag_recorder --ros-args -p output_dir:=BAG``.

Subscribes to the stack's topics as serialized messages (no deserialization) and writes a
rosbag2 bag with MCAP storage (``metadata.yaml`` + ``.mcap``, ``ros2msg`` schemas, ``cdr``
encoding) with rosbags, so ``ros2 bag info``/``play``, rosbags and Foxglove open it. The
callbacks only queue the bytes; a writer thread writes them. SIGINT, SIGTERM and SIGHUP
finalize the bag.
Every ``flush_period_s`` the writer closes the open MCAP chunk and flushes the file, so a
recorder killed with SIGKILL loses at most that much: ``reindex_bag BAG`` then makes the bag
readable (see :mod:`gimbal_analysis.bag_recovery`).
Beside the stack's topics it writes the 3D scene (:mod:`gimbal_analysis.scene`): ``/tf`` at
``tf_rate_hz`` from the joint states and the base truth, and ``/robot_description`` (the URDF,
latched), so Foxglove shows the gimbal moving on its base.
Timestamps are the receive times. Without ``use_sim_time``: the DDS reception time of each
message (``received_timestamp`` of its message info, what rosbag2 records), taken by the
middleware as the sample arrives, so the scheduling of the recorder's Python threads does not
move it; the messages are then taken by :class:`gimbal_ros.reception.ReceptionTaker` (a thread
on the subscriptions of a second node, ``<name>_reader``: rclpy's EventsExecutor cannot hand a
callback the message info). With ``use_sim_time`` (lockstep): the sim clock when the
executor's callback takes the message (the simulator waits for the recorder, so that is the
step's time).

Accounting (:mod:`gimbal_ros.accounting`): the recorder counts what it stored per topic and,
on the stamped 1 kHz streams (joint states, IMU, truth, ``/clock``, ``/los/error``), the gaps in
the stamps; it warns while recording when a gap appears and writes the per-topic figures into
``metadata.yaml`` (``custom_data: gimbal_servo/stream_accounting``, JSON).

Lossless in lockstep: the recorder publishes ``/bag_recorder/progress``
(``rosgraph_msgs/Clock``: the stamp of the newest joint state it has taken) and the lockstep
simulator never runs more than ``lockstep_window_steps`` ahead of it, so no DDS queue on the way
can overflow, however slow the recorder (see the simulator's docstring). SIGINT/SIGTERM do not
cut the bag short: the recorder keeps taking what is queued until its topics fall quiet
(``drain``), then finalizes.
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from collections import deque

from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock as ClockMsg

from gimbal_analysis.bag_recovery import flush_chunk
from gimbal_analysis.scene import (DESCRIPTION_QOS, DESCRIPTION_TOPIC, DESCRIPTION_TYPE, TF_QOS,
                                   TF_TOPIC, TF_TYPE, SceneFrames)
from gimbal_ros.accounting import (ACCOUNTING_KEY, PROGRESS_TOPIC, StampGapCounter,
                                   header_stamp_ns, last_double_stamp_ns)
from gimbal_ros.messages import message_class
from gimbal_ros.parameters import declare_all
from gimbal_ros.schema import REALTIME_PRIORITY_PARAMETER, Schema
from gimbal_ros.reception import ReceptionTaker
from gimbal_ros.runtime import apply_scheduling, steady_clock
from gimbal_ros.qos import CONTROL_QOS, RECORDER_QOS

#: Topic -> ROS 2 type of everything the stack publishes.
STACK_TOPICS = {
    '/gimbal/joint_states': 'sensor_msgs/msg/JointState',
    '/gimbal/torque_command': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/joint_reference': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/controller_state': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/base_imu': 'sensor_msgs/msg/Imu',
    '/sim/base_truth': 'sensor_msgs/msg/Imu',
    '/gimbal/payload_imu': 'sensor_msgs/msg/Imu',
    '/sim/base_pose': 'geometry_msgs/msg/PoseStamped',
    '/los/error': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/joint_target': 'std_msgs/msg/Float64MultiArray',
    '/los/target': 'std_msgs/msg/Float64MultiArray',
    '/gimbal/rate_command': 'geometry_msgs/msg/Vector3Stamped',
    '/gimbal/attitude_target': 'geometry_msgs/msg/QuaternionStamped',
    '/gimbal/roi': 'geometry_msgs/msg/PointStamped',
    '/gimbal/status': 'diagnostic_msgs/msg/DiagnosticArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}

#: Stamped streams whose gaps the recorder counts, with the function that reads the stamp.
STAMPED_TOPICS = {
    '/gimbal/joint_states': header_stamp_ns,
    '/gimbal/base_imu': header_stamp_ns,
    '/sim/base_truth': header_stamp_ns,
    '/clock': header_stamp_ns,
    '/los/error': last_double_stamp_ns,
}
#: A progress message every this many joint states.
PROGRESS_EVERY = 10

PARAMETERS = Schema('bag_recorder', {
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
    'write_delay_s': ('Test aid: sleep this long (s) in the callback of every message, to '
                      'play a slow recorder (lockstep must still lose nothing)', 0.0,
                      {'read_only': True, 'minimum': 0.0, 'maximum': 1.0}),
    'tf_rate_hz': ('Rate of the /tf written into the bag from the joint states and the base '
                   'truth (world, base_link, azimuth_link, elevation_link, camera_link; by '
                   'the joint-state stamps), beside /robot_description (the URDF): the 3D '
                   'scene for Foxglove. 0: neither', 50.0,
                   {'read_only': True, 'minimum': 0.0, 'maximum': 1000.0}),
    'drain_timeout_s': ('On SIGINT/SIGTERM/SIGHUP keep taking queued messages until the topics '
                        'are quiet (0.3 s without a message once no publisher is left, 1 s '
                        'otherwise), but at most this long (s, wall)', 10.0,
                        {'read_only': True, 'minimum': 0.0, 'maximum': 600.0}),
    # A wall-clock recording's stamps are DDS reception times, taken by the middleware's
    # threads: under a CPU hog at the default scheduler their wake-ups add milliseconds.
    **REALTIME_PRIORITY_PARAMETER,
    'sched_slice_us': ('Scheduling slice (us) of every thread at the default scheduler in a '
                       'wall-clock recording (Linux >= 6.12 fair scheduler, no privilege '
                       'needed: a thread that wakes with a short slice preempts the running '
                       'one at once; values under 100 are raised to 100); 0: the kernel\'s '
                       'slice. Ignored with sim time and with realtime_priority', 0.0,
                       {'read_only': True, 'minimum': 0.0, 'maximum': 100000.0}),
})
#: The topic whose subscription the recorder creates last (the simulator's start gate).
GATE_TOPIC = '/gimbal/joint_states'


def rosbags_qos(profile):
    """The rosbags ``Qos`` of an rclpy ``QoSProfile`` (the enums share rmw's numbers)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def duration(d):
        ns = d.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)
    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               duration(profile.deadline), duration(profile.lifespan),
               QosLiveliness(int(profile.liveliness)),
               duration(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


class BagRecorder(Node):
    """Serialized subscriptions -> queue -> writer thread -> rosbag2/MCAP.

    spin_node stops it on SIGINT/SIGTERM/SIGHUP through :meth:`drain`, not by cutting the
    queue."""

    def __init__(self, **kwargs):
        super().__init__('bag_recorder', **kwargs)
        v = declare_all(self, PARAMETERS)
        unknown = [t for t in (*v['topics'], *v['wait_for_publishers']) if t not in STACK_TOPICS]
        if unknown:
            raise SystemExit(f'bag_recorder: unknown topics {unknown}; '
                             f'known: {list(STACK_TOPICS)}')
        self.path = v['output_dir']
        self.flush_period_s = v['flush_period_s']
        self.write_delay_s = v['write_delay_s']
        self.drain_timeout_s = v['drain_timeout_s']
        self.gaps = {t: StampGapCounter() for t in v['topics'] if t in STAMPED_TOPICS}
        self.last_message_wall = time.monotonic()
        self.gap_warned_at = 0.0
        self.pub_progress = self.create_publisher(ClockMsg, PROGRESS_TOPIC, CONTROL_QOS)
        self.progress_msg = ClockMsg()
        self.progress_sent_ns = -1
        if os.path.exists(self.path):
            raise SystemExit(f'bag_recorder: {self.path} exists; refusing to overwrite')
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.queue: deque = deque()
        self.counts = {}
        self.running = True
        # Wall-clock recordings are stamped at DDS reception (module docstring).
        self.taker = None if self.get_parameter('use_sim_time').value else ReceptionTaker(
            f'{self.get_name()}_reader', self.context, self.get_namespace())
        # Each topic's connection is written at its first message, with the QoS its
        # publishers offered when the recording started (so a player can offer the same);
        # topics that got no message, at close.
        self.typestore = typestore
        self.connections = {}
        self.offered_qos = {}  # topic -> [rosbags Qos], see _learn_offered_qos
        self.scene = SceneFrames(typestore, v['tf_rate_hz']) if v['tf_rate_hz'] > 0 else None
        self.scene_connections = {}
        self.scene_counts = {TF_TOPIC: 0, DESCRIPTION_TOPIC: 0}
        if self.scene is not None:
            self._write_scene(DESCRIPTION_TOPIC, self.get_clock().now().nanoseconds,
                              self.scene.robot_description())
        for topic in v['topics']:
            self.counts[topic] = 0
            if topic != GATE_TOPIC:
                self._subscribe(topic)
        self.topics = list(v['topics'])
        self.thread = threading.Thread(target=self._write_loop, daemon=True)
        self.thread.start()
        apply_scheduling(self, v['realtime_priority'], v['sched_slice_us'],
                         realtime=self.taker is not None)
        self.get_logger().info(f'recording {len(v["topics"])} topics to {self.path}')
        # DDS discovery between two peers can lag by seconds: the gate topic is subscribed last,
        # once the other streams' publishers are known, and the simulator waits for it.
        self.waiting = [t for t in v['wait_for_publishers'] if t in self.counts]
        self.wait_deadline = time.monotonic() + v['wait_for_publishers_timeout_s']
        self.gate_timer = None
        if GATE_TOPIC in self.counts:
            self.create_timer(0.05, self._progress_tick, clock=steady_clock())
            self.gate_timer = self.create_timer(0.05, self._open_gate, clock=steady_clock())
            self._open_gate()

    def _subscribe(self, topic: str) -> None:
        cls, on_message = message_class(STACK_TOPICS[topic]), self._callback(topic)
        if self.taker is not None:
            self.taker.subscribe(cls, topic, RECORDER_QOS, on_message)
            return
        clock = self.get_clock()
        self.create_subscription(cls, topic, lambda raw: on_message(raw, clock.now().nanoseconds),
                                 RECORDER_QOS, raw=True)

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
        self._learn_offered_qos()
        self._subscribe(GATE_TOPIC)

    def _connection(self, topic: str):
        """The bag connection of ``topic``, written at its first message with the QoS
        profiles its publishers offer (rosbag2's ``offered_qos_profiles``)."""
        conn = self.connections.get(topic)
        if conn is None:
            conn = self.connections[topic] = self.writer.add_connection(
                topic, STACK_TOPICS[topic], typestore=self.typestore,
                offered_qos_profiles=self.offered_qos.get(topic, []))
        return conn

    def _scene_message(self, topic: str, stamp: int, raw: bytes) -> None:
        """/tf from the joint states (the newest base truth's attitude), in the writer
        thread; a message it cannot read is recorded and skipped here."""
        try:
            if topic == '/sim/base_truth':
                self.scene.update_base(raw)
            elif topic == GATE_TOPIC:
                tf = self.scene.transforms(raw)
                if tf is not None:
                    self._write_scene(TF_TOPIC, stamp, tf)
        except Exception:  # noqa: BLE001 - a malformed message: no /tf from it
            return

    def _write_scene(self, topic: str, stamp: int, raw: bytes) -> None:
        conn = self.scene_connections.get(topic)
        if conn is None:
            conn = self.scene_connections[topic] = self.writer.add_connection(
                topic, TF_TYPE if topic == TF_TOPIC else DESCRIPTION_TYPE,
                typestore=self.typestore,
                offered_qos_profiles=TF_QOS if topic == TF_TOPIC else DESCRIPTION_QOS)
        self.writer.write(conn, stamp, raw)
        self.scene_counts[topic] += 1

    def _learn_offered_qos(self) -> None:
        """The QoS profiles the publishers of each topic offer, from the graph, once, as the
        recording starts (the gate opens). Not per message from the writer thread: a graph
        query there stalled the stamping of the first messages by several ms."""
        for topic in self.topics:
            try:
                self.offered_qos[topic] = [rosbags_qos(info.qos_profile) for info in
                                           self.get_publishers_info_by_topic(topic)]
            except Exception:  # noqa: BLE001 - graph query failed: recorded without QoS
                self.offered_qos[topic] = []

    def _callback(self, topic):
        """``on_message(raw, stamp_ns)`` of ``topic``: queue it for the writer, count it and
        its stamp's gaps, and say the progress (gate topic)."""
        queue, counts = self.queue, self.counts
        gaps = self.gaps.get(topic)
        stamp_of = STAMPED_TOPICS.get(topic)
        delay = self.write_delay_s
        progress = topic == GATE_TOPIC

        def on_message(raw: bytes, stamp: int) -> None:
            if delay:
                time.sleep(delay)
            queue.append((topic, stamp, raw))
            counts[topic] += 1
            self.last_message_wall = time.monotonic()
            if gaps is None:
                return
            try:
                stamp_ns = stamp_of(raw)
            except Exception:  # noqa: BLE001  (a malformed message: stored, not accounted)
                return
            if gaps.add(stamp_ns):
                self._warn_gaps()
            if progress and (gaps.count - 1) % PROGRESS_EVERY == 0:  # the 1st, 11th, ...
                self._publish_progress(stamp_ns)
        return on_message

    def _progress_tick(self) -> None:
        """The newest state taken, if the 1-in-PROGRESS_EVERY messages have not said it yet
        (the end of a run: the simulator waits for its last state before it exits)."""
        g = self.gaps.get(GATE_TOPIC)
        if g is not None and g.last_ns is not None and g.last_ns > self.progress_sent_ns:
            self._publish_progress(g.last_ns)

    def _publish_progress(self, stamp_ns: int) -> None:
        self.progress_sent_ns = stamp_ns
        self.progress_msg.clock.sec, self.progress_msg.clock.nanosec = divmod(stamp_ns,
                                                                              1_000_000_000)
        self.pub_progress.publish(self.progress_msg)

    def _warn_gaps(self) -> None:
        now = time.monotonic()
        if now - self.gap_warned_at < 1.0:
            return
        self.gap_warned_at = now
        lost = ', '.join(f'{t} {g.missing}' for t, g in self.gaps.items() if g.missing)
        self.get_logger().warning(f'samples missing so far (gaps in the stamps): {lost}; the '
                                  'machine or the recorder is not keeping up')

    def accounting(self) -> dict:
        """Per topic: stored count, and for stamped streams the gaps (plain data)."""
        out = {}
        for topic, n in self.counts.items():
            out[topic] = self.gaps[topic].summary() if topic in self.gaps else {'stored': n}
        return out

    def drain(self, executor) -> None:
        """Keep taking queued messages after a stop request until the topics are quiet."""
        # The progress of the last state taken (the simulator may wait for it to exit).
        self._progress_tick()
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.drain_timeout_s:
            publishers_left = any(self.count_publishers(t) for t in self.counts)
            quiet = time.monotonic() - self.last_message_wall
            if quiet > (1.0 if publishers_left else 0.3):
                break
            executor.spin_once(timeout_sec=0.05)

    def _write_loop(self) -> None:
        idle = threading.Event()
        next_flush = time.monotonic() + self.flush_period_s
        while self.running or self.queue:
            if time.monotonic() >= next_flush:
                flush_chunk(self.writer)
                next_flush = time.monotonic() + self.flush_period_s
            try:
                topic, stamp, raw = self.queue.popleft()
            except IndexError:
                idle.wait(0.002)
                continue
            self.writer.write(self._connection(topic), stamp, raw)
            if self.scene is not None:
                self._scene_message(topic, stamp, raw)

    def close(self) -> None:
        """Drain the queue and finalize the bag (metadata.yaml, MCAP summary)."""
        if self.taker is not None:
            try:
                self.taker.stop()  # what DDS still holds is taken first
            except Exception as exc:  # noqa: BLE001 - the bag is finalized all the same
                self.taker.error = self.taker.error or exc
            if self.taker.error is not None:
                print(f'[bag_recorder] ERROR: taking the messages failed '
                      f'({self.taker.error!r}): the bag may lack messages after that moment '
                      '(the stamp gaps below count them)', file=sys.stderr, flush=True)
        self.running = False
        self.thread.join(timeout=30.0)
        for topic in self.topics:  # every recorded topic is in the bag, with or without messages
            self._connection(topic)
        accounting = self.accounting()
        self.writer.set_custom_data(ACCOUNTING_KEY, json.dumps(accounting, sort_keys=True))
        self.writer.close()
        total = sum(self.counts.values())
        # The context may already be shut down (SIGINT): plain stderr, not rosout.
        missing = {t: a['missing'] for t, a in accounting.items() if a.get('missing')}
        print(f'[bag_recorder] bag {self.path} finalized: {total} messages: '
              + ', '.join(f'{t}={n}' for t, n in self.counts.items() if n)
              + (f'; missing (gaps in the stamps): {missing}' if missing else
                 '; no gaps in the stamped streams'), file=sys.stderr)


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_analysis bag_recorder``."""
    from gimbal_ros.runtime import spin_node
    # The writer thread (MCAP writes, chunk flushes, a new topic's connection) would hold the
    # GIL for up to the default 5 ms switch interval while messages wait to be taken: the
    # sim-clock stamps (and, before the reception-time stamping, the wall-clock ones) then
    # lag by that much (seen: 6 ms at the start of a played-back bag), and so does the
    # progress the lockstep simulator waits for.
    sys.setswitchinterval(5e-4)
    spin_node(BagRecorder, args)


if __name__ == '__main__':
    main()
