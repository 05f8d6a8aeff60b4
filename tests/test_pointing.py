"""The gimbal manager's pointing core (no DDS): frames and conversions, lock and follow under a
yawing base, the PX4 #26572 and ArduPilot #33279 cases, NaN semantics, rates and their
timeout, command loss, neutral and retract, the zenith and nadir, and ROI geometry against
closed forms for straight-and-level flight and an orbit."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gimbal_model.kinematics import inverse_kinematics, los_vector
from gimbal_model.vec3 import angle_between
from los_stabilizer.outer_loop import OuterLoop, TargetError
from los_stabilizer.pointing import (PointingConfig, PointingError, PointingManager,
                                     attitude_target_direction, los_attitude_xyzw,
                                     az_polar_to_ned_yaw_pitch, heading_rad, heading_rate_rad_s,
                                     ned_yaw_pitch_to_az_polar, sqrt_controller)
from los_stabilizer.stabilization import StabilizerConfig

LIMITS = ((-2 * math.pi, 2 * math.pi), (0.0, 2.9))
DT = 1e-3


def rz(a):
    return Rotation.from_euler('z', a).as_matrix()


def los_quaternion(az, polar, roll=0.0):
    """xyzw of a LOS frame along ``(az, polar)``, y horizontal left, rolled by ``roll``."""
    return los_attitude_xyzw(az, polar, roll)


def run(manager, seconds, rotation=lambda t: np.eye(3), omega=lambda t: np.zeros(3),
        t0=0.0, position=None, each=None):
    t = t0
    for _ in range(int(round(seconds / DT))):
        t += DT
        if position is not None:
            manager.update_position(t, position(t))
        out = manager.step(t, DT, rotation(t), omega(t))
        if each is not None:
            each(t, out)
    return t


def manager(**cfg):
    m = PointingManager(PointingConfig(**cfg), LIMITS)
    m.initialize(los_vector((0.3, 1.3)), np.eye(3))
    return m


def world_az_polar(m):
    return inverse_kinematics(m.target_world(), 0.0)


def test_mavlink_angle_conversions_are_explicit_and_invert():
    assert ned_yaw_pitch_to_az_polar(0.0, 0.0) == pytest.approx((math.pi / 2, math.pi / 2))
    assert ned_yaw_pitch_to_az_polar(math.pi / 2, -math.pi / 2) == pytest.approx((0.0, math.pi))
    for yaw, pitch in [(0.3, -0.4), (-2.0, 0.2), (3.0, -1.5)]:
        assert az_polar_to_ned_yaw_pitch(*ned_yaw_pitch_to_az_polar(yaw, pitch)) == \
            pytest.approx((yaw, pitch))


def test_heading_and_its_rate_from_the_attitude_and_body_rates(rng):
    for _ in range(20):
        yaw, pitch, roll = rng.uniform(-1.2, 1.2, 3)
        r = Rotation.from_euler('ZYX', [yaw, pitch, roll]).as_matrix()
        assert heading_rad(r) == pytest.approx(yaw, abs=1e-12)
        w = rng.normal(size=3)
        r2 = r @ Rotation.from_rotvec(w * 1e-6).as_matrix()
        assert heading_rate_rad_s(r, w) == pytest.approx(
            (heading_rad(r2) - heading_rad(r)) / 1e-6, rel=1e-4, abs=1e-6)


def test_sqrt_controller_is_continuous_and_time_optimal_far_away():
    k, a = 6.0, 4.0
    edge = a / k ** 2
    assert sqrt_controller(edge, k, a) == pytest.approx(k * edge)
    assert sqrt_controller(edge * 1.0001, k, a) == pytest.approx(k * edge, rel=1e-3)
    assert sqrt_controller(-2.0, k, a) == pytest.approx(-math.sqrt(2 * a * (2.0 - edge / 2)))


def test_px4_26572_earth_frame_yaw_is_not_taken_vehicle_relative():
    """MAVLink yaw 45 deg in the earth frame at a vehicle heading of 90 deg (east) points at
    45 deg (north-east) in the world, not 135 deg."""
    heading_enu = ned_yaw_pitch_to_az_polar(math.radians(90), 0.0)[0]  # east: ENU 0
    m = manager()
    az, polar = ned_yaw_pitch_to_az_polar(math.radians(45), math.radians(-20))
    m.attitude_target(0.0, los_quaternion(az, polar), 'world')
    run(m, 3.0, rotation=lambda t: rz(heading_enu))
    got_az, got_polar = world_az_polar(m)
    yaw_ned, pitch = az_polar_to_ned_yaw_pitch(got_az, got_polar)
    assert math.degrees(yaw_ned) == pytest.approx(45.0, abs=1e-3)  # not 135
    assert math.degrees(pitch) == pytest.approx(-20.0, abs=1e-3)


def test_vehicle_frame_yaw_is_relative_to_the_heading():
    m = manager()
    m.attitude_target(0.0, los_quaternion(0.5, 1.4), 'base_link')
    run(m, 3.0, rotation=lambda t: rz(1.0))
    assert world_az_polar(m) == pytest.approx((1.5, 1.4), abs=1e-6)
    assert m.status()['yaw'] == 'follow' and m.status()['pitch'] == 'lock'


@pytest.mark.parametrize('heading', [-2.8, -1.0, 0.0, 0.7, 2.0, 3.1])
def test_ardupilot_33279_engaging_lock_holds_the_heading_of_that_instant(heading):
    """Following the vehicle at any heading, then locking yaw: the LOS stays where it points
    at that instant and holds its world direction while the vehicle turns on."""
    m = manager(yaw_mode='follow')
    yaw_rate = 0.4
    rot = lambda t: rz(heading + yaw_rate * t)  # noqa: E731
    om = lambda t: np.array([0.0, 0.0, yaw_rate])  # noqa: E731
    t = run(m, 1.0, rotation=rot, omega=om)
    before = m.target_world()
    m.set_axis_modes('lock', 'lock')
    assert angle_between(m.target_world(), before) < 1e-12  # no jump at engagement
    run(m, 2.0, rotation=rot, omega=om, t0=t)
    assert angle_between(m.target_world(), before) < 1e-9  # and no swing afterwards
    assert m.status()['yaw'] == 'lock'


def test_lock_holds_the_world_and_follow_the_joints_through_the_outer_loop():
    """The whole outer loop under a base yawing at 0.5 rad/s: earth lock keeps the world LOS
    (the joint azimuth counter-rotates), follow/follow keeps the joint angles."""
    yaw_rate = 0.5
    for modes, expect in ((('lock', 'lock'), 'world'), (('follow', 'follow'), 'joints')):
        loop = OuterLoop(StabilizerConfig(), joint_limits_rad=LIMITS)
        loop.initialize(0.0, [0.3, 1.3], np.eye(3))
        loop.manage(0.0, 'set_axis_modes', *modes)
        t, refs, worlds = 0.0, [], []
        for _ in range(2000):
            t += DT
            r = rz(yaw_rate * t)
            q, _, _ = loop.step(t, r, np.array([0, 0, yaw_rate]))
            refs.append(q.copy())
            worlds.append(r @ los_vector(q))
        if expect == 'world':
            assert max(angle_between(w, los_vector((0.3, 1.3))) for w in worlds) < 1e-9
            assert refs[-1][0] == pytest.approx(0.3 - yaw_rate * t, abs=1e-6)
        else:
            np.testing.assert_allclose(refs[-1], [0.3, 1.3], atol=1e-9)


def test_nan_and_malformed_commands():
    m = manager()
    m.rate_command(0.0, [math.nan, math.nan, 0.2])  # NaN: not set
    np.testing.assert_array_equal(m.rate_cmd, [0.2, 0.0])
    for bad, match in (([0, 0, math.inf], 'infinite'), ([0, 5.0, 0], 'max_rate')):
        with pytest.raises(PointingError, match=match):
            m.rate_command(0.0, bad)
    with pytest.raises(PointingError, match="frame_id 'map'"):
        m.rate_command(0.0, [0, 0, 0.1], 'map')
    assert attitude_target_direction([math.nan] * 4) == (None, 0.0)
    for q, match in (([math.nan, 0, 0, 1], 'partly NaN'), ([0, 0, 0, 2.0], 'norm 2'),
                     ([0, 0, math.inf, 1], 'partly NaN or infinite')):
        with pytest.raises(PointingError, match=match):
            m.attitude_target(0.0, q)
    m.attitude_target(0.0, [math.nan] * 4)  # all NaN: rate mode
    assert m.mode == 'rate'
    roll = m.attitude_target(0.0, los_quaternion(0.2, 1.2, roll=0.3))
    assert roll == pytest.approx(0.3, abs=1e-9) and m.roll_not_achieved_rad == pytest.approx(0.3)
    with pytest.raises(PointingError, match='finite'):
        m.roi(0.0, [0, math.nan, 0])
    with pytest.raises(PointingError, match='yaw lock with pitch follow'):
        m.set_axis_modes('lock', 'follow')
    with pytest.raises(PointingError, match='outside the joint limits'):
        PointingManager(PointingConfig(retract_joint_rad=(0.0, -0.2)), LIMITS)


def test_rate_commands_integrate_and_a_stale_one_decays():
    m = manager()
    m.rate_command(0.0, [math.nan, 0.0, 0.2], 'world')
    run(m, 0.4)  # fresh: 0.2 rad/s after a 0.05 s ramp at 4 rad/s^2
    az = world_az_polar(m)[0]
    assert az == pytest.approx(0.3 + 0.2 * 0.4 - 0.2 ** 2 / (2 * 4.0), abs=1e-3)
    run(m, 1.0, t0=0.4)  # stale after 0.5 s: decelerates to rest
    stopped = world_az_polar(m)[0]
    # the ramp down after the timeout gains what the ramp up lost
    assert stopped == pytest.approx(0.3 + 0.2 * 0.5, abs=1e-3)
    run(m, 0.5, t0=1.4)
    assert world_az_polar(m)[0] == pytest.approx(stopped, abs=1e-9)


def test_command_loss_goes_to_the_configured_pose():
    m = manager(command_loss_timeout_s=0.5, command_loss_action='retract')
    m.rate_command(0.0, [0, 0, 0.1], 'world')
    run(m, 0.4)
    assert m.mode == 'rate'
    run(m, 4.0, t0=0.4, rotation=lambda t: rz(0.7))
    assert m.mode == 'retract' and m.status()['frame'] == 'body'
    want = rz(0.7) @ los_vector(PointingConfig().retract_joint_rad)
    assert angle_between(m.target_world(), want) < 1e-6
    m.pose(5.0, 'neutral')
    run(m, 4.0, t0=5.0, rotation=lambda t: rz(0.7))
    assert angle_between(m.target_world(), rz(0.7) @ los_vector((0.0, math.pi / 2))) < 1e-6


@pytest.mark.parametrize('tilt_rate', [0.8, -0.8])
def test_nadir_and_zenith_give_finite_rate_limited_references(tilt_rate):
    """A tilt rate held into the nadir (beyond the elevation limit) or through the zenith
    (the azimuth singularity): the joint references stay finite, within the rate limit and the
    joint limits (ArduPilot #22510, PX4 #19933)."""
    cfg = StabilizerConfig()
    loop = OuterLoop(cfg, joint_limits_rad=LIMITS)
    loop.initialize(0.0, [0.3, 1.3], np.eye(3))
    loop.manage(0.0, 'rate_command', [0.0, tilt_rate, 0.05], 'world')
    t = 0.0
    for k in range(5000):
        t += DT
        if k % 100 == 0:
            loop.manage(t, 'rate_command', [0.0, tilt_rate, 0.05], 'world')
        q, qd, qdd = loop.step(t, rz(0.01 * math.sin(3 * t)),
                               np.array([0, 0, 0.03 * math.cos(3 * t)]))
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
        assert np.all(np.abs(qd) <= cfg.max_rate_rad_s + 1e-9)
        assert 0.0 <= q[1] <= 2.9
    up = loop.manage(t, 'attitude_target', los_quaternion(0.0, 0.0), 'world')  # zenith
    assert up == 0.0


def test_roi_tracks_a_point_from_straight_and_level_flight():
    """Straight and level at 30 m/s, 200 m above the ROI: the LOS points at it within 0.02 mrad
    once converged (closed form: direction (roi - p(t)) / |roi - p(t)|)."""
    v, h, roi = 30.0, 200.0, np.array([400.0, 50.0, 0.0])
    pos = lambda t: np.array([v * t, 0.0, h])  # noqa: E731
    m = manager()
    m.update_position(0.0, pos(0.0))
    m.roi(0.0, roi)
    errors = []
    run(m, 20.0, position=pos, each=lambda t, out: errors.append(
        angle_between(out[0], (roi - pos(t)) / np.linalg.norm(roi - pos(t)))))
    assert max(errors[5000:]) < 2e-5  # measured 7e-6 rad (straight), 1.3e-6 rad (orbit)
    assert m.status()['mode'] == 'roi'


def test_roi_at_the_centre_of_an_orbit():
    r_m, h, omega = 300.0, 150.0, 25.0 / 300.0
    pos = lambda t: np.array([r_m * math.cos(omega * t), r_m * math.sin(omega * t), h])  # noqa
    m = manager()
    m.update_position(0.0, pos(0.0))
    m.roi(0.0, np.zeros(3))
    errors = []
    run(m, 30.0, position=pos, each=lambda t, out: errors.append(
        angle_between(out[0], -pos(t) / np.linalg.norm(pos(t)))))
    assert max(errors[5000:]) < 2e-5  # measured 7e-6 rad (straight), 1.3e-6 rad (orbit)
    m.roi(30.0, None)
    assert m.mode == 'hold'


def test_outer_loop_rejects_manager_commands_before_initialization():
    loop = OuterLoop(StabilizerConfig(), joint_limits_rad=LIMITS)
    with pytest.raises(TargetError, match='no joint state'):
        loop.manage(0.0, 'rate_command', [0, 0, 0.1])
    loop.initialize(0.0, [0.3, 1.3], np.eye(3))
    with pytest.raises(TargetError, match='partly NaN'):
        loop.manage(0.0, 'attitude_target', [math.nan, 0, 0, 1])
