"""ROS 2 adapter of the outer loop: ``ros2 run los_stabilizer los_stabilizer_node``.

Subscribes ``/gimbal/base_imu``, ``/gimbal/joint_states``, ``/gimbal/payload_imu`` (the
payload gyro, for ``stabilization`` ``direct`` and ``hybrid``), ``/gimbal/joint_target`` and
``/los/target``; publishes ``/gimbal/joint_reference`` at each IMU sample and ``/los/error``.

In the payload modes a base IMU sample is processed once the joint state (with velocities)
and the payload gyro sample of the same stamp are in, as the simulator publishes them each
step (in lockstep nothing else can arrive first); if the next base IMU sample comes before
them, the waiting one is processed without (the loop holds the last payload sample up to
``payload_timeout_s``, then runs ``indirect``). ``/gimbal/status`` reports the configured and
the running mode.

The gimbal manager's commands (:mod:`los_stabilizer.pointing`):
``/gimbal/rate_command`` (``geometry_msgs/Vector3Stamped``: LOS rates, ``z`` pan left, ``y``
tilt down, rad/s; NaN unset; ``frame_id`` ``world`` locks the yaw, ``base_link`` follows the
vehicle, empty: the ``pointing.yaw_mode``), ``/gimbal/attitude_target``
(``geometry_msgs/QuaternionStamped``: the LOS frame's attitude, x along the LOS; all NaN:
rate mode; a roll about the LOS is reported as not achieved), ``/gimbal/roi``
(``geometry_msgs/PointStamped`` in ``world``; NaN: no ROI), ``/sim/base_pose``
(``geometry_msgs/PoseStamped``: the vehicle's position, for the ROI), the services
``/gimbal/neutral`` and ``/gimbal/retract`` (``std_srvs/Trigger``), and ``/gimbal/status``
(``diagnostic_msgs/DiagnosticArray``, 10 Hz: mode, frame, per-axis lock, the command source,
roll not achieved, elevation limit reached, scheduled and late commands).

When a command acts (``command_timing``): ``on_arrival`` (default), at the newest IMU sample's
time; ``at_stamp``, at the first IMU sample at or after the command's own time (``header.stamp``;
for the Float64MultiArray targets a third value ``stamp_s`` under the layout label
``field:azimuth,elevation,stamp_s``), so that a command sent ahead of its time (the scenario
commander's ``lead_s``) acts on the same step of a lockstep run however late it was delivered.
A stamp already past acts on arrival (counted late); one more than ``command_max_lead_s``
ahead is rejected; a zero stamp (unset, or time 0) acts on arrival, or at the first IMU sample
if it arrives before any. All algorithms live in :mod:`los_stabilizer.outer_loop` (no rclpy there).
"""
from __future__ import annotations


import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, QuaternionStamped, Vector3Stamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from gimbal_model.checks import all_finite
from gimbal_model.kinematics import inverse_kinematics, los_vector
from gimbal_model.params import load_params
from gimbal_model.frames import CAMERA_FRAME as PAYLOAD_FRAME
from gimbal_ros.cdr import Float64ArrayCodec, StreamDecoder, decode_imu, encode_diagnostic_array
from gimbal_ros.messages import (MAX_RATE_RAD_S, REFERENCE_LAYOUT, TIMED_TARGET_LABEL,
                                 MessageError, is_timed_target,
                                 quaternion_matrix, vector3,
                                 finite_array, labelled_array,
                                 parse_joint_state, stamp_to_ns, stamp_to_s)
from gimbal_ros.loop_node import LoopNode
from gimbal_ros.parameters import guarded
from gimbal_ros.decimation import StampDecimator
from gimbal_ros.diagnostics import OK, WARN
from gimbal_ros.runtime import steady_clock
from gimbal_ros.start_gate import StartGate
from gimbal_ros.qos import CONTROL_QOS, STREAM_QOS

from .attitude_source import AttitudeSourceError
from .outer_loop import STAMP_TOLERANCE_S, OuterLoop, TargetError, los_error
from .payload_reference import PAYLOAD_MODES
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


