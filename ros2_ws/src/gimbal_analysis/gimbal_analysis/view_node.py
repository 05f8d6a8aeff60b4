"""Live 3D view: ``ros2 run gimbal_analysis gimbal_view`` serves the running stack to Foxglove
over its WebSocket protocol (Foxglove SDK for Python), at ``ws://127.0.0.1:8765`` by default.

Open the Foxglove app, *Open connection* -> *Foxglove WebSocket* -> the URL, and import the
shipped layout ``share/gimbal_analysis/config/foxglove_layout.json`` (3D view, LOS error,
torques, tracking; :mod:`gimbal_analysis.view_layout`).

Channels (every one also in the bags, so the layout works on a bag too, except the rays):

- the stack's topics (``topics``), forwarded as the serialized CDR bytes with their ROS 2
  type and ``ros2msg`` schema, as ``foxglove_bridge`` serves a ROS graph: a plot path such as
  ``/gimbal/joint_states.position[0]`` is the same live and on a bag;
- ``/tf`` (``tf2_msgs/msg/TFMessage``): ``world -> base_link -> azimuth_link ->
  elevation_link -> camera_link`` (:mod:`gimbal_model.frames`) from each forwarded joint state
  and the ``base_attitude_topic`` sample of the same stamp
  (:class:`~gimbal_analysis.view_streams.StampPairing`: the scene is of one instant; the two
  streams arrive on separate subscriptions in either order);
- ``/robot_description`` (``std_msgs/msg/String``, the URDF with its visual geometry), sent to
  each client when it subscribes (the WebSocket counterpart of a latched topic);
- ``/gimbal_view/rays`` (``foxglove.SceneUpdate``): the LOS ray (an arrow along
  ``camera_link``'s x axis, frame-locked) and the target ray (in ``world``, from the target of
  the newest ``/los/error``).

Every 1 kHz stream is decimated to at most ``rate_hz`` messages a second by wall time
(:class:`gimbal_analysis.view_streams.WallDecimator`), so the socket never falls behind
whatever the stack's speed (lockstep can run faster than real time). The subscriptions are
best-effort and shallow: the view never makes a writer of the loop wait or retransmit, and a
busy view drops messages, not the loop's time. It is an observer, like the recorder: it may
read ``/sim/base_truth`` (to show the true motion) and never publishes to the loop.
Timestamps are the view's receive time on its clock (sim time with ``use_sim_time``), as in the
recorder's bags.
"""
from __future__ import annotations

import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gimbal_analysis.recorder_node import STACK_TOPICS
from gimbal_analysis.scene import DESCRIPTION_TOPIC, DESCRIPTION_TYPE, TF_TOPIC, TF_TYPE, \
    SceneFrames
from gimbal_analysis.view_streams import (RAYS_TOPIC, StampPairing, WallDecimator,
                                          arrow_orientation_xyzw, target_direction_world)
from gimbal_ros.accounting import header_stamp_ns
from gimbal_ros.cdr import CdrError, decode_float64_array, decode_joint_state
from gimbal_ros.messages import Throttle, message_class
from gimbal_ros.parameters import declare_all, guarded
from gimbal_ros.schema import Schema

#: The streams served by default: joint states, base attitude (IMU and truth), references,
#: torques, LOS error.
DEFAULT_TOPICS = ['/gimbal/joint_states', '/gimbal/base_imu', '/sim/base_truth',
                  '/gimbal/joint_reference', '/gimbal/torque_command', '/los/error']
BASE_ATTITUDE_TOPICS = ('/sim/base_truth', '/gimbal/base_imu')
#: Index of the world-frame target (azimuth, polar angle) in ``/los/error``'s data.
_TARGET_AZ, _TARGET_POLAR = 3, 4

