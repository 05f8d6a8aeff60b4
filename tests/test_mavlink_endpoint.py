"""mavlink_gimbal over UDP on localhost with pymavlink as the ground station, in front of the
stabilizer on test_node_stabilizer's ideal inner loop (static base: world = base frame): it
takes primary control, points the gimbal with GIMBAL_MANAGER_SET_PITCHYAW and
DO_GIMBAL_MANAGER_PITCHYAW, sees GIMBAL_DEVICE_ATTITUDE_STATUS and GIMBAL_MANAGER_STATUS
report it, then with GIMBAL_MANAGER_SET_ATTITUDE and DO_SET_ROI_LOCATION (the vehicle's
pose at the world origin, published by the test); a second system's command is denied and its
setpoint ignored until the ground station makes it the secondary control, when its
GIMBAL_MANAGER_SET_MANUAL_CONTROL points the gimbal; a third system's stick is ignored."""
import math
import os
import socket
import time

import pytest
from geometry_msgs.msg import PoseStamped
from scipy.spatial.transform import Rotation

from dds import RELIABLE, NodeProcess, Probe
from test_node_stabilizer import FakeGimbal

pytestmark = [pytest.mark.dds, pytest.mark.slow]
os.environ['MAVLINK20'] = '1'  # the gimbal v2 messages are MAVLink 2 only
mavutil = pytest.importorskip('pymavlink.mavutil')
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from gimbal_mavlink.protocol import CAP_FLAGS, pitch_yaw_of_ned_quaternion  # noqa: E402

#: Yaw locked in the earth frame (the flags of the commands below).
EARTH_LOCKED = mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK | mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Station:
    """A pymavlink ground station (system ``sysid``) talking to the endpoint."""

    def __init__(self, port: int, sysid: int):
        self.conn = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=sysid,
                                               source_component=190, dialect='common')
        self.sysid = sysid

    def heartbeat(self):
        self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def wait(self, kind, predicate=lambda m: True, timeout=15.0):
        end = time.monotonic() + timeout
        last_hb = 0.0
        while time.monotonic() < end:
            if time.monotonic() - last_hb > 0.5:
                self.heartbeat()  # keeps the endpoint answering this station
                last_hb = time.monotonic()
            m = self.conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if m is not None and predicate(m):
                return m
        raise TimeoutError(f'no {kind} matching within {timeout} s')

    def command(self, cmd, *params):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 154, cmd, 0, *p)
        # the endpoint answers the last sender: an acknowledgement for another system may
        # arrive here too
        return self.wait('COMMAND_ACK', lambda m: m.command == cmd and
                         m.target_system == self.sysid).result


def pointing(station, pitch_deg, yaw_deg, tol_deg=0.2, timeout=60.0):
    """Wait for an attitude status at (pitch, yaw); return it. The fake gimbal's stamps are
    its loop count (1 ms each): on a loaded machine they run slower than the wall clock, and
    so does every slew, hence the long timeout."""
    def at(m):
        p, y = pitch_yaw_of_ned_quaternion(m.q)
        return abs(math.degrees(p) - pitch_deg) < tol_deg and \
            abs((math.degrees(y) - yaw_deg + 180) % 360 - 180) < tol_deg
    return station.wait('GIMBAL_DEVICE_ATTITUDE_STATUS', at, timeout)


