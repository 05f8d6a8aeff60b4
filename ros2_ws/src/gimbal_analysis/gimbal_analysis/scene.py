"""The 3D scene of a run for bags: ``/tf`` from the joint states and the base attitude, and
``/robot_description`` (the URDF), serialized with rosbags' type store (Jazzy's Python
``tf2_msgs`` is not on the package registries; the bag needs only the CDR bytes).

Frames: :mod:`gimbal_model.frames` (``world -> base_link -> azimuth_link -> elevation_link
-> camera_link``); ``world -> base_link`` is the base attitude of ``/sim/base_truth`` (the scene
shows the true motion), the joints are the joint states'. The camera link's x axis is the line
of sight. The same messages serve the bag (:mod:`gimbal_analysis.recorder_node`) and the live
view (:mod:`gimbal_analysis.view_node`).
"""
from __future__ import annotations

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime

from gimbal_model.frames import GimbalFrames
from gimbal_model.rotations import quaternion_matrix, quaternion_xyzw
from gimbal_model.urdf_io import default_urdf_path
from gimbal_ros.cdr import decode_imu, decode_joint_state

TF_TOPIC, DESCRIPTION_TOPIC = '/tf', '/robot_description'
TF_TYPE, DESCRIPTION_TYPE = 'tf2_msgs/msg/TFMessage', 'std_msgs/msg/String'


def _qos(depth: int, durability: QosDurability) -> Qos:
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE, durability, zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


#: The offered QoS written with each topic: /tf as tf2's broadcaster (depth 100), the robot
#: description latched (transient local, depth 1) as robot_state_publisher offers it.
TF_QOS = [_qos(100, QosDurability.VOLATILE)]
DESCRIPTION_QOS = [_qos(1, QosDurability.TRANSIENT_LOCAL)]


class SceneFrames:
    """``/tf`` messages from serialized joint states (at most ``rate_hz``, by their stamps)
    and the newest serialized base truth."""

    def __init__(self, typestore, rate_hz: float = 50.0):
        self.ts = typestore
        self.period_ns = int(round(1e9 / rate_hz)) if rate_hz > 0 else None
        self.next_ns = None
        self.rotation_world_from_base = np.eye(3)
        self.base_raw = None  # the newest base truth not decoded yet
        self.frames = GimbalFrames.from_urdf()
        t = typestore.types
        self._tf, self._stamped = t[TF_TYPE], t['geometry_msgs/msg/TransformStamped']
        self._header, self._time = t['std_msgs/msg/Header'], t['builtin_interfaces/msg/Time']
        self._transform = t['geometry_msgs/msg/Transform']
        self._vector = t['geometry_msgs/msg/Vector3']
        self._quat = t['geometry_msgs/msg/Quaternion']

    def update_base(self, raw_imu: bytes) -> None:
        """Keep the newest serialized base truth (``sensor_msgs/Imu``); it is decoded only
        when a ``/tf`` is due (50 of its 1000 samples a second)."""
        self.base_raw = raw_imu

    def transforms(self, raw_joint_state: bytes) -> bytes | None:
        """The serialized ``TFMessage`` for a serialized joint state, or None between the
        ``rate_hz`` instants (by the joint-state stamps; or with a rate of 0)."""
        if self.period_ns is None:
            return None
        msg = decode_joint_state(raw_joint_state)
        stamp = msg.header.stamp
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        if self.next_ns is not None and ns < self.next_ns:
            return None
        self.next_ns = ns + self.period_ns
        return self.tf_message(msg)

    def tf_message(self, msg) -> bytes:
        """The serialized ``TFMessage`` of a decoded joint state (its stamp and positions) and
        the newest base truth, whenever it is due."""
        stamp = msg.header.stamp
        if self.base_raw is not None:
            o = decode_imu(self.base_raw).orientation
            self.rotation_world_from_base = quaternion_matrix(o.x, o.y, o.z, o.w)
            self.base_raw = None
        header_time = self._time(stamp.sec, stamp.nanosec)
        out = []
        for t in self.frames.transforms(msg.position, self.rotation_world_from_base):
            x, y, z, w = quaternion_xyzw(t.rotation)
            px, py, pz = (float(v) for v in t.translation_m)
            out.append(self._stamped(self._header(header_time, t.parent), t.child,
                                     self._transform(self._vector(px, py, pz),
                                                     self._quat(x, y, z, w))))
        return bytes(self.ts.serialize_cdr(self._tf(out), TF_TYPE))

    def robot_description(self) -> bytes:
        """The serialized ``std_msgs/String`` of the shipped URDF."""
        with open(default_urdf_path(), encoding='utf-8') as fh:
            text = fh.read()
        return bytes(self.ts.serialize_cdr(self.ts.types[DESCRIPTION_TYPE](text),
                                           DESCRIPTION_TYPE))