class LosStabilizerNode(LoopNode):
    """Thin adapter around :class:`OuterLoop`."""

    def __init__(self, **kwargs):
        super().__init__('los_stabilizer', STABILIZER_SCHEMA, **kwargs)
        self.decode_payload = StreamDecoder(decode_imu)
        params = load_params(self.values['model.params_file'] or None)
        self.joint_limits = tuple(zip(params.lower_limit_rad, params.upper_limit_rad))
        try:
            self.loop = self._make_loop(self.values)
            # One step of a scratch loop: the kernels are loaded now, not at the first sample.
            scratch = self._make_loop(self.values)
            scratch.initialize(0.0, np.array([0.3, 1.2]), np.eye(3))
            scratch.step(1e-3, np.eye(3), np.zeros(3))
            scratch.stabilization = 'hybrid'
            scratch.step(2e-3, np.eye(3), np.zeros(3), (np.zeros(3), np.array([0.3, 1.2]),
                                                        np.zeros(2)))
        except ValueError as exc:
            raise SystemExit(f'los_stabilizer: invalid parameters: {exc}') from exc
        self.add_on_set_parameters_callback(guarded(STABILIZER_SCHEMA, self._apply))
        qos = STREAM_QOS
        self.pub_ref = self.create_publisher(Float64MultiArray, '/gimbal/joint_reference', qos)
        self.pub_err = self.create_publisher(Float64MultiArray, '/los/error', qos)
        self.err_decimator = StampDecimator(self.values['monitor_rate_hz'])
        self.published = {'/gimbal/joint_reference': 0, '/los/error': 0}
        self.ref_codec = Float64ArrayCodec(REFERENCE_LAYOUT, 6)
        self.err_codec = Float64ArrayCodec(LOS_ERROR_LAYOUT, len(LOS_ERROR_FIELDS))
        self.create_subscription(Float64MultiArray, '/gimbal/joint_target',
                                 lambda m: self._on_target(m, 'joint'), CONTROL_QOS)
        self.create_subscription(Float64MultiArray, '/los/target',
                                 lambda m: self._on_target(m, 'los'), CONTROL_QOS)
        self._manager_interfaces()
        self.q = None
        # /los/error pairs a joint state with the IMU sample of the same stamp (ns), whichever
        # arrives second: {stamp_ns: q} and {stamp_ns: (R_WB, target_w, target az, polar)}.
        self.recent_states: dict[int, np.ndarray] = {}
        self.recent_imu: dict[int, tuple] = {}
        self.t_imu = None
        self.pending_imu = None
        # Payload modes: base IMU samples waiting for the joint state and payload gyro sample
        # of their stamp ({stamp_ns: sample}), and those inputs by stamp.
        self.waiting: dict[int, tuple] = {}
        self.recent_payload: dict[int, np.ndarray] = {}
        self.recent_joint: dict[int, tuple] = {}
        self.payload_seen = False
        self.backwards = 0
        # The inputs are taken once the reference reaches its readers (the controller, a
        # recorder): a reference 0 published before that is lost, and in lockstep the
        # controller would wait for it until the simulator's lockstep timeout.
        self.gate = StartGate(self, [(self.pub_ref, self.values['min_reference_subscribers'])],
                              self._subscribe_inputs)
        self.get_logger().info('los_stabilizer ready: waiting for joint states and IMU')

    # ------------------------------------------------------------------ gimbal manager
    def _manager_interfaces(self) -> None:
        self.command_source = 'none'
        self.late_commands = 0       # at_stamp: commands that arrived after their stamp
        self.create_subscription(Vector3Stamped, '/gimbal/rate_command', self._on_rate,
                                 CONTROL_QOS)
        self.create_subscription(QuaternionStamped, '/gimbal/attitude_target',
                                 self._on_attitude, CONTROL_QOS)
        self.create_subscription(PointStamped, '/gimbal/roi', self._on_roi, CONTROL_QOS)
        self.create_subscription(PoseStamped, '/sim/base_pose', self._on_pose, CONTROL_QOS)
        self.create_service(Trigger, '/gimbal/neutral', lambda req, res: self._on_pose_service(
            'neutral', res))
        self.create_service(Trigger, '/gimbal/retract', lambda req, res: self._on_pose_service(
            'retract', res))
        self.pub_status = self.create_publisher(DiagnosticArray, '/gimbal/status', 10)
        self.create_timer(0.1, self._publish_status, clock=steady_clock())

    def _command(self, source: str, stamp_s, command: str, *args):
        """Hand ``command`` (:meth:`OuterLoop.apply`) to the loop: with ``command_timing``
        ``at_stamp`` and a stamp ahead of the newest IMU sample, scheduled for ``stamp_s``;
        otherwise now, at the newest IMU time. Logs and returns None if it is rejected (the
        current target is kept), else the command's result (True if it has none; 'scheduled'
        if it waits for its time)."""
        if self.values['command_timing'] == 'at_stamp' and stamp_s is not None:
            # The loop's time is the IMU stamps' (sim time from 0, in real time too); before
            # the first sample there is none to judge the stamp by: it waits for its time. A
            # zero stamp (unset, or time 0) means now: at the first sample if none came yet.
            now = self.t_imu
            if now is None or (stamp_s != 0.0 and stamp_s > now + STAMP_TOLERANCE_S):
                lead = 0.0 if now is None else stamp_s - now
                if lead > self.values['command_max_lead_s']:
                    self.get_logger().warning(
                        f'rejected {source}: stamped {stamp_s:.6f} s, {lead:.3f} s ahead of the '
                        f'loop\'s time {now:.6f} s (command_max_lead_s '
                        f'{self.values["command_max_lead_s"]}: another clock?)')
                    return None
                try:
                    self.loop.schedule(stamp_s, command, *args, tag=source)
                except TargetError as exc:
                    self.get_logger().warning(f'rejected {source}: {exc}')
                    return None
                self.get_logger().info(f'{source}: scheduled for t={stamp_s:.6f} s')
                return 'scheduled'
            if stamp_s != 0.0 and now - stamp_s > STAMP_TOLERANCE_S:
                self.late_commands += 1
                self.throttle.warn('late', f'{source} stamped {stamp_s:.6f} s arrived at '
                                   f'{now:.6f} s ({now - stamp_s:.3f} s late): applied now '
                                   f'({self.late_commands} late so far)')
        if self.t_imu is None:
            self.get_logger().warning(f'rejected {source}: no IMU sample yet')
            return None
        try:
            out = self.loop.apply(self.t_imu, command, *args)
        except TargetError as exc:
            self.get_logger().warning(f'rejected {source}, keeping the current target: {exc}')
            return None
        self._report(source, command, out)
        return out if out is not None else True

    def _report(self, source: str, command: str, out, t_apply=None) -> None:
        """Log what a command did; the gimbal manager's commands become the command source."""
        when = '' if t_apply is None else f' at t={t_apply:.6f} s'
        if command in ('joint_target', 'los_target'):
            self.get_logger().info(f'{source}{when}: {self.loop.profile} slew of {out:.3f} s')
            return
        self.command_source = source
        if command == 'attitude_target' and out is not None and abs(out) > 1e-3:
            self.get_logger().warning(f'attitude target: roll {out:.4f} rad about the LOS not '
                                      'achieved (2-axis gimbal); /gimbal/status reports it')

    def _scheduled_events(self) -> None:
        """Report the scheduled commands the last step applied (or rejected)."""
        events = self.loop.command_events
        while events:
            ev = events.popleft()
            if ev.error:
                self.get_logger().warning(f'{ev.tag or ev.command} scheduled for '
                                          f'{ev.t_apply_s:.6f} s rejected: {ev.error}')
            else:
                self._report(ev.tag or ev.command, ev.command, ev.result, ev.t_s)

    def _on_rate(self, msg: Vector3Stamped) -> None:
        v = msg.vector
        rates = (v.x, v.y, v.z)
        if rates[0] == rates[0] and abs(rates[0]) > 1e-9:  # a roll rate, not NaN
            self.throttle.warn('roll_rate', f'roll rate {rates[0]} rad/s not achieved: a 2-axis '
                               'gimbal has no roll')
        self._command('/gimbal/rate_command', stamp_to_s(msg.header.stamp), 'rate_command',
                      rates, msg.header.frame_id)

    def _on_attitude(self, msg: QuaternionStamped) -> None:
        q = msg.quaternion
        self._command('/gimbal/attitude_target', stamp_to_s(msg.header.stamp),
                      'attitude_target', (q.x, q.y, q.z, q.w), msg.header.frame_id)

    def _on_roi(self, msg: PointStamped) -> None:
        p = (msg.point.x, msg.point.y, msg.point.z)
        if msg.header.frame_id not in ('', 'world'):
            self.get_logger().warning(f"rejected /gimbal/roi: frame_id {msg.header.frame_id!r}, "
                                      "want 'world' (ENU)")
            return
        point = None if all(math.isnan(c) for c in p) else p
        self._command('/gimbal/roi', stamp_to_s(msg.header.stamp), 'roi', point)

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            self.loop.pointing.update_position(stamp_to_s(msg.header.stamp),
                                               (msg.pose.position.x, msg.pose.position.y,
                                                msg.pose.position.z))
        except ValueError as exc:
            self.throttle.warn('pose', f'rejected /sim/base_pose: {exc}')

    def _on_pose_service(self, which: str, response):
        ok = self._command(f'/gimbal/{which}', None, 'pose', which) is not None
        response.success = ok
        pose = list(getattr(self.loop.pointing.cfg, which + '_joint_rad'))
        response.message = f'{which} pose {pose} rad' if ok else 'rejected: no IMU sample yet'
        return response

    def _publish_status(self) -> None:
        loop = self.loop
        st = loop.pointing.status() if loop.mode == 'pointing' else {
            'mode': {'joint': 'joint_target', 'los': 'los_target'}.get(loop.mode, 'starting'),
            'frame': 'world' if loop.mode == 'los' else 'body', 'yaw': '-', 'pitch': '-',
            'roll_not_achieved_rad': 0.0}
        limit = False
        if loop.last_reference is not None:
            el = float(loop.last_reference[0][1])
            lo, hi = self.joint_limits[1]
            limit = el <= lo + 1e-6 or el >= hi - 1e-6
        values = dict(st, source=self.command_source, elevation_limit_reached=limit,
                      command_timing=self.values['command_timing'],
                      scheduled_commands=len(loop.scheduled), late_commands=self.late_commands,
                      stabilization=loop.stabilization,
                      stabilization_running=loop.active_mode or 'starting')
        values['roll_not_achieved_rad'] = round(float(st['roll_not_achieved_rad']), 6)
        if loop.initialized and self.t_imu is not None:
            az, polar = inverse_kinematics(loop.los_target_world(self.t_imu), 0.0)
            values.update(target_azimuth_rad=round(float(az), 6),
                          target_polar_rad=round(float(polar), 6))
        warn = limit or abs(st['roll_not_achieved_rad']) > 1e-3
        self.pub_status.publish(encode_diagnostic_array(
            self.get_clock().now().nanoseconds, WARN if warn else OK, 'gimbal_manager',
            f"{st['mode']} ({st['frame']} frame)" + ('; elevation limit reached' if limit else ''),
            'los_stabilizer', values))

    def _subscribe_inputs(self) -> None:
        """Raw (serialized) subscriptions on the 1 kHz streams, read by gimbal_ros.cdr."""
        self.create_subscription(Imu, '/gimbal/base_imu', self._on_imu, CONTROL_QOS, raw=True)
        self.create_subscription(JointState, '/gimbal/joint_states', self._on_state, CONTROL_QOS,
                                 raw=True)
        self.create_subscription(Imu, '/gimbal/payload_imu', self._on_payload, CONTROL_QOS,
                                 raw=True)

    def _make_loop(self, v) -> OuterLoop:
        return make_outer_loop(v, self.joint_limits)

    def _apply(self, changes: dict) -> None:
        merged = dict(self.values, **{k: (list(v) if hasattr(v, '__len__') and not
                                          isinstance(v, str) else v) for k, v in changes.items()})
        mode = STABILIZER_SCHEMA['stabilization'].normalize(merged['stabilization'])
        if mode in PAYLOAD_MODES and not self.payload_seen:
            raise ValueError(f'stabilization {mode} needs the payload gyro, and no '
                             '/gimbal/payload_imu sample has come (start gimbal_sim with '
                             'payload_imu.enabled:=true)')
        # Validates everything (ValueError with the reason), then applies it to the live loop.
        decimator = StampDecimator(merged['monitor_rate_hz'])
        self.loop.reconfigure(self._make_loop(merged))
        self.err_decimator, self.values = decimator, merged
        if mode not in PAYLOAD_MODES:
            self._drain(wait=False)   # a sample waiting for payload inputs goes now

    # ------------------------------------------------------------------ callbacks
    def _on_state(self, raw: bytes) -> None:
        try:
            msg = self.decode_state(raw)
            with_velocity = len(msg.velocity) == len(msg.name)
            self.q, qd = parse_joint_state(msg, need_velocity=with_velocity)
        except MessageError as exc:
            self.throttle.warn('state', f'rejected joint state: {exc}')
            return
        key = stamp_to_ns(msg.header.stamp)
        if with_velocity:
            _remember(self.recent_joint, key, (self.q, qd))
        self._flush_pending()  # the first IMU sample came before the first state
        self._drain()
        if self.pub_err.get_subscription_count() == 0 or not self.err_decimator.due(key):
            return  # /los/error is for monitoring: not while unsubscribed, or off its stamps
        imu = self.recent_imu.pop(key, None)
        if imu is not None:
            self._publish_error(self.q, *imu, key)
        else:
            _remember(self.recent_states, key, self.q)

    def _on_target(self, msg: Float64MultiArray, kind: str) -> None:
        """``[az, el]`` (rad), or ``[az, el, stamp_s]`` under the layout label
        ``TIMED_TARGET_LABEL`` (``command_timing`` ``at_stamp``)."""
        source = f'{kind} target'
        try:
            timed = is_timed_target(msg)
            if len(msg.data) == 3 and not timed:
                raise MessageError(f'{source}: 3 values need the layout label '
                                   f'{TIMED_TARGET_LABEL!r} ([az, el, stamp_s])')
            data = finite_array(msg, 3 if timed else 2, source)
            if timed and self.values['command_timing'] != 'at_stamp':
                raise MessageError(f'{source}: a timed target [az, el, stamp_s] needs '
                                   'command_timing at_stamp (now on_arrival)')
        except MessageError as exc:
            self.get_logger().warning(f'rejected {source}, keeping the current one: {exc}')
            return
        target, stamp = data[:2], (float(data[2]) if timed else None)
        self._command(f'{source} {target.round(4).tolist()} rad', stamp, f'{kind}_target',
                      target)

    def _on_imu(self, raw: bytes) -> None:
        try:
            msg = self.decode_imu(raw)
            # attitude.source estimate reads the raw gyro and accelerometer only.
            estimate = self.loop.attitude.cfg.estimate
            if not estimate and msg.orientation_covariance0 == -1.0:
                raise MessageError('base_imu: the message has no orientation '
                                   '(orientation_covariance[0] = -1); attitude.source estimate '
                                   'takes rates and accelerations only')
            rot = None if estimate else quaternion_matrix(msg.orientation)
            force = (vector3(msg.linear_acceleration, 'base_imu linear acceleration', 1e3)
                     if estimate else None)
            omega = vector3(msg.angular_velocity, 'base_imu angular velocity', MAX_RATE_RAD_S)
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
        self._enqueue((t, rot, omega, force, key))

    def _on_payload(self, raw: bytes) -> None:
        try:
            msg = self.decode_payload(raw)
            omega = vector3(msg.angular_velocity, 'payload_imu angular velocity', MAX_RATE_RAD_S)
            if msg.header.frame_id not in ('', PAYLOAD_FRAME):
                raise MessageError(f'payload_imu: frame_id {msg.header.frame_id!r}, want '
                                   f'{PAYLOAD_FRAME!r} (the rates are taken in the camera frame)')
        except MessageError as exc:
            self.throttle.warn('payload', f'rejected payload IMU sample: {exc}')
            return
        self.payload_seen = True
        _remember(self.recent_payload, stamp_to_ns(msg.header.stamp), omega)
        self._drain()

    def _enqueue(self, sample: tuple) -> None:
        """Process a base IMU sample ``(t, rot, omega, force, key)`` now, or, in a payload
        mode, once the joint state and payload sample of its stamp are in."""
        if self.loop.stabilization not in PAYLOAD_MODES or not self.loop.initialized:
            self._drain(wait=False)   # samples left waiting by a payload mode first, in order
            self._process(*sample)
            return
        self.waiting[sample[4]] = sample
        self._drain()

    def _drain(self, wait: bool = True) -> None:
        """Process the waiting samples in stamp order: with their payload inputs when both are
        in, without when a newer sample waits behind (the loop holds the last gyro sample) or
        ``wait`` is false (the mode no longer reads the payload gyro)."""
        while self.waiting:
            key = next(iter(self.waiting))
            state, gyro = self.recent_joint.get(key), self.recent_payload.get(key)
            if state is not None and gyro is not None:
                payload = (gyro, *state)
            elif len(self.waiting) > 1 or not wait:
                payload = None
            else:
                return
            self._process(*self.waiting.pop(key), payload=payload)

    def _flush_pending(self) -> None:
        """Process the IMU sample held back until the first joint state."""
        if self.pending_imu is not None and self.q is not None:
            pending, self.pending_imu = self.pending_imu, None
            self._process(*pending)

    def _process(self, t: float, rot_imu, omega: np.ndarray, force, key: int,
                 payload=None) -> None:
        """Reference for the IMU sample at ``t`` (s; ``key``: its stamp in ns; ``payload``:
        ``(omega_C, q, q_dot)`` of that stamp in the payload modes), then the ``/los/error``
        of that instant once the joint state of the same stamp is in."""
        try:
            rot = self.loop.base_attitude(t, rot_imu, omega, force)
        except AttitudeSourceError as exc:
            self.throttle.warn('attitude', f'rejected IMU sample: {exc}')
            return
        if not self.loop.initialized:
            self.loop.initialize(t, self.q, rot)
            self.get_logger().info(f'holding the current LOS (joints {self.q.round(4).tolist()})')
        self.t_imu = t
        before = self.loop.active_mode
        try:
            q_d, qd_d, qdd_d = self.loop.step(t, rot, omega, payload)
        except TargetError as exc:
            self.throttle.warn('step', f'rejected sample: {exc}')
            return
        finally:
            if self.loop.command_events:
                self._scheduled_events()
        if self.loop.active_mode != before and before is not None:
            self.get_logger().info(f'stabilization now runs {self.loop.active_mode}'
                                   + ('' if self.loop.active_mode == self.loop.stabilization
                                      else f' (configured {self.loop.stabilization}: no fresh '
                                      'payload gyro sample)'))
        if not all_finite(q_d, qd_d, qdd_d):
            self.throttle.warn('nan', 'non-finite reference suppressed')
            return
        self.pub_ref.publish(self.ref_codec.encode((*q_d, *qd_d, *qdd_d)))
        self.published['/gimbal/joint_reference'] += 1
        if self.pub_err.get_subscription_count() == 0 or not self.err_decimator.due(key):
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
    """Entry point of ``ros2 run los_stabilizer los_stabilizer_node``."""
    from gimbal_ros.runtime import spin_node
    spin_node(LosStabilizerNode, args)


if __name__ == '__main__':
    main()