def test_ground_station_takes_control_points_the_gimbal_and_others_are_denied():
    port = free_udp_port()
    probe = Probe('mavlink_probe')
    gimbal = FakeGimbal(probe)
    stab = NodeProcess('los_stabilizer', 'los_stabilizer_node', {})
    endpoint = NodeProcess('gimbal_mavlink', 'mavlink_gimbal',
                           {'url': f'udpin:127.0.0.1:{port}',
                            'home_lat_lon_alt': [47.0, 8.0, 500.0]})
    pose_pub = probe.node.create_publisher(PoseStamped, '/sim/base_pose', RELIABLE)

    def publish_pose():  # the vehicle at the world origin (the home position)
        msg = PoseStamped()
        msg.header.frame_id = 'world'
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(gimbal.t * 1e9),
                                                                1_000_000_000)
        msg.pose.orientation.w = 1.0
        pose_pub.publish(msg)
    probe.node.create_timer(0.05, publish_pose)
    try:
        probe.wait_for(lambda: len(gimbal.refs) > 50, timeout=30, what='references')
        gcs = Station(port, 255)
        # active once the stabilizer reads the command topics (before: standby, commands
        # temporarily rejected: a command published then would be lost)
        gcs.wait('HEARTBEAT', lambda m: m.type == mav.MAV_TYPE_GIMBAL and
                 m.system_status == mav.MAV_STATE_ACTIVE, timeout=60.0)
        assert gcs.command(mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, -2, -2, -1, -1) == \
            mav.MAV_RESULT_ACCEPTED
        info = gcs.wait('GIMBAL_MANAGER_INFORMATION')
        assert info.cap_flags == CAP_FLAGS
        assert info.pitch_max == pytest.approx(math.pi / 2) and info.pitch_min < -1.0
        # yaw 30 deg from north, pitch -20 deg, earth frame (world = base here)
        gcs.conn.mav.gimbal_manager_set_pitchyaw_send(
            1, 154, EARTH_LOCKED, 0, math.radians(-20), math.radians(30), math.nan, math.nan)
        pointing(gcs, -20.0, 30.0)
        status = gcs.wait('GIMBAL_MANAGER_STATUS', lambda m: m.flags &
                          mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK)
        assert (status.primary_control_sysid, status.primary_control_compid) == (255, 190)
        # the command form, in degrees
        assert gcs.command(mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -10.0, -15.0, math.nan,
                           math.nan, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME) == \
            mav.MAV_RESULT_ACCEPTED
        pointing(gcs, -10.0, -15.0)
        # an attitude quaternion (NED, FRD camera frame): yaw 60 deg, pitch -30 deg
        x, y, z, w = Rotation.from_euler('ZYX', [60, -30, 0], degrees=True).as_quat()
        gcs.conn.mav.gimbal_manager_set_attitude_send(
            1, 154, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, 0, [w, x, y, z],
            math.nan, math.nan, math.nan)
        pointing(gcs, -30.0, 60.0)
        # a region of interest 300 m north, 300 m east and 300 m below the vehicle: yaw 45 deg,
        # pitch -atan(300 / (300 sqrt 2)) = -35.26 deg (the local tangent plane about home)
        from gimbal_mavlink.protocol import geodetic_to_enu
        lat = 47.0 + 300.0 / geodetic_to_enu(48.0, 8.0, 500.0, (47.0, 8.0, 500.0))[1]
        lon = 8.0 + 300.0 / geodetic_to_enu(47.0, 9.0, 500.0, (47.0, 8.0, 500.0))[0]
        gcs.conn.mav.command_int_send(1, 154, mav.MAV_FRAME_GLOBAL,
                                      mav.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, 0,
                                      int(round(lat * 1e7)), int(round(lon * 1e7)), 200.0)
        ack = gcs.wait('COMMAND_ACK', lambda m: m.command == mav.MAV_CMD_DO_SET_ROI_LOCATION)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
        roi_pitch = -math.degrees(math.atan(1 / math.sqrt(2)))
        pointing(gcs, roi_pitch, 45.0, tol_deg=0.3)
        assert gcs.command(mav.MAV_CMD_DO_SET_ROI_NONE) == mav.MAV_RESULT_ACCEPTED  # holds
        assert gcs.command(mav.MAV_CMD_DO_SET_SERVO, 1, 1500) == mav.MAV_RESULT_UNSUPPORTED
        # a second system: denied, and its setpoint ignored
        other = Station(port, 42)
        other.heartbeat()
        assert other.command(mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, -2, -2, -1, -1) == \
            mav.MAV_RESULT_DENIED
        assert other.command(mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -40.0, 80.0, math.nan,
                             math.nan, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME) == \
            mav.MAV_RESULT_DENIED
        other.conn.mav.gimbal_manager_set_pitchyaw_send(
            1, 154, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, 0, math.radians(-40),
            math.radians(80), math.nan, math.nan)
        time.sleep(1.0)
        pointing(other, roi_pitch, 45.0, tol_deg=0.3, timeout=5.0)  # still where it was
        # the ground station makes it the secondary control: its stick now points the gimbal
        # (pitch -0.25 -> -22.5 deg, yaw 0.5 -> 90 deg east of north), a third one's does not
        assert gcs.command(mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, -1, -1, 42, 190) == \
            mav.MAV_RESULT_ACCEPTED
        status = gcs.wait('GIMBAL_MANAGER_STATUS', lambda m: m.secondary_control_sysid == 42)
        assert (status.primary_control_sysid, status.secondary_control_compid) == (255, 190)
        other.conn.mav.gimbal_manager_set_manual_control_send(
            1, 154, EARTH_LOCKED, 0, -0.25, 0.5, math.nan, math.nan)
        pointing(other, -22.5, 90.0)
        third = Station(port, 9)
        third.heartbeat()
        third.conn.mav.gimbal_manager_set_manual_control_send(
            1, 154, mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, 0, 0.0, -0.5, math.nan, math.nan)
        time.sleep(1.0)
        pointing(third, -22.5, 90.0, timeout=5.0)  # still where the secondary put it
        assert endpoint.alive() and stab.alive()
    finally:
        gimbal.stop()
        rc_e = endpoint.stop()
        rc_s = stab.stop()
        probe.close()
    out = endpoint.output()
    assert rc_e == 0 and rc_s == 0, out
    assert "'accepted': 6" in out and "'denied': 4" in out, out[-3000:]
    assert 'ignored: the primary control is (255, 190), the secondary None' in out
