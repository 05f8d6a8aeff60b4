"""The simulator's output messages: publishers, serialized templates and published counts.

Every 1 kHz message goes out serialized from a template (:mod:`gimbal_ros.cdr`): no rclpy
message objects in the step.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from gimbal_model.rotations import quaternion_xyzw
from gimbal_ros.cdr import ClockCodec, ImuCodec, JointStateCodec
from gimbal_ros.decimation import StampDecimator
from gimbal_ros.messages import JOINT_NAMES, s_to_ns
from gimbal_ros.qos import STREAM_QOS

from .payload_imu import PAYLOAD_FRAME, PAYLOAD_IMU_TOPIC

STREAMS = ('/gimbal/joint_states', '/gimbal/base_imu', '/sim/base_truth')
#: The vehicle's pose on its flight path (``flight_path.pose_rate_hz``; with a flight path).
POSE_TOPIC = '/sim/base_pose'


def _imu_codec(imu, truth: bool, frame: str = 'base_link') -> ImuCodec:
    """Codec with the covariances of ``imu`` (an :class:`ImuModel`; zero for the truth): the
    attitude output's per-axis variance (:meth:`ImuModel.orientation_variance_rad2`) and the
    gyro and accelerometer white noise per sample."""
    if truth:
        return ImuCodec(frame, *([0.0] * 9 for _ in range(3)))
    cfg = imu.cfg
    o = imu.orientation_variance_rad2()
    diag = lambda a, b, c: [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c]  # noqa: E731
    return ImuCodec(frame, diag(*o), diag(*[cfg.gyro_sigma_rad_s ** 2] * 3),
                    diag(*[cfg.accel_sigma_m_s2 ** 2] * 3))


def _encode_imu(codec: ImuCodec, sample) -> bytes:
    av, sf = sample.angular_velocity_rad_s, sample.specific_force_m_s2
    return codec.encode(s_to_ns(sample.t_s), quaternion_xyzw(sample.rotation_world_from_base),
                        (float(av[0]), float(av[1]), float(av[2])),
                        (float(sf[0]), float(sf[1]), float(sf[2])))


class SimOutputs:
    """Publishers of the simulator node and what each has published."""

    def __init__(self, node, imu, with_clock: bool, monitor_rate_hz: float,
                 with_pose: bool = False, payload_imu=None):
        self.js = node.create_publisher(JointState, STREAMS[0], STREAM_QOS)
        self.imu = node.create_publisher(Imu, STREAMS[1], STREAM_QOS)
        self.truth = node.create_publisher(Imu, STREAMS[2], STREAM_QOS)
        self.truth_decimator = StampDecimator(monitor_rate_hz)  # ``monitor_rate_hz``
        self.clock = node.create_publisher(Clock, '/clock', STREAM_QOS) if with_clock else None
        self.pose = node.create_publisher(PoseStamped, POSE_TOPIC, STREAM_QOS)
        self.pose_msg = PoseStamped()
        self.pose_msg.header.frame_id = 'world'
        self.published = dict.fromkeys(STREAMS + (('/clock',) if with_clock else ()) +
                                       ((POSE_TOPIC,) if with_pose else ()), 0)
        self.js_codec, self.clock_codec = JointStateCodec(JOINT_NAMES), ClockCodec()
        self.imu_codec, self.truth_codec = _imu_codec(imu, False), _imu_codec(imu, True)
        self.payload = None
        if payload_imu is not None:  # a PayloadImu: /gimbal/payload_imu in camera_link
            self.payload = node.create_publisher(Imu, PAYLOAD_IMU_TOPIC, STREAM_QOS)
            self.payload_codec = _imu_codec(payload_imu.model, False, PAYLOAD_FRAME)
            self.published[PAYLOAD_IMU_TOPIC] = 0

    def exogenous(self, sim, k: int) -> None:
        """IMU sample(s) due at step ``k`` and the base truth (functions of the base motion)."""
        base = sim.imu_due(k)
        for sample in sim.imu_ready(k):
            self.imu.publish(_encode_imu(self.imu_codec, sample))
            self.published[STREAMS[1]] += 1
        # The truth is for analysis: not built (about 30 us a step) while nobody subscribes, and
        # at most at monitor_rate_hz.
        if (base is not None and self.truth.get_subscription_count() > 0
                and self.truth_decimator.due(s_to_ns(k * sim.dt))):  # the truth's stamp
            self.truth.publish(_encode_imu(self.truth_codec, sim.base_truth(k, base)))
            self.published[STREAMS[2]] += 1
        if sim.pose_due(k):
            self._publish_pose(sim, k)

    def _publish_pose(self, sim, k: int) -> None:
        """``/sim/base_pose``: the position on the flight path and the base attitude (world)."""
        t = k * sim.dt
        (px, py, pz), _ = sim.base_position(t)
        msg = self.pose_msg
        sec, nsec = divmod(s_to_ns(t), 1_000_000_000)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nsec)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = px, py, pz
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = quaternion_xyzw(sim.base_state(t).rotation_world_from_base)
        self.pose.publish(msg)
        self.published[POSE_TOPIC] += 1

    def payload_imu(self, sim, k: int) -> None:
        """The payload IMU sample(s) due at step ``k`` (of the state of step ``k``)."""
        if self.payload is None:
            return
        for sample in sim.payload_imu_ready(k):
            self.payload.publish(_encode_imu(self.payload_codec, sample))
            self.published[PAYLOAD_IMU_TOPIC] += 1

    def joint_state(self, stamp_ns: int, q, qd, effort) -> None:
        """The joint state (effort = the torque applied over the last step), then ``/clock``."""
        self.js.publish(self.js_codec.encode(stamp_ns, (float(q[0]), float(q[1])),
                                             (float(qd[0]), float(qd[1])),
                                             (float(effort[0]), float(effort[1]))))
        self.published[STREAMS[0]] += 1
        if self.clock is not None:
            self.clock.publish(self.clock_codec.encode(stamp_ns))
            self.published['/clock'] += 1
