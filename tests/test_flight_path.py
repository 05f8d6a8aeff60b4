"""The vehicle's flight path (no DDS): straight-and-level and orbit (either way round) against
their closed forms, the orbit's centripetal acceleration in the base state (what the dynamics
and the accelerometer see), the reversed orbit of a figure-eight, the heave, the pose cadence,
and invalid settings."""
import math

import numpy as np
import pytest

from gimbal_model.params import load_params
from gimbal_sim.base_motion import BaseMotionConfig, make_base_motion
from gimbal_sim.flight_path import FlightPathConfig, FlightPathError, flight_path_kernel
from gimbal_sim.simulator import Simulator, SimulatorConfig


def test_straight_and_level():
    cfg = FlightPathConfig(profile='straight', speed_m_s=30.0, altitude_m=200.0,
                           heading_rad=math.radians(30))
    p, v, a = flight_path_kernel(10.0, cfg.as_array())
    np.testing.assert_allclose(p, [300 * math.cos(math.radians(30)),
                                   300 * math.sin(math.radians(30)), 200.0], atol=1e-9)
    np.testing.assert_allclose(v, [30 * math.cos(math.radians(30)),
                                   30 * math.sin(math.radians(30)), 0.0], atol=1e-12)
    assert a == (0.0, 0.0, 0.0) and not cfg.accelerates


@pytest.mark.parametrize('direction', ['ccw', 'cw'])
def test_orbit_radius_speed_and_centripetal_acceleration(direction):
    cfg = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0,
                           center_m=(50.0, -20.0), altitude_m=120.0, heading_rad=0.4,
                           direction=direction)
    sign = 1.0 if direction == 'ccw' else -1.0
    assert cfg.turn_rate_rad_s == pytest.approx(sign * 25.0 / 300.0, rel=1e-15)
    for t in np.linspace(0.0, 80.0, 17):
        p, v, a = (np.array(x) for x in flight_path_kernel(t, cfg.as_array()))
        r = p[:2] - [50.0, -20.0]
        assert np.linalg.norm(r) == pytest.approx(300.0, rel=1e-12)
        assert p[2] == 120.0 and np.linalg.norm(v) == pytest.approx(25.0, rel=1e-12)
        assert float(r @ v[:2]) == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(a[:2], -(25.0 ** 2 / 300.0) * r / 300.0, atol=1e-12)
        # counter-clockwise: the angular momentum points up; clockwise: down
        assert sign * (r[0] * v[1] - r[1] * v[0]) == pytest.approx(300.0 * 25.0, rel=1e-12)
        angle = 0.4 + sign * 25.0 / 300.0 * t
        np.testing.assert_allclose(r, 300.0 * np.array([math.cos(angle), math.sin(angle)]),
                                   atol=1e-9)
    p0, _, _ = flight_path_kernel(0.0, cfg.as_array())
    np.testing.assert_allclose(p0[:2], [50 + 300 * math.cos(0.4), -20 + 300 * math.sin(0.4)])


def test_the_reversed_orbit_makes_a_figure_eight():
    """reversed_orbit_at(t): the same position and velocity at t, the other turn, the centre
    2 R away through that point."""
    cfg = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0,
                           center_m=(10.0, 5.0), heading_rad=0.7, attitude='coordinated')
    for t in (-150.8, 0.0, 42.0):
        rev = cfg.reversed_orbit_at(t)
        assert rev.direction == 'cw' and rev.turn_rate_rad_s == -cfg.turn_rate_rad_s
        p, v, _ = flight_path_kernel(t, cfg.as_array())
        q, u, _ = flight_path_kernel(t, rev.as_array())
        np.testing.assert_allclose(q, p, atol=1e-9)
        np.testing.assert_allclose(u, v, atol=1e-12)
        assert math.dist(rev.center_m, cfg.center_m) == pytest.approx(600.0, rel=1e-12)
        assert rev.reversed_orbit_at(t).direction == 'ccw'
    with pytest.raises(FlightPathError, match='orbit'):
        FlightPathConfig(profile='straight').reversed_orbit_at(0.0)


def test_the_heave_climbs_and_descends_and_the_accelerometer_sees_it():
    """z += A sin(2 pi t / T): position, climb rate and vertical acceleration in closed form;
    the acceleration enters the base state, so the specific force along the (level) body z
    axis is g - A (2 pi / T)^2 sin(2 pi t / T)."""
    g, amp, period = 9.80665, 10.0, 12.0
    path = FlightPathConfig(profile='straight', speed_m_s=25.0, altitude_m=150.0,
                            heave_amplitude_m=amp, heave_period_s=period)
    assert path.accelerates
    om = 2 * math.pi / period
    sim = Simulator(SimulatorConfig(flight_path=path), load_params())
    for t in (0.0, 1.3, 4.0, 9.5):
        p, v, a = flight_path_kernel(t, path.as_array())
        assert p[2] == pytest.approx(150.0 + amp * math.sin(om * t), abs=1e-12)
        assert v[2] == pytest.approx(amp * om * math.cos(om * t), abs=1e-12)
        assert a[2] == pytest.approx(-amp * om ** 2 * math.sin(om * t), abs=1e-12)
        f = sim.base_truth(int(round(t * 1000)), sim.base_state(t)).specific_force_m_s2
        np.testing.assert_allclose(f, [0.0, 0.0, g - amp * om ** 2 * math.sin(om * t)],
                                   atol=1e-9)


