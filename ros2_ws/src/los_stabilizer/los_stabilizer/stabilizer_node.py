"""ROS 2 adapter of the outer loop: ``ros2 run los_stabilizer los_stabilizer_node``.

Subscribes ``/gimbal/base_imu``, ``/gimbal/joint_states``, ``/gimbal/joint_target`` and
``/los/target``; publishes ``/gimbal/joint_reference`` at each IMU sample and ``/los/error``.
All algorithms live in :mod:`los_stabilizer.outer_loop` (no rclpy there).
"""
from __future__ import annotations


import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from gimbal_model.kinematics import inverse_kinematics, los_vector
from gimbal_model.params import load_params
from gimbal_ros.cdr import Float64ArrayCodec, decode_imu, decode_joint_state
from gimbal_ros.messages import (MAX_RATE_RAD_S, REFERENCE_LAYOUT, MessageError, Throttle,
                                 quaternion_matrix, vector3,
                                 bounded, finite_array, labelled_array,
                                 parse_joint_state, stamp_to_ns, stamp_to_s)
from gimbal_ros.parameters import declare_all, guarded
from gimbal_ros.runtime import apply_realtime_priority
from gimbal_ros.start_gate import StartGate
from gimbal_ros.qos import CONTROL_QOS, STREAM_QOS

from .attitude_source import AttitudeSourceError
from .outer_loop import OuterLoop, TargetError, los_error
from .parameters import STABILIZER_SCHEMA, make_outer_loop

#: Consecutive out-of-order IMU samples after which the node re-synchronizes to the stream.
RESYNC_AFTER = 50

#: /los/error fields: estimated pointing error (from the IMU attitude and the joint state of
#: the same stamp), the world-frame LOS target it is measured against (azimuth, polar angle),
#: and that stamp (s; Float64MultiArray has no header), so a bag pairs it exactly.
LOS_ERROR_FIELDS = ('total_rad', 'azimuth_rad', 'elevation_rad', 'target_azimuth_rad',
                    'target_polar_rad', 'stamp_s')
LOS_ERROR_LAYOUT = labelled_array(LOS_ERROR_FIELDS, []).layout


def _remember(recent: dict, key: int, value, keep: int = 50) -> None:
    """Keep ``value`` under ``key``, dropping the oldest entries beyond ``keep``."""
    recent[key] = value
    while len(recent) > keep:
        del recent[next(iter(recent))]


