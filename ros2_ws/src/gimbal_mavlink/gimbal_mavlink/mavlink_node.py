"""MAVLink gimbal manager endpoint: ``ros2 run gimbal_mavlink mavlink_gimbal``.

A MAVLink component (``system_id``, ``component_id`` 154 MAV_COMP_ID_GIMBAL) on ``url``
(pymavlink; default ``udpin:127.0.0.1:14580``: it listens on localhost and answers the last
sender) in front of the stack's gimbal manager (:mod:`los_stabilizer.pointing`):

accepted
    GIMBAL_MANAGER_SET_ATTITUDE, GIMBAL_MANAGER_SET_PITCHYAW, GIMBAL_MANAGER_SET_MANUAL_CONTROL
    (a stick's -1..1, rates scaled by ``manual_max_rate_rad_s``), COMMAND_LONG
    DO_GIMBAL_MANAGER_PITCHYAW, DO_GIMBAL_MANAGER_CONFIGURE (primary and secondary control;
    commands from any other system are then denied with COMMAND_ACK), DO_SET_ROI_LOCATION
    (COMMAND_LONG or COMMAND_INT; converted to the stack's ENU world about ``home_lat_lon_alt``),
    DO_SET_ROI_NONE, REQUEST_MESSAGE for GIMBAL_MANAGER_INFORMATION;
sent
    HEARTBEAT, GIMBAL_MANAGER_INFORMATION (capability flags of what the stack does: pitch and
    yaw, lock and follow, neutral, retract, global ROI, yaw in the earth frame; the URDF's
    limits), GIMBAL_MANAGER_STATUS (flags from ``/gimbal/status``, the primary and secondary
    control) and
    GIMBAL_DEVICE_ATTITUDE_STATUS (the camera's attitude in NED from ``/gimbal/base_imu`` and
    ``/gimbal/joint_states``: what the stack measures), each at its rate.

The frame conversions (NED/FRD <-> ENU/FLU) are in :mod:`gimbal_mavlink.protocol`; the node
moves messages. Incoming MAVLink is read every 5 ms in the executor (no second thread).

Until the stack's manager (the stabilizer) has matched this node's command topics
(``min_command_subscribers``), a command published would be lost (a DDS writer sends only to
the readers it has matched): the HEARTBEAT says MAV_STATE_STANDBY, commands are answered
MAV_RESULT_TEMPORARILY_REJECTED and setpoints are ignored with a warning. Then MAV_STATE_ACTIVE.
"""
from __future__ import annotations

import math
import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, QuaternionStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from gimbal_model.frames import GimbalFrames
from gimbal_model.params import load_params
from gimbal_model.rotations import quaternion_matrix
from gimbal_ros.cdr import CdrError, decode_imu, decode_joint_state
from gimbal_ros.messages import Throttle
from gimbal_ros.parameters import declare_all
from gimbal_ros.qos import CONTROL_QOS
from gimbal_ros.runtime import steady_clock
from gimbal_ros.schema import Schema

from .protocol import (CAP_FLAGS, GimbalManagerProtocol, device_attitude, manager_flags, mav)

