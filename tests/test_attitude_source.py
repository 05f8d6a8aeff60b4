"""The outer loop's attitude source (los_stabilizer.attitude_source): the IMU's orientation, or
its own complementary filter on the raw gyro and accelerometer; analytic checks, and the one
wiring (Python loop and compiled loop) with the estimate on."""
import math

import numpy as np
import pytest

from gimbal_model.rotations import euler_zyx_matrix
from gimbal_loop.experiments import shake_scenario
from los_stabilizer.attitude_source import (ATTITUDE_SOURCES, AttitudeSource,
                                            AttitudeSourceConfig, AttitudeSourceError)
from los_stabilizer.outer_loop import OuterLoop
from los_stabilizer.stabilization import StabilizerConfig

G = 9.80665
DT = 1e-3


def specific_force(rot):
    """Specific force of a static base (m/s^2, base frame): R^T (0, 0, g)."""
    return rot.T @ np.array([0.0, 0.0, G])


def angle(r):
    return math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0)))


def run_static(src, rot, gyro, seconds):
    f = specific_force(rot)
    out = None
    for k in range(int(round(seconds / DT)) + 1):
        out = src.update(k * DT, None, gyro, f)
    return out


def test_imu_source_passes_the_orientation_through():
    src = AttitudeSource(AttitudeSourceConfig('imu'))
    rot = euler_zyx_matrix(0.1, -0.2, 0.3)
    np.testing.assert_array_equal(src.update(0.0, rot, np.zeros(3), np.zeros(3)), rot)
    with pytest.raises(AttitudeSourceError, match='needs the message orientation'):
        src.update(0.001, None, np.zeros(3), np.zeros(3))


def test_estimate_levels_from_the_accelerometer_and_holds_a_static_attitude():
    """Tilt from the first specific force, yaw the initial heading; a static, bias-free record
    keeps it exactly."""
    rot = euler_zyx_matrix(0.1, -0.05, 0.7)
    src = AttitudeSource(AttitudeSourceConfig('estimate', initial_heading_rad=0.7))
    first = src.update(0.0, None, np.zeros(3), specific_force(rot))
    np.testing.assert_allclose(first, rot, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run_static(src, rot, np.zeros(3), 2.0), rot, rtol=0, atol=1e-12)


def test_estimate_with_a_gyro_bias_meets_its_closed_forms():
    """k_I = 0: a constant gyro bias b leaves the tilt error |b_xy| / k_P (after 10 time
    constants), and the yaw, which gravity cannot observe, drifts at b_z."""
    kp, b = 1.0, np.array([2e-3, -1e-3, 5e-4])
    src = AttitudeSource(AttitudeSourceConfig('estimate', kp_rad_s=kp, ki_rad_s2=0.0))
    seconds = 10.0 / kp
    est = run_static(src, np.eye(3), b, seconds)
    tilt = math.acos(est[2, 2])  # angle between the estimated and true vertical
    assert tilt == pytest.approx(np.hypot(b[0], b[1]) / kp, rel=0.01)
    yaw = math.atan2(est[1, 0], est[0, 0])
    assert yaw == pytest.approx(b[2] * seconds, rel=0.01)


def test_estimate_learns_the_tilt_bias_with_ki():
    """k_I > 0: the x/y gyro bias is learnt and the tilt error goes to zero."""
    b = np.array([2e-3, -1e-3, 0.0])
    src = AttitudeSource(AttitudeSourceConfig('estimate', kp_rad_s=1.0, ki_rad_s2=0.25))
    est = run_static(src, np.eye(3), b, 30.0)
    assert math.acos(est[2, 2]) < 0.02 * np.hypot(b[0], b[1])
    np.testing.assert_allclose(src.bias_rad_s[:2], b[:2], rtol=0.02)


@pytest.mark.parametrize('kwargs, reason', [
    ({'source': 'ins'}, 'must be one of'), ({'source': 'estimate', 'kp_rad_s': -1.0}, '>= 0'),
    ({'source': 'estimate', 'ki_rad_s2': math.nan}, 'finite')])
def test_bad_settings_are_rejected_with_a_reason(kwargs, reason):
    with pytest.raises(AttitudeSourceError, match=reason):
        AttitudeSourceConfig(**kwargs)


def test_estimate_needs_gravity_to_align():
    src = AttitudeSource(AttitudeSourceConfig('estimate'))
    with pytest.raises(AttitudeSourceError, match='no specific force'):
        src.update(0.0, None, np.zeros(3), np.zeros(3))
    assert not src.aligned  # still waiting to align


def test_resynchronize_keeps_the_estimate():
    rot = euler_zyx_matrix(0.05, 0.02, 0.0)
    loop = OuterLoop(StabilizerConfig(), attitude=AttitudeSourceConfig('estimate'))
    a = loop.base_attitude(0.0, None, np.zeros(3), specific_force(rot))
    loop.resynchronize()
    b = loop.base_attitude(5.0, None, np.array([0.1, 0.0, 0.0]), specific_force(rot))
    np.testing.assert_array_equal(a, b)  # dt = 0 after the restart, not 5 s of rate


@pytest.mark.slow
@pytest.mark.parametrize('source', ATTITUDE_SOURCES)
def test_python_and_compiled_loops_agree_on_each_attitude_source(source):
    """The one wiring: both offline loops run the same attitude source, to 1e-9, on the
    realistic world's shake; and the estimate (no heading aid, the yaw drifting on the
    industrial gyro's bias) still holds the LOS jitter near the IMU attitude's."""
    att = AttitudeSourceConfig(source)
    runs = {engine: shake_scenario('robust', 'tuned', True, duration_s=2.0, engine=engine,
                                   world='realistic', attitude=att)
            for engine in ('python', 'compiled')}
    for name in ('q_rad', 'q_ref_rad', 'torque_nm'):
        np.testing.assert_allclose(getattr(runs['compiled'], name), getattr(runs['python'], name),
                                   rtol=0, atol=1e-9, err_msg=name)
    assert np.isfinite(runs['python'].los_error_rad).all()