PARAMETERS = Schema('gimbal_view', {
    'host': ('Address the WebSocket server binds (127.0.0.1: this machine only; 0.0.0.0: '
             'every interface)', '127.0.0.1', {'read_only': True}),
    'port': ('TCP port of the WebSocket server; 0: any free port (the log names it)', 8765,
             {'read_only': True, 'minimum': 0, 'maximum': 65535}),
    'rate_hz': ('Most messages a second per stream on the socket (Hz, wall time): the 1 kHz '
                'streams, /tf and the rays are decimated to it', 50.0,
                {'minimum': 0.1, 'maximum': 1000.0}),
    'topics': ('Stack topics forwarded (serialized, with their ROS 2 types)', DEFAULT_TOPICS,
               {'read_only': True}),
    'base_attitude_topic': ('sensor_msgs/Imu whose orientation places base_link in world on '
                            '/tf: the simulator truth (what happened) or the base IMU (what '
                            'the stack measured)', '/sim/base_truth',
                            {'read_only': True, 'choices': BASE_ATTITUDE_TOPICS}),
    'message_backlog': ('Messages buffered per client; when it is full the oldest stream '
                        'message is dropped', 1024,
                        {'read_only': True, 'minimum': 16, 'maximum': 1_000_000}),
})
#: Shallow best-effort reader: compatible with the stack's reliable writers, and never asks
#: them to resend.
VIEW_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
_LOS_COLOR = (0.1, 0.85, 0.2, 1.0)
_TARGET_COLOR = (0.95, 0.3, 0.1, 1.0)
_RAY_LENGTH_M = 0.6


