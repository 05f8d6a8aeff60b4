"""The MAVLink endpoint's ROS-free core: NED/FRD <-> ENU/FLU, the yaw frame of each flag set
(PX4 #26572, #26569: the earth-frame flag honoured), rates, primary control, ROI locations on
WGS-84, and the status it reports."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip('pymavlink')
from gimbal_mavlink.protocol import (  # noqa: E402 (after the importorskip)
    CAP_FLAGS, F, GimbalManagerProtocol, device_attitude, geodetic_to_enu, manager_flags,
    ned_quaternion_of_ros, pitch_yaw_of_ned_quaternion, ros_quaternion_of_ned, yaw_frame)


def los_of(xyzw):
    return Rotation.from_quat(xyzw).as_matrix()[:, 0]


def wxyz(rot):
    x, y, z, w = rot.as_quat()
    return [w, x, y, z]


def test_ned_frd_to_enu_flu():
    north_level = ros_quaternion_of_ned([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(los_of(north_level), [0, 1, 0], atol=1e-12)  # ENU north
    r = Rotation.from_quat(north_level).as_matrix()
    np.testing.assert_allclose(r[:, 2], [0, 0, 1], atol=1e-12)  # FLU z up (FRD z down)
    # pitch -90 deg (aerospace: positive nose up) turns FRD x onto NED +z: straight down
    down = ros_quaternion_of_ned(wxyz(Rotation.from_euler('y', -90, degrees=True)))
    np.testing.assert_allclose(los_of(down), [0, 0, -1], atol=1e-12)
    pitch_down = Rotation.from_euler('ZYX', [0.3, -1.2, 0.0])  # yaw 0.3, pitch -1.2 (NED)
    p, y = pitch_yaw_of_ned_quaternion(wxyz(pitch_down))
    assert (p, y) == pytest.approx((-1.2, 0.3), abs=1e-12)
    los = los_of(ros_quaternion_of_ned(wxyz(pitch_down)))
    assert los[2] == pytest.approx(-math.sin(1.2), abs=1e-12)  # down in ENU
    for _ in range(20):
        q = Rotation.random(random_state=_)
        ros = Rotation.from_quat(ros_quaternion_of_ned(wxyz(q))).as_matrix()
        back = ned_quaternion_of_ros(ros)
        assert abs(abs(np.dot(back, wxyz(q))) - 1.0) < 1e-12


def test_yaw_frame_of_the_flags_and_px4_26572():
    assert yaw_frame(F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME) == 'world'
    assert yaw_frame(F.GIMBAL_MANAGER_FLAGS_YAW_LOCK) == 'world'
    assert yaw_frame(F.GIMBAL_MANAGER_FLAGS_YAW_LOCK |
                     F.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME) == 'base_link'
    assert yaw_frame(0) == 'base_link'
    p = GimbalManagerProtocol()
    (a,) = p.set_pitch_yaw(F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, math.radians(-20),
                           math.radians(45), math.nan, math.nan)
    assert (a.kind, a.frame) == ('attitude', 'world')
    los = los_of(a.value)  # ENU: 45 deg from north clockwise = north-east
    assert math.degrees(math.atan2(los[1], los[0])) == pytest.approx(45.0, abs=1e-9)
    assert math.degrees(math.asin(los[2])) == pytest.approx(-20.0, abs=1e-9)
    (a,) = p.set_pitch_yaw(F.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME, 0.0,
                           math.radians(30), math.nan, math.nan)
    los = los_of(a.value)  # 30 deg right of the nose: -30 deg in FLU
    assert a.frame == 'base_link'
    assert math.degrees(math.atan2(los[1], los[0])) == pytest.approx(-30.0, abs=1e-9)
    (a,) = p.set_attitude(F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME,
                          wxyz(Rotation.from_euler('ZYX', [math.radians(45), 0, 0])),
                          (math.nan,) * 3)
    los = los_of(a.value)
    assert math.degrees(math.atan2(los[1], los[0])) == pytest.approx(45.0, abs=1e-9)


def test_rates_nan_and_poses():
    p = GimbalManagerProtocol()
    (a,) = p.set_attitude(0, [math.nan] * 4, (0.0, 0.1, 0.2))  # FRD: nose up, yaw right
    assert a.kind == 'rate' and a.value == (0.0, -0.1, -0.2)  # FLU: y<0 up, z<0 right
    (a,) = p.set_pitch_yaw(0, math.nan, math.nan, 0.1, 0.2)
    assert a.kind == 'rate' and a.value[1:] == (-0.1, -0.2)
    with pytest.raises(ValueError, match='both be set'):
        p.set_pitch_yaw(0, 0.1, math.nan, 0.0, 0.0)
    (a,) = p.set_pitch_yaw(F.GIMBAL_MANAGER_FLAGS_RETRACT, 0.0, 0.0, 0.0, 0.0)
    assert (a.kind, a.value) == ('pose', 'retract')
    (a,) = p.set_attitude(F.GIMBAL_MANAGER_FLAGS_NEUTRAL, [1, 0, 0, 0], (0, 0, 0))
    assert (a.kind, a.value) == ('pose', 'neutral')


def test_primary_control():
    p = GimbalManagerProtocol()
    a, b = (255, 190), (42, 1)
    assert p.in_control(a) and p.in_control(b)  # nobody configured yet
    assert p.configure(a, -2, -2) == F.MAV_RESULT_ACCEPTED and p.primary == a
    assert not p.in_control(b)
    assert p.configure(b, -2, -2) == F.MAV_RESULT_DENIED and p.primary == a
    assert p.configure(a, -1, -1) == F.MAV_RESULT_ACCEPTED and p.primary == a
    assert p.configure(a, -3, -3) == F.MAV_RESULT_ACCEPTED and p.primary is None
    assert p.configure(b, 7, 9) == F.MAV_RESULT_ACCEPTED and p.primary == (7, 9)


def test_secondary_control():
    """The secondary (params 3, 4) may command beside the primary; a third system may not;
    an invalid field changes neither."""
    p = GimbalManagerProtocol()
    gcs, pilot, other = (255, 190), (42, 1), (7, 7)
    assert p.configure(gcs, -2, -2, 42, 1) == F.MAV_RESULT_ACCEPTED
    assert (p.primary, p.secondary) == (gcs, pilot)
    assert p.in_control(gcs) and p.in_control(pilot) and not p.in_control(other)
    assert p.configure(other, -2, -2, -2, -2) == F.MAV_RESULT_DENIED
    assert p.configure(pilot, -1, -1, -3, -3) == F.MAV_RESULT_ACCEPTED  # the pilot lets go
    assert (p.primary, p.secondary) == (gcs, None) and not p.in_control(pilot)
    assert p.configure(gcs, -1, -1, -5, 0) == F.MAV_RESULT_DENIED
    assert (p.primary, p.secondary) == (gcs, None)


def test_manual_control_scales_the_stick():
    p = GimbalManagerProtocol(manual_max_rate_rad_s=0.4)
    (a,) = p.manual_control(0, math.nan, math.nan, 0.5, -1.0)  # half up, full left
    assert a.kind == 'rate' and a.value[1:] == pytest.approx((-0.2, 0.4))
    (a,) = p.manual_control(F.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME, -0.5, 0.25, math.nan,
                            math.nan)  # pitch -45 deg, yaw 45 deg (east of north)
    assert (a.kind, a.frame) == ('attitude', 'world')
    los = los_of(a.value)
    assert math.degrees(math.asin(los[2])) == pytest.approx(-45.0, abs=1e-9)
    assert math.degrees(math.atan2(los[0], los[1])) == pytest.approx(45.0, abs=1e-9)  # ENU
    with pytest.raises(ValueError, match='-1..1'):
        p.manual_control(0, math.nan, math.nan, 1.5, 0.0)
    with pytest.raises(ValueError, match='both be set'):
        p.manual_control(0, 0.2, math.nan, math.nan, math.nan)


def test_roi_location_on_the_local_tangent_plane():
    north = geodetic_to_enu(0.001, 0.0, 0.0, (0.0, 0.0, 0.0))
    assert north[1] == pytest.approx(6378137.0 * (1 - 6.69437999014e-3) * math.radians(1e-3),
                                     rel=1e-9)  # 110.574 m
    east = geodetic_to_enu(45.0, 8.001, 510.0, (45.0, 8.0, 500.0))
    n45 = 6378137.0 / math.sqrt(1 - 6.69437999014e-3 * 0.5)
    assert east[0] == pytest.approx(math.radians(1e-3) * (n45 + 500.0) * math.sqrt(0.5),
                                    rel=1e-9)  # 78.85 m
    assert east[1] == pytest.approx(0.0, abs=1e-9) and east[2] == pytest.approx(10.0)
    (a,) = GimbalManagerProtocol((45.0, 8.0, 500.0)).roi_location(45.0, 8.001, 510.0)
    np.testing.assert_allclose(a.value, east)
    with pytest.raises(ValueError, match='finite'):
        GimbalManagerProtocol().roi_location(math.nan, 0.0, 0.0)


def test_status_flags_and_device_attitude():
    assert CAP_FLAGS & F.GIMBAL_MANAGER_CAP_FLAGS_HAS_ROLL_AXIS == 0
    lock = manager_flags({'mode': 'attitude', 'frame': 'world', 'yaw': 'lock', 'pitch': 'lock'})
    assert lock & F.GIMBAL_MANAGER_FLAGS_YAW_LOCK and lock & F.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    follow = manager_flags({'mode': 'retract', 'frame': 'body', 'yaw': 'follow',
                            'pitch': 'follow'})
    assert not follow & F.GIMBAL_MANAGER_FLAGS_YAW_LOCK
    assert follow & F.GIMBAL_MANAGER_FLAGS_RETRACT
    r_wb = Rotation.from_euler('z', 1.0).as_matrix()  # heading 1 rad (ENU)
    cam = Rotation.from_euler('ZY', [1.3, 0.4]).as_matrix()  # LOS az 1.3, 0.4 rad below
    q, delta_yaw = device_attitude(r_wb, cam)
    pitch, yaw = pitch_yaw_of_ned_quaternion(q)
    assert pitch == pytest.approx(-0.4, abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2 - 1.3, abs=1e-12)
    assert delta_yaw == pytest.approx(-0.3, abs=1e-12)  # 0.3 rad left of the heading