class LosStabilizerNode(Node):
    """Thin adapter around :class:`OuterLoop`."""

    def __init__(self, **kwargs):
        super().__init__('los_stabilizer', **kwargs)
        self.throttle = Throttle(self.get_logger())
        self.values = declare_all(self, STABILIZER_SCHEMA)
        apply_realtime_priority(self, self.values['realtime_priority'],
                                realtime=not self.get_parameter('use_sim_time').value)
        params = load_params(self.values['model.params_file'] or None)
        self.joint_limits = tuple(zip(params.lower_limit_rad, params.upper_limit_rad))
        try:
            self.loop = self._make_loop(self.values)
            # One step of a scratch loop: the kernels are loaded now, not at the first sample.
            scratch = self._make_loop(self.values)
            scratch.initialize(0.0, np.array([0.3, 1.2]), np.eye(3))
            scratch.step(1e-3, np.eye(3), np.zeros(3))
        except ValueError as exc:
            raise SystemExit(f'los_stabilizer: invalid parameters: {exc}') from exc
        self.add_on_set_parameters_callback(guarded(STABILIZER_SCHEMA, self._apply))
        qos = STREAM_QOS
        self.pub_ref = self.create_publisher(Float64MultiArray, '/gimbal/joint_reference', qos)
        self.pub_err = self.create_publisher(Float64MultiArray, '/los/error', qos)
        self.published = {'/gimbal/joint_reference': 0, '/los/error': 0}
        self.ref_codec = Float64ArrayCodec(REFERENCE_LAYOUT, 6)
        self.err_codec = Float64ArrayCodec(LOS_ERROR_LAYOUT, len(LOS_ERROR_FIELDS))
        self.create_subscription(Float64MultiArray, '/gimbal/joint_target',
                                 lambda m: self._on_target(m, 'joint'), CONTROL_QOS)
        self.create_subscription(Float64MultiArray, '/los/target',
                                 lambda m: self._on_target(m, 'los'), CONTROL_QOS)
        self.q = None
        # /los/error pairs a joint state with the IMU sample of the same stamp (ns), whichever
        # arrives second: {stamp_ns: q} and {stamp_ns: (R_WB, target_w, target az, polar)}.
        self.recent_states: dict[int, np.ndarray] = {}
        self.recent_imu: dict[int, tuple] = {}
        self.t_imu = None
        self.pending_imu = None
        self.backwards = 0
        # The inputs are taken once the reference reaches its readers (the controller, a
        # recorder): a reference 0 published before that is lost, and in lockstep the
        # controller would wait for it until the simulator's lockstep timeout.
        self.gate = StartGate(self, [(self.pub_ref, self.values['min_reference_subscribers'])],
                              self._subscribe_inputs)
        self.get_logger().info('los_stabilizer ready: waiting for joint states and IMU')

    def _subscribe_inputs(self) -> None:
        """Raw (serialized) subscriptions on the 1 kHz streams, read by gimbal_ros.cdr."""
        self.create_subscription(Imu, '/gimbal/base_imu', self._on_imu, CONTROL_QOS, raw=True)
        self.create_subscription(JointState, '/gimbal/joint_states', self._on_state, CONTROL_QOS,
                                 raw=True)

    def _make_loop(self, v) -> OuterLoop:
        return make_outer_loop(v, self.joint_limits)

    def _apply(self, changes: dict) -> None:
        merged = dict(self.values, **{k: (list(v) if hasattr(v, '__len__') and not
                                          isinstance(v, str) else v) for k, v in changes.items()})
        # Validates everything (ValueError with the reason), then applies it to the live loop.
        self.loop.reconfigure(self._make_loop(merged))
        self.values = merged

    # ------------------------------------------------------------------ callbacks
    def _on_state(self, raw: bytes) -> None:
        try:
            msg = decode_joint_state(raw)
            self.q, _ = parse_joint_state(msg, need_velocity=False)
        except MessageError as exc:
            self.throttle.warn('state', f'rejected joint state: {exc}')
            return
        self._flush_pending()  # the first IMU sample came before the first state
        if self.pub_err.get_subscription_count() == 0:
            return  # /los/error is for monitoring: not paired or computed while unsubscribed
        key = stamp_to_ns(msg.header.stamp)
        imu = self.recent_imu.pop(key, None)
        if imu is not None:
            self._publish_error(self.q, *imu, key)
        else:
            _remember(self.recent_states, key, self.q)

    def _on_target(self, msg: Float64MultiArray, kind: str) -> None:
        try:
            target = finite_array(msg, 2, f'{kind} target')
            t = self.t_imu if self.t_imu is not None else 0.0
            if kind == 'joint':
                duration = self.loop.command_joint_target(target, t)
            else:
                duration = self.loop.command_los_target(target, t)
        except (MessageError, TargetError) as exc:
            self.get_logger().warning(f'rejected {kind} target, keeping the current one: {exc}')
            return
        self.get_logger().info(f'{kind} target {target.round(4).tolist()} rad: '
                               f'{self.loop.profile} slew of {duration:.3f} s')

    def _on_imu(self, raw: bytes) -> None:
        try:
            msg = decode_imu(raw)
            # attitude.source estimate reads the raw gyro and accelerometer only.
            estimate = self.loop.attitude.cfg.estimate
            if not estimate and msg.orientation_covariance0 == -1.0:
                raise MessageError('base_imu: the message has no orientation '
                                   '(orientation_covariance[0] = -1); attitude.source estimate '
                                   'takes rates and accelerations only')
            rot = None if estimate else quaternion_matrix(msg.orientation)
            force = (vector3(msg.linear_acceleration, 'base_imu linear acceleration', 1e3)
                     if estimate else None)
            w = msg.angular_velocity
            omega = np.array([w.x, w.y, w.z], dtype=float)
            if not np.all(np.isfinite(omega)):
                raise MessageError(f'base_imu: non-finite angular velocity {omega.tolist()}')
            bounded(omega, MAX_RATE_RAD_S, 'base_imu angular velocity')
            t = stamp_to_s(msg.header.stamp)
            key = stamp_to_ns(msg.header.stamp)
            if self.t_imu is not None and t <= self.t_imu:
                self.backwards += 1
                if self.backwards < RESYNC_AFTER:
                    raise MessageError(f'base_imu: out-of-order stamp {t:.6f} <= '
                                       f'{self.t_imu:.6f}')
                # A long run of "old" samples means the last accepted stamp was the bad one
                # (a spoofed or corrupt future stamp): follow the stream again.
                self.get_logger().warning(f'base_imu: {self.backwards} samples behind '
                                          f'{self.t_imu:.6f} s: re-synchronizing to {t:.6f} s')
                self.loop.resynchronize()
            self.backwards = 0
        except MessageError as exc:
            self.throttle.warn('imu', f'rejected IMU sample: {exc}')
            return
        if not self.loop.initialized and self.q is None:
            # The loop starts from the joint angles: held until the first joint state.
            self.pending_imu = (t, rot, omega, force, key)
            return
        self._process(t, rot, omega, force, key)

    def _flush_pending(self) -> None:
        """Process the IMU sample held back until the first joint state."""
        if self.pending_imu is not None and self.q is not None:
            pending, self.pending_imu = self.pending_imu, None
            self._process(*pending)

    def _process(self, t: float, rot_imu, omega: np.ndarray, force, key: int) -> None:
        """Reference for the IMU sample at ``t`` (s; ``key``: its stamp in ns), then the
        ``/los/error`` of that instant once the joint state of the same stamp is in."""
        try:
            rot = self.loop.base_attitude(t, rot_imu, omega, force)
        except AttitudeSourceError as exc:
            self.throttle.warn('attitude', f'rejected IMU sample: {exc}')
            return
        if not self.loop.initialized:
            self.loop.initialize(t, self.q, rot)
            self.get_logger().info(f'holding the current LOS (joints {self.q.round(4).tolist()})')
        self.t_imu = t
        q_d, qd_d, qdd_d = self.loop.step(t, rot, omega)
        if not (np.all(np.isfinite(q_d)) and np.all(np.isfinite(qd_d)) and
                np.all(np.isfinite(qdd_d))):
            self.throttle.warn('nan', 'non-finite reference suppressed')
            return
        self.pub_ref.publish(self.ref_codec.encode((*q_d, *qd_d, *qdd_d)))
        self.published['/gimbal/joint_reference'] += 1
        if self.pub_err.get_subscription_count() == 0:
            return
        target = self.loop.los_target_world(t)
        t_az, t_polar = inverse_kinematics(target, float(q_d[0]))
        q = self.recent_states.pop(key, None)
        if q is not None:
            self._publish_error(q, rot, target, t_az, t_polar, key)
        else:
            _remember(self.recent_imu, key, (rot, target, t_az, t_polar))

    def _publish_error(self, q, rot, target, t_az: float, t_polar: float, key: int) -> None:
        """``/los/error`` from the IMU attitude and the joint angles of the stamp ``key`` (ns)."""
        total, e_az, e_el = los_error(rot @ los_vector(q), target)
        self.pub_err.publish(self.err_codec.encode((total, e_az, e_el, t_az, t_polar,
                                                    key * 1e-9)))
        self.published['/los/error'] += 1


def main(args=None) -> None:
    from gimbal_ros.runtime import spin_node
    spin_node(LosStabilizerNode, args)


if __name__ == '__main__':
    main()