class GimbalView(Node):
    """ROS subscriptions -> decimation -> Foxglove WebSocket channels."""

    def __init__(self, **kwargs):
        super().__init__('gimbal_view', **kwargs)
        import foxglove
        from foxglove import Channel, Schema as FoxgloveSchema
        from foxglove.channels import SceneUpdateChannel
        from foxglove.websocket import ServerListener
        from rosbags.typesys import Stores, get_typestore

        v = declare_all(self, PARAMETERS)
        unknown = [t for t in v['topics'] if t not in STACK_TOPICS]
        if unknown:
            raise SystemExit(f'gimbal_view: unknown topics {unknown}; known: '
                             f'{list(STACK_TOPICS)}')
        self.throttle = Throttle(self.get_logger())
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.scene = SceneFrames(self.typestore, rate_hz=0.0)
        self.rate_hz = v['rate_hz']
        self.base_topic = v['base_attitude_topic']
        self.sent = {}
        self.started = (time.monotonic(), time.process_time())

        def ros_channel(topic: str, ros_type: str):
            text, _ = self.typestore.generate_msgdef(ros_type, ros_version=2)
            self.sent[topic] = 0
            return Channel(topic, message_encoding='cdr', schema=FoxgloveSchema(
                name=ros_type, encoding='ros2msg', data=text.encode()))

        self.channels = {t: ros_channel(t, STACK_TOPICS[t]) for t in v['topics']}
        self.tf_channel = ros_channel(TF_TOPIC, TF_TYPE)
        self.description_channel = ros_channel(DESCRIPTION_TOPIC, DESCRIPTION_TYPE)
        self.rays_channel = SceneUpdateChannel(RAYS_TOPIC)
        self.sent[RAYS_TOPIC] = 0
        self.description = self.scene.robot_description()
        view = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel) -> None:  # noqa: D102 - SDK thread
                if channel.topic == DESCRIPTION_TOPIC:
                    view.description_channel.log(view.description)
                    view.sent[DESCRIPTION_TOPIC] += 1

        self.decimators = {t: WallDecimator(self.rate_hz) for t in (*v['topics'], TF_TOPIC)}
        self.target_world = None
        self.pairing = StampPairing()
        try:
            self.server = foxglove.start_server(
                name='gimbal_view', host=v['host'], port=v['port'], server_listener=Listener(),
                message_backlog_size=v['message_backlog'])
        except Exception as exc:  # noqa: BLE001 - the SDK's error (port in use, bad address)
            raise SystemExit(f'gimbal_view: cannot serve on {v["host"]}:{v["port"]}: {exc}') \
                from None
        self.port = self.server.port
        for topic in dict.fromkeys((*v['topics'], self.base_topic)):
            self.create_subscription(message_class(STACK_TOPICS[topic]), topic,
                                     self._callback(topic), VIEW_QOS, raw=True)
        self.add_on_set_parameters_callback(guarded(PARAMETERS, self._apply))
        self.get_logger().info(
            f'Foxglove WebSocket server at ws://{v["host"]}:{self.port}: {len(self.channels)} '
            f'topics, /tf, /robot_description and {RAYS_TOPIC} at up to {self.rate_hz:g} Hz')

    def _apply(self, changes: dict) -> None:
        if 'rate_hz' in changes:
            for d in self.decimators.values():
                d.set_rate(changes['rate_hz'])
            self.rate_hz = changes['rate_hz']

    def _callback(self, topic: str):
        channel = self.channels.get(topic)
        decimator = self.decimators.get(topic)
        is_base, is_states, is_error = (topic == self.base_topic,
                                        topic == '/gimbal/joint_states', topic == '/los/error')

        def on_message(raw: bytes) -> None:
            if is_base:
                self._take_base(raw)
            if channel is None:
                return
            now = time.monotonic()
            if not decimator.due(now):
                return
            log_time = self.get_clock().now().nanoseconds
            channel.log(raw, log_time=log_time)
            self.sent[topic] += 1
            if is_error:
                self._take_target(raw)
            if is_states and self.decimators[TF_TOPIC].due(now):
                try:
                    stamp = header_stamp_ns(raw)
                except Exception as exc:  # noqa: BLE001 - struct.error on a short message
                    self.throttle.warn('scene', f'joint state without a stamp: {exc}')
                    return
                for (state, log), base in self.pairing.state(stamp, (raw, log_time)):
                    self._publish_scene(state, base, log)
        return on_message

    def _take_base(self, raw: bytes) -> None:
        try:
            stamp = header_stamp_ns(raw)
        except Exception as exc:  # noqa: BLE001 - struct.error on a short message
            self.throttle.warn('base', f'base attitude sample without a stamp: {exc}')
            return
        for (state, log), base in self.pairing.base(stamp, raw):
            self._publish_scene(state, base, log)

    def _take_target(self, raw: bytes) -> None:
        try:
            data = decode_float64_array(raw).data
            self.target_world = target_direction_world(data[_TARGET_AZ], data[_TARGET_POLAR])
        except (CdrError, IndexError, ValueError) as exc:
            self.throttle.warn('los_error', f'/los/error without a usable target: {exc}')

    def _publish_scene(self, raw_state: bytes, raw_base: bytes, log_time: int) -> None:
        self.scene.update_base(raw_base)
        try:
            msg = decode_joint_state(raw_state)
            if len(msg.position) < 2:
                raise CdrError(f'{len(msg.position)} positions, want 2')
            tf = self.scene.tf_message(msg)
        except (CdrError, ValueError) as exc:
            self.throttle.warn('scene', f'no /tf for this sample: {exc}')
            return
        self.tf_channel.log(tf, log_time=log_time)
        self.sent[TF_TOPIC] += 1
        self.rays_channel.log(self._rays(log_time), log_time=log_time)
        self.sent[RAYS_TOPIC] += 1

    def _rays(self, log_time: int):
        from foxglove.messages import (ArrowPrimitive, Color, Pose, Quaternion, SceneEntity,
                                       SceneUpdate, Timestamp, Vector3)

        def arrow(orientation, color):
            return ArrowPrimitive(
                pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0),
                          orientation=Quaternion(x=orientation[0], y=orientation[1],
                                                 z=orientation[2], w=orientation[3])),
                shaft_length=_RAY_LENGTH_M, shaft_diameter=0.006, head_length=0.05,
                head_diameter=0.02, color=Color(r=color[0], g=color[1], b=color[2], a=color[3]))
        stamp = Timestamp(sec=log_time // 1_000_000_000, nsec=log_time % 1_000_000_000)
        entities = [SceneEntity(timestamp=stamp, frame_id='camera_link', id='los_ray',
                                frame_locked=True, arrows=[arrow((0.0, 0.0, 0.0, 1.0),
                                                                 _LOS_COLOR)])]
        if self.target_world is not None:
            entities.append(SceneEntity(
                timestamp=stamp, frame_id='world', id='target_ray', frame_locked=True,
                arrows=[arrow(arrow_orientation_xyzw(self.target_world), _TARGET_COLOR)]))
        return SceneUpdate(entities=entities)

    def destroy_node(self):
        """Stop the WebSocket server and log what it served, then destroy the node."""
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
            self.server = None
            wall, cpu = (time.monotonic() - self.started[0],
                         time.process_time() - self.started[1])
            self.get_logger().info(
                f'served in {wall:.1f} s (CPU {cpu:.1f} s, {100 * cpu / max(wall, 1e-9):.0f} % '
                'of a core): ' + ', '.join(f'{t} {n}' for t, n in self.sent.items()) +
                f'; /tf base samples: {self.pairing.exact} of the same stamp, '
                f'{self.pairing.later} later (the sample of the stamp was dropped)')
        return super().destroy_node()


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_analysis gimbal_view``."""
    from gimbal_ros.runtime import spin_node
    spin_node(GimbalView, args)


if __name__ == '__main__':
    main()