def test_orbit_acceleration_reaches_the_base_state_and_the_accelerometer():
    path = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0)
    motion = make_base_motion(BaseMotionConfig(), 9.80665, path)
    assert motion is not None  # an orbit accelerates the base: not a static one
    assert make_base_motion(BaseMotionConfig(), 9.80665,
                            FlightPathConfig(profile='straight')) is None
    base = motion(3.0)
    _, _, a = flight_path_kernel(3.0, path.as_array())
    np.testing.assert_allclose(base.linear_acceleration_world_m_s2, a, atol=1e-12)
    sim = Simulator(SimulatorConfig(flight_path=path), load_params())
    sample = sim.base_truth(3000, sim.base_state(3.0))
    np.testing.assert_allclose(sample.specific_force_m_s2,
                               np.array(a) + [0.0, 0.0, 9.80665], atol=1e-9)


def test_pose_cadence_and_position():
    sim = Simulator(SimulatorConfig(flight_path=FlightPathConfig(profile='straight',
                                                                 pose_rate_hz=100.0)),
                    load_params())
    assert [k for k in range(25) if sim.pose_due(k)] == [0, 10, 20]
    p, v = sim.base_position(2.0)
    np.testing.assert_allclose(p, [50.0, 0.0, 150.0])
    assert not Simulator(SimulatorConfig(), load_params()).pose_due(0)


@pytest.mark.parametrize('kwargs, match', [
    ({'profile': 'spiral'}, 'one of'), ({'radius_m': 0.0}, 'radius_m must be finite and > 0'),
    ({'center_m': (0.0,)}, 'center'), ({'speed_m_s': math.nan}, 'finite'),
    ({'direction': 'left'}, 'direction'),
    ({'heave_period_s': 0.0}, 'heave_period_s must be finite and > 0'),
    ({'heave_amplitude_m': -1.0}, 'heave')])
def test_invalid_settings_say_why(kwargs, match):
    with pytest.raises(FlightPathError, match=match):
        FlightPathConfig(**kwargs)


@pytest.mark.parametrize('direction', ['ccw', 'cw'])
def test_coordinated_orbit_faces_along_the_path_banked_into_the_turn(direction):
    """An aircraft on the orbit, either way round: its x axis along the velocity, the specific
    force on its z axis (no sideslip, no lateral specific force), the body rate the turn's,
    banked into the turn (right wing down in a clockwise turn), and with a shake on top the
    rate and its derivative still consistent with the attitude."""
    g = 9.80665
    path = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0,
                            attitude='coordinated', direction=direction)
    sim = Simulator(SimulatorConfig(flight_path=path), load_params())
    w = path.turn_rate_rad_s
    for t in (0.0, 3.0, 17.0):
        base = sim.base_state(t)
        r = base.rotation_world_from_base
        _, v, _ = flight_path_kernel(t, path.as_array())
        np.testing.assert_allclose(r[:2, 0], np.array(v[:2]) / 25.0, atol=1e-12)
        f = sim.base_truth(int(t * 1000), base).specific_force_m_s2
        np.testing.assert_allclose(f[:2], 0.0, atol=1e-9)
        assert f[2] == pytest.approx(math.hypot(g, 25.0 * w), rel=1e-12)
        np.testing.assert_allclose(r @ base.angular_velocity_base_rad_s, [0, 0, w], atol=1e-12)
        # the body y axis (left wing) points down in a left turn (ccw), up in a right one
        assert np.sign(r[2, 1]) == -np.sign(w)
    shaken = make_base_motion(BaseMotionConfig(profile='sinusoid',
                                               amplitude_rad=(0.05, 0.04, 0.03),
                                               frequency_hz=(1.0, 1.3, 0.7)), g, path)
    h = 1e-6
    for t in (0.4, 2.2, 5.9):
        b0, b1 = shaken(t - h), shaken(t + h)
        r_dot = (b1.rotation_world_from_base - b0.rotation_world_from_base) / (2 * h)
        skew = shaken(t).rotation_world_from_base.T @ r_dot
        np.testing.assert_allclose([skew[2, 1], skew[0, 2], skew[1, 0]],
                                   shaken(t).angular_velocity_base_rad_s, atol=1e-7)
        np.testing.assert_allclose(
            (b1.angular_velocity_base_rad_s - b0.angular_velocity_base_rad_s) / (2 * h),
            shaken(t).angular_acceleration_base_rad_s2, atol=1e-6)