PARAMETERS = Schema('mavlink_gimbal', {
    'url': ('pymavlink connection: udpin:HOST:PORT listens (and answers the last sender), '
            'udpout:HOST:PORT sends to a ground station', 'udpin:127.0.0.1:14580',
            {'read_only': True}),
    'system_id': ('MAVLink system id of this gimbal manager', 1,
                  {'read_only': True, 'minimum': 1, 'maximum': 255}),
    'component_id': ('MAVLink component id (154: MAV_COMP_ID_GIMBAL)', 154,
                     {'read_only': True, 'minimum': 1, 'maximum': 255}),
    'gimbal_device_id': ('gimbal_device_id this manager answers to (1-6: a non-MAVLink '
                         'device; 0 in a message addresses all)', 1,
                         {'read_only': True, 'minimum': 1, 'maximum': 255}),
    'heartbeat_rate_hz': ('HEARTBEAT rate (Hz)', 1.0,
                          {'read_only': True, 'minimum': 0.1, 'maximum': 50.0}),
    'status_rate_hz': ('GIMBAL_MANAGER_STATUS rate (Hz)', 5.0,
                       {'read_only': True, 'minimum': 0.1, 'maximum': 100.0}),
    'attitude_status_rate_hz': ('GIMBAL_DEVICE_ATTITUDE_STATUS rate (Hz)', 10.0,
                                {'read_only': True, 'minimum': 0.1, 'maximum': 200.0}),
    'information_rate_hz': ('GIMBAL_MANAGER_INFORMATION rate (Hz; also on REQUEST_MESSAGE)',
                            0.5, {'read_only': True, 'minimum': 0.01, 'maximum': 10.0}),
    'home_lat_lon_alt': ('WGS-84 position of the stack\'s world origin [lat deg, lon deg, alt m]'
                         ': DO_SET_ROI_LOCATION is converted to ENU about it',
                         [0.0, 0.0, 0.0], {'read_only': True}),
    'model.params_file': ('YAML overrides of the URDF (the limits reported)', '',
                          {'read_only': True}),
    'manual_max_rate_rad_s': ('LOS rate of a full GIMBAL_MANAGER_SET_MANUAL_CONTROL stick '
                              '(rad/s)', 0.5, {'read_only': True, 'minimum': 0.01,
                                               'maximum': 10.0}),
    'min_command_subscribers': ('Matched subscriptions /gimbal/attitude_target, '
                                '/gimbal/rate_command and /gimbal/roi must each have before '
                                'MAVLink commands are taken (the stabilizer)', 1,
                                {'read_only': True, 'minimum': 0, 'maximum': 64}),
})
SENSOR_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class MavlinkGimbal(Node):
    """MAVLink <-> the stack's gimbal-manager topics."""

    def __init__(self, **kwargs):
        super().__init__('mavlink_gimbal', **kwargs)
        os.environ['MAVLINK20'] = '1'  # before mavutil picks the dialect: gimbal v2 is MAVLink 2
        from pymavlink import mavutil
        v = declare_all(self, PARAMETERS)
        self.v = v
        self.throttle = Throttle(self.get_logger())
        home = v['home_lat_lon_alt']
        if len(home) != 3 or not all(math.isfinite(x) for x in home):
            raise SystemExit('mavlink_gimbal: home_lat_lon_alt needs [lat, lon, alt]')
        self.protocol = GimbalManagerProtocol(tuple(home), self.v['manual_max_rate_rad_s'])
        params = load_params(v['model.params_file'] or None)
        self.limits = list(zip(params.lower_limit_rad, params.upper_limit_rad))
        self.frames = GimbalFrames.from_urdf()
        try:
            self.conn = mavutil.mavlink_connection(v['url'], source_system=v['system_id'],
                                                   source_component=v['component_id'],
                                                   dialect='common')
        except Exception as exc:  # noqa: BLE001 - pymavlink's error (bad url, port in use)
            raise SystemExit(f'mavlink_gimbal: cannot open {v["url"]}: {exc}') from None
        self.t0 = time.monotonic()
        self.status = {}
        self.raw_state = self.raw_imu = None
        self.counts = {'accepted': 0, 'denied': 0, 'rejected': 0}
        self.pub_attitude = self.create_publisher(QuaternionStamped, '/gimbal/attitude_target',
                                                  CONTROL_QOS)
        self.pub_rate = self.create_publisher(Vector3Stamped, '/gimbal/rate_command', CONTROL_QOS)
        self.pub_roi = self.create_publisher(PointStamped, '/gimbal/roi', CONTROL_QOS)
        self.pose_clients = {w: self.create_client(Trigger, f'/gimbal/{w}')
                             for w in ('neutral', 'retract')}
        self.create_subscription(DiagnosticArray, '/gimbal/status', self._on_status, 10)
        self.create_subscription(JointState, '/gimbal/joint_states',
                                 lambda raw: setattr(self, 'raw_state', raw), SENSOR_QOS,
                                 raw=True)
        self.create_subscription(Imu, '/gimbal/base_imu',
                                 lambda raw: setattr(self, 'raw_imu', raw), SENSOR_QOS, raw=True)
        clock = steady_clock()
        self.create_timer(0.005, self._receive, clock=clock)
        self.create_timer(1.0 / v['heartbeat_rate_hz'], self._heartbeat, clock=clock)
        self.create_timer(1.0 / v['status_rate_hz'], self._manager_status, clock=clock)
        self.create_timer(1.0 / v['attitude_status_rate_hz'], self._attitude_status, clock=clock)
        self.create_timer(1.0 / v['information_rate_hz'], self._information, clock=clock)
        self.get_logger().info(f'MAVLink gimbal manager {v["system_id"]}/{v["component_id"]} '
                               f'on {v["url"]}')

    # ------------------------------------------------------------------ helpers
    def _ms(self) -> int:
        return int((time.monotonic() - self.t0) * 1000) & 0xFFFFFFFF

    def _on_status(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == 'gimbal_manager':
                self.status = {kv.key: kv.value for kv in s.values}

    def ready(self) -> bool:
        """The stack reads the command topics (each has its ``min_command_subscribers``)."""
        need = self.v['min_command_subscribers']
        return all(p.get_subscription_count() >= need
                   for p in (self.pub_attitude, self.pub_rate, self.pub_roi))

    def _for_me(self, msg, device_field: str = 'gimbal_device_id') -> bool:
        ts = getattr(msg, 'target_system', 0)
        tc = getattr(msg, 'target_component', 0)
        dev = int(getattr(msg, device_field, 0) or 0)
        return (ts in (0, self.v['system_id']) and tc in (0, self.v['component_id']) and
                dev in (0, self.v['gimbal_device_id']))

    def _act(self, actions) -> None:
        stamp = self.get_clock().now().to_msg()
        for a in actions:
            if a.kind == 'attitude':
                m = QuaternionStamped()
                m.header.stamp, m.header.frame_id = stamp, a.frame
                m.quaternion.x, m.quaternion.y, m.quaternion.z, m.quaternion.w = \
                    (float(c) for c in a.value)
                self.pub_attitude.publish(m)
            elif a.kind == 'rate':
                m = Vector3Stamped()
                m.header.stamp, m.header.frame_id = stamp, a.frame
                m.vector.x, m.vector.y, m.vector.z = (float(c) for c in a.value)
                self.pub_rate.publish(m)
            elif a.kind == 'roi':
                m = PointStamped()
                m.header.stamp, m.header.frame_id = stamp, 'world'
                p = (math.nan,) * 3 if a.value is None else a.value
                m.point.x, m.point.y, m.point.z = (float(c) for c in p)
                self.pub_roi.publish(m)
            elif a.kind == 'pose':
                client = self.pose_clients[a.value]
                if client.service_is_ready():
                    client.call_async(Trigger.Request())
                else:
                    self.throttle.warn('pose', f'/gimbal/{a.value} is not available')

    # ------------------------------------------------------------------ incoming
    def _receive(self) -> None:
        for _ in range(100):
            try:
                msg = self.conn.recv_match(blocking=False)
            except Exception as exc:  # noqa: BLE001 - a malformed datagram
                self.throttle.warn('recv', f'unreadable MAVLink input: {exc}')
                continue
            if msg is None:
                return
            try:
                self._handle(msg)
            except (ValueError, TypeError) as exc:
                self.counts['rejected'] += 1
                self.throttle.warn('reject', f'rejected {msg.get_type()}: {exc}')

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind in ('GIMBAL_MANAGER_SET_ATTITUDE', 'GIMBAL_MANAGER_SET_PITCHYAW',
                    'GIMBAL_MANAGER_SET_MANUAL_CONTROL', 'COMMAND_LONG',
                    'COMMAND_INT') and not self.ready():
            self.throttle.warn('ready', f'{kind} from {sender} not taken: the stack has not '
                               'matched the command topics yet (HEARTBEAT: standby)')
            if kind.startswith('COMMAND'):
                self.conn.mav.command_ack_send(msg.command, mav.MAV_RESULT_TEMPORARILY_REJECTED,
                                               0, 0, sender[0], sender[1])
            return
        if kind == 'GIMBAL_MANAGER_SET_ATTITUDE':
            if self._for_me(msg) and self._allowed(sender, kind):
                self._act(self.protocol.set_attitude(
                    msg.flags, msg.q, (msg.angular_velocity_x, msg.angular_velocity_y,
                                       msg.angular_velocity_z)))
                self.counts['accepted'] += 1
        elif kind in ('GIMBAL_MANAGER_SET_PITCHYAW', 'GIMBAL_MANAGER_SET_MANUAL_CONTROL'):
            if self._for_me(msg) and self._allowed(sender, kind):
                handle = self.protocol.set_pitch_yaw if kind.endswith('PITCHYAW') else \
                    self.protocol.manual_control
                self._act(handle(msg.flags, msg.pitch, msg.yaw, msg.pitch_rate, msg.yaw_rate))
                self.counts['accepted'] += 1
        elif kind in ('COMMAND_LONG', 'COMMAND_INT'):
            if getattr(msg, 'target_system', 0) not in (0, self.v['system_id']) or \
                    getattr(msg, 'target_component', 0) not in (0, self.v['component_id']):
                return
            result = self._command(msg, sender, kind == 'COMMAND_INT')
            self.conn.mav.command_ack_send(msg.command, result, 0, 0, sender[0], sender[1])

    def _allowed(self, sender, kind: str) -> bool:
        if self.protocol.in_control(sender):
            return True
        self.counts['denied'] += 1
        self.throttle.warn('denied', f'{kind} from {sender[0]}/{sender[1]} ignored: the primary '
                           f'control is {self.protocol.primary}, the secondary '
                           f'{self.protocol.secondary}')
        return False

    def _command(self, msg, sender, is_int: bool) -> int:
        c = msg.command
        if c == mav.MAV_CMD_REQUEST_MESSAGE:
            if int(msg.param1) == mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION:
                self._information()
                return mav.MAV_RESULT_ACCEPTED
            return mav.MAV_RESULT_UNSUPPORTED
        known = (mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
                 mav.MAV_CMD_DO_SET_ROI_LOCATION, mav.MAV_CMD_DO_SET_ROI_NONE)
        if c not in known:
            return mav.MAV_RESULT_UNSUPPORTED
        if c == mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE:
            result = self.protocol.configure(sender, msg.param1, msg.param2, msg.param3,
                                             msg.param4)
            verdict = 'accepted' if result == mav.MAV_RESULT_ACCEPTED else 'denied'
            self.get_logger().info(f'DO_GIMBAL_MANAGER_CONFIGURE from {sender}: {verdict}'
                                   f'; primary control {self.protocol.primary}, secondary '
                                   f'{self.protocol.secondary}')
            if result != mav.MAV_RESULT_ACCEPTED:
                self.counts['denied'] += 1
            return result
        if not self.protocol.in_control(sender):
            self.counts['denied'] += 1
            self.get_logger().warning(f'command {c} from {sender} denied: the primary control '
                                      f'is {self.protocol.primary}')
            return mav.MAV_RESULT_DENIED
        try:
            if c == mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:
                r = math.radians
                actions = self.protocol.set_pitch_yaw(int(msg.param5), r(msg.param1),
                                                      r(msg.param2), r(msg.param3),
                                                      r(msg.param4))
            elif c == mav.MAV_CMD_DO_SET_ROI_LOCATION:
                if is_int:
                    lat, lon, alt = msg.x * 1e-7, msg.y * 1e-7, msg.z
                else:
                    lat, lon, alt = msg.param5, msg.param6, msg.param7
                actions = self.protocol.roi_location(lat, lon, alt)
            else:
                actions = self.protocol.roi_none()
        except ValueError as exc:
            self.counts['rejected'] += 1
            self.get_logger().warning(f'command {c} rejected: {exc}')
            return mav.MAV_RESULT_DENIED
        self._act(actions)
        self.counts['accepted'] += 1
        return mav.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ outgoing
    def _heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(mav.MAV_TYPE_GIMBAL, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                     mav.MAV_STATE_ACTIVE if self.ready()
                                     else mav.MAV_STATE_STANDBY)

    def _information(self) -> None:
        (az_lo, az_hi), (el_lo, el_hi) = self.limits
        # pitch = pi/2 - elevation joint (polar angle from the base's z axis, up); yaw from the
        # nose, clockwise = -azimuth: the limits in the vehicle frame.
        self.conn.mav.gimbal_manager_information_send(
            self._ms(), CAP_FLAGS, self.v['gimbal_device_id'], math.nan, math.nan,
            math.pi / 2 - el_hi, math.pi / 2 - el_lo, -az_hi, -az_lo)

    def _manager_status(self) -> None:
        primary = self.protocol.primary or (0, 0)
        secondary = self.protocol.secondary or (0, 0)
        self.conn.mav.gimbal_manager_status_send(self._ms(), manager_flags(self.status),
                                                 self.v['gimbal_device_id'], primary[0],
                                                 primary[1], secondary[0], secondary[1])

    def _attitude_status(self) -> None:
        if self.raw_state is None or self.raw_imu is None:
            return
        try:
            q = decode_joint_state(self.raw_state).position
            o = decode_imu(self.raw_imu).orientation
            r_wb = quaternion_matrix(o.x, o.y, o.z, o.w)
            r_wc = self.frames.world_poses(q, r_wb)['camera_link'][1]
        except (CdrError, IndexError, ValueError) as exc:
            self.throttle.warn('attitude', f'no attitude status: {exc}')
            return
        qn, delta_yaw = device_attitude(r_wb, r_wc)
        flags = manager_flags(self.status) & (mav.GIMBAL_DEVICE_FLAGS_YAW_LOCK |
                                              mav.GIMBAL_DEVICE_FLAGS_PITCH_LOCK)
        flags |= mav.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
        self.conn.mav.gimbal_device_attitude_status_send(
            0, 0, self._ms(), flags, [float(x) for x in qn], math.nan, math.nan, math.nan, 0,
            float(delta_yaw), math.nan, self.v['gimbal_device_id'])

    def destroy_node(self):
        """Log the MAVLink message counts, close the connection, then destroy the node."""
        self.get_logger().info(f'MAVLink: {self.counts}')
        try:
            self.conn.close()
        except Exception:  # noqa: BLE001
            pass
        return super().destroy_node()


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_mavlink mavlink_gimbal``."""
    from gimbal_ros.runtime import spin_node
    spin_node(MavlinkGimbal, args)


if __name__ == '__main__':
    main()
