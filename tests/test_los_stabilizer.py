"""Outer loop (paper Fig. 5): trapezoid, exact compensation, singularity, the standard shake."""
import math

import numpy as np
import pytest

from gimbal_analysis.metrics import rms
from gimbal_loop.experiments import shake_scenario
from gimbal_model.kinematics import inverse_kinematics, los_vector, rot_x, rot_z
from los_stabilizer.stabilization import LosStabilizer, StabilizerConfig, world_target_derivatives
from los_stabilizer.trajectories import MultiAxisTrapezoid, Slew, SlewLimits, TrapezoidProfile


def test_trapezoid_against_closed_form():
    p = TrapezoidProfile(0.2, 1.0, 0.5, 0.8)
    assert p.duration_s == pytest.approx(2.625)
    assert p.sample(0.625)[:2] == pytest.approx((0.2 + 0.15625, 0.5))  # end of acceleration
    assert p.sample(0.6)[2] == pytest.approx(0.8)
    assert p.sample(1.5)[1] == pytest.approx(0.5)  # cruising
    assert p.sample(2.625) == pytest.approx((1.2, 0.0, 0.0))
    ts = np.linspace(0, 3, 30001)
    samples = np.array([p.sample(t) for t in ts])
    assert np.max(np.abs(np.diff(samples[:, 0]))) < 1e-4          # position continuous
    assert np.max(np.abs(np.diff(samples[:, 1]))) < 1e-4          # velocity continuous
    np.testing.assert_allclose(np.gradient(samples[:, 0], ts)[100:-100:100],
                               samples[100:-100:100, 1], atol=1e-3)
    tri = TrapezoidProfile(0.0, -0.1, 0.5, 0.8)                   # too short: triangular
    assert tri.peak_velocity_rad_s == pytest.approx(math.sqrt(0.08))
    assert tri.sample(tri.duration_s)[0] == pytest.approx(-0.1)


def test_compensation_reproduces_exact_inverse_kinematics():
    target = np.array([0.3, 1.2])
    u_w, ud, udd = world_target_derivatives(target, np.zeros(2), np.zeros(2))
    for yaw, roll in [(0.1, 0.0), (-0.4, 0.2), (1.0, -0.3)]:
        r_wb = rot_z(yaw) @ rot_x(roll)
        st = LosStabilizer(StabilizerConfig(), 0.3)
        q, qd, qdd = st.reference(u_w, ud, udd, r_wb, np.zeros(3), 0.0)
        expected = inverse_kinematics(r_wb.T @ u_w, 0.3)
        np.testing.assert_allclose(q, expected, atol=1e-12)
        np.testing.assert_allclose(r_wb @ los_vector(q), u_w, atol=1e-12)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)


def test_rate_feedforward_matches_finite_difference_of_the_reference():
    """For a yawing base the joint rate reference is d/dt of the IK solution (-omega x u)."""
    u_w, ud, udd = world_target_derivatives(np.array([0.3, 1.2]), np.zeros(2), np.zeros(2))
    w = np.array([0.05, -0.1, 0.4])
    st = LosStabilizer(StabilizerConfig(), 0.3)
    h = 1e-6

    def rot(t):  # constant body rate: R(t) = exp(t [w]x)
        from gimbal_model.attitude_filter import small_rotation
        return small_rotation(w * t)
    q, qd, _ = st.reference(u_w, ud, udd, rot(0.0), w, 0.0)
    q_plus = inverse_kinematics(rot(h).T @ u_w, q[0])
    np.testing.assert_allclose(qd, (q_plus - q) / h, atol=1e-5)


def test_pass_close_to_the_singularity_stays_finite_and_bounded():
    cfg = StabilizerConfig()
    st = LosStabilizer(cfg, 0.0)
    # LOS target sweeps over the zenith (the azimuth axis) while the base rolls.
    for k in range(2001):
        t = k * 1e-3
        polar = -0.2 + 0.4 * t / 2.0            # through 0 at t = 1 s
        angles = np.array([0.5, polar])
        u_w, ud, udd = world_target_derivatives(angles, np.array([0.0, 0.2]), np.zeros(2))
        r_wb = rot_x(0.01 * math.sin(3 * t))
        q, qd, qdd = st.reference(u_w, ud, udd, r_wb, np.array([0.03 * math.cos(3 * t), 0, 0]),
                                  1e-3)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
        assert np.all(np.abs(qd) <= cfg.max_rate_rad_s)
        assert np.all(np.abs(qdd) <= cfg.max_acceleration_rad_s2)
        assert cfg.elevation_limits_rad[0] <= q[1] <= cfg.elevation_limits_rad[1]


def shake_run(stabilize: bool):
    return shake_scenario('robust', 'tuned', stabilize)


@pytest.mark.slow
def test_standard_shake_los_error_and_what_stabilization_buys():
    on = rms(shake_run(True).los_error_rad)
    off = rms(shake_run(False).los_error_rad)
    assert on <= 1e-3, on
    assert off >= 30 * on, (on, off)


def sampled(slew, n, dt=1e-3, retarget=None):
    out = []
    for k in range(n):
        if retarget and k == retarget[0]:
            slew.retarget(retarget[1], k * dt)
        out.append(np.concatenate(slew.sample(k * dt)))
    return np.array(out)


def test_ruckig_trapezoid_equals_the_closed_form():
    slew = Slew('trapezoid', SlewLimits(0.5, 0.8), [0.0, 0.5])
    assert slew.retarget([1.0, 1.5], 0.0) == pytest.approx(2.625, abs=1e-9)
    closed = MultiAxisTrapezoid([0.0, 0.5], [1.0, 1.5], 0.5, 0.8)
    for t in np.linspace(0, 3, 301):
        p, v, _ = slew.sample(t)
        pc, vc, _ = closed.sample(t)
        np.testing.assert_allclose(p, pc, atol=1e-9)
        np.testing.assert_allclose(v, vc, atol=1e-9)


@pytest.mark.parametrize('profile', ['trapezoid', 'scurve'])
def test_ruckig_retarget_mid_slew_is_continuous(profile):
    lim = SlewLimits(2.0, 4.0, 8.0)
    slew = Slew(profile, lim, [0.2, 1.0])
    slew.retarget([1.5, 1.6], 0.0)
    out = sampled(slew, 4000, retarget=(400, [-0.5, 0.7]))
    steps = np.abs(np.diff(out, axis=0))
    dt = 1e-3
    assert steps[:, :2].max() <= lim.max_velocity_rad_s * dt + 1e-9        # position
    assert steps[:, 2:4].max() <= lim.max_acceleration_rad_s2 * dt + 1e-9  # velocity
    if profile == 'scurve':                                                # acceleration too
        assert steps[:, 4:].max() <= lim.max_jerk_rad_s3 * dt + 1e-9
    np.testing.assert_allclose(out[-1], [-0.5, 0.7, 0, 0, 0, 0], atol=1e-9)
    assert np.abs(out[:, 2:4]).max() <= lim.max_velocity_rad_s + 1e-9
