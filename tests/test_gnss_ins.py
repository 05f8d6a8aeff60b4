"""The GNSS/INS of the IMU model (gimbal_model.gnss_ins, imu.estimator gnss_ins) against its
closed forms: at rest an accelerometer bias stays a tilt of b_a / g while the gyro bias is found;
in a steady turn the bias and the tilt separate; turns both ways separate the gyro misalignment
from its bias; in level coordinated turns the misalignment's rotation of the gyro axes becomes
the attitude error, hidden behind an accelerometer bias, until the specific force changes (a
heave).
"""
import math

import numpy as np
import pytest

from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.flight_path import FlightPathConfig
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import ImuConfig, ImuConfigError

G = 9.80665
#: A 300 m orbit at 25 m/s in a coordinated turn: W = V / R = 0.0833 rad/s, 75.4 s a turn.
ORBIT = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0, altitude_m=150.0,
                         attitude='coordinated')
TURN_S = 2 * math.pi * 300.0 / 25.0


def _ins(**kw) -> ImuConfig:
    base = dict(attitude='estimated', estimator='gnss_ins', orientation_noise_rad=0.0,
                gyro_noise_density_rad_s_sqrt_hz=1e-5, accel_noise_density_m_s2_sqrt_hz=1e-4,
                heading_noise_rad=1e-3, gnss_velocity_noise_m_s=0.05)
    base.update(kw)
    return ImuConfig(**base)


def _attitude_error(imu: ImuModel, rot_true) -> np.ndarray:
    """Small-angle error of the filter's attitude, world frame (rad): R_hat R^T = I + [e x]."""
    e = imu.args.est_rot @ np.asarray(rot_true).T
    return 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


def test_at_rest_an_accelerometer_bias_stays_a_tilt_and_the_gyro_bias_is_found():
    bias_g = (1e-4, -1.3e-4, 0.5e-4)
    imu = ImuModel(_ins(accel_bias_m_s2=0.05, gyro_bias_rad_s=bias_g, ground_alignment_s=120.0,
                        seed=3), G)
    b_a = imu.args.accel_bias
    err = _attitude_error(imu, np.eye(3))
    # At rest only the specific force R_hat (f - b_a_hat) = g e3 is observed: with
    # R = (I + [phi x]) R_hat that holds for phi = (db_y / g, -db_x / g), db = b_a - b_a_hat,
    # whatever the split; started from a level alignment (phi = b_a / g) the estimate keeps
    # nearly all of it as a tilt.
    d_b = b_a - imu.ins_accel_bias
    assert np.max(np.abs(b_a[:2])) > 0.02                    # a bias worth several mrad
    # The filter's own sd of the observed combinations (its error state phi is the truth's
    # rotation from the estimate, -err): phi_x + db_y / g and phi_y - db_x / g.
    p = imu.ins_covariance
    sd = [math.sqrt(p[3, 3] + p[7, 7] / G ** 2 + 2 * p[3, 7] / G),
          math.sqrt(p[4, 4] + p[6, 6] / G ** 2 - 2 * p[4, 6] / G)]
    print(f'\nat rest: tilt {err[:2] * 1e3} mrad, (db_y, -db_x) / g '
          f'{np.array([d_b[1], -d_b[0]]) / G * 1e3} mrad, filter sd {np.array(sd) * 1e3} mrad')
    np.testing.assert_allclose(err[:2], [d_b[1] / G, -d_b[0] / G], atol=4 * max(sd))
    np.testing.assert_allclose(err[:2], [b_a[1] / G, -b_a[0] / G], atol=5e-4)
    np.testing.assert_allclose(imu.args.est_bias, bias_g, atol=1e-5)


@pytest.mark.parametrize('estimator, bound_rad', [('gnss_ins', 5e-4), ('complementary', None)])
def test_a_steady_turn_separates_the_accelerometer_bias_from_the_tilt(estimator, bound_rad):
    motion = BaseMotion(BaseMotionConfig(), G, ORBIT)
    cfg = _ins(accel_bias_m_s2=0.05, estimator=estimator, acceleration_aiding_hz=5.0,
               in_flight_s=2 * TURN_S, seed=3)
    imu = ImuModel(cfg, G, motion)
    b_a = imu.args.accel_bias
    tilt = np.linalg.norm(_attitude_error(imu, motion(0.0).rotation_world_from_base)[:2])
    level = math.hypot(*b_a[:2]) / G                      # the tilt of a level alignment
    print(f'\n{estimator}: tilt {tilt * 1e3:.3f} mrad after two turns (b_a / g '
          f'{level * 1e3:.3f} mrad), accelerometer bias estimate '
          f'{imu.ins_accel_bias} (true {b_a})')
    if bound_rad is None:   # the complementary filter keeps the bias as a tilt
        assert tilt > 0.5 * level
        return
    assert tilt < bound_rad < 0.2 * level
    np.testing.assert_allclose(imu.ins_accel_bias[:2], b_a[:2], atol=3e-3)


def _calibrated(heave_m: float, seed: int = 4) -> tuple:
    """A GNSS/INS after a ground alignment, a figure-eight calibration heaving by ``heave_m``
    and two turns of the orbit, its gyro misaligned and its accelerometer biased: ``(imu,
    body-frame attitude error (3,), rotation vector a (3,) of the misalignment's antisymmetric
    part (S - S^T) / 2 = [a x])``."""
    motion = BaseMotion(BaseMotionConfig(), G, ORBIT)
    imu = ImuModel(_ins(gyro_misalignment_rad=2e-3, accel_bias_m_s2=0.05,
                        ground_alignment_s=120.0, calibration_s=2 * TURN_S,
                        calibration_heave_m=heave_m,
                        in_flight_s=2 * TURN_S, seed=seed), G, motion)
    rot0 = np.asarray(motion(0.0).rotation_world_from_base)
    skew = 0.5 * (imu.args.gyro_matrix - imu.args.gyro_matrix.T)
    return imu, rot0.T @ _attitude_error(imu, rot0), np.array([skew[2, 1], skew[0, 2], skew[1, 0]])


def test_level_coordinated_turns_take_the_gyro_misalignment_for_the_attitude():
    """A GNSS/INS takes the gyro triad's axes for the body's. Where they are rotated by ``a``
    against the accelerometers' (the antisymmetric part of the misalignment), the estimate
    turns by ``-a`` and an accelerometer bias explains the specific force, as long as that stays
    on the body z axis at one magnitude: a level coordinated turn, either way round. The roll
    part stays (the filter's own sd says it cannot tell); a heave (the specific force's
    magnitude changing, bias constant, tilt proportional) separates it."""
    imu, err, a = _calibrated(heave_m=0.0)
    sd_level = math.sqrt(imu.ins_covariance[3, 3] + imu.ins_covariance[4, 4])
    print(f'\nlevel figure-eight: body roll error {err[0] * 1e3:.3f} mrad, -a_x '
          f'{-a[0] * 1e3:.3f} mrad, filter tilt sd {sd_level * 1e3:.3f} mrad')
    assert abs(a[0]) > 2e-3
    assert err[0] == pytest.approx(-a[0], rel=0.35)
    assert sd_level > 1e-3
    imu, err, a = _calibrated(heave_m=10.0)
    sd_heave = math.sqrt(imu.ins_covariance[3, 3] + imu.ins_covariance[4, 4])
    tilt = np.linalg.norm(err[:2])
    print(f'heaving 10 m: body roll error {err[0] * 1e3:.3f} mrad, tilt {tilt * 1e3:.3f} mrad, '
          f'filter tilt sd {sd_heave * 1e3:.3f} mrad')
    assert sd_heave < 0.35 * sd_level
    assert tilt < min(3 * sd_heave, 0.25 * abs(a[0]))


def test_turns_both_ways_separate_the_misalignment_from_the_gyro_bias():
    """phi' = -R_hat (db_g + dS omega): with omega of one sign only (one turn direction after
    a ground alignment) the rate error dS omega is partly taken for a bias; the figure-eight
    flips omega's vertical part and the misalignment's column of it is found (its estimate
    error well inside its prior)."""
    motion = BaseMotion(BaseMotionConfig(), G, ORBIT)
    cfg = dict(gyro_misalignment_rad=2e-3, gyro_turn_on_bias_rad_s=1e-4, ground_alignment_s=120.0,
               in_flight_s=2 * TURN_S, seed=5)
    errors = {}
    for calibration_s in (0.0, TURN_S):
        imu = ImuModel(_ins(**cfg, calibration_s=calibration_s), G, motion)
        d_s = imu.args.gyro_matrix - np.eye(3) - imu.args.ins_scale
        sd = np.sqrt(np.diag(imu.ins_covariance)[12:21]).reshape(3, 3)
        errors[calibration_s] = (np.abs(d_s[:2, 2]).max(), sd[:2, 2].max())
        print(f'\ncalibration {calibration_s:.0f} s: misalignment column error '
              f'{d_s[:2, 2] * 1e3} mrad, filter sd {sd[:2, 2] * 1e3} mrad')
    one_way, both_ways = errors[0.0], errors[TURN_S]
    assert both_ways[1] < 0.2 * one_way[1]
    assert both_ways[0] < 3 * both_ways[1] + 1e-5


def test_the_ins_settings_are_checked():
    with pytest.raises(ImuConfigError, match='estimator'):
        ImuConfig(estimator='ekf')
    with pytest.raises(ImuConfigError, match='gnss_rate_hz'):
        _ins(gnss_rate_hz=3.0)
    with pytest.raises(ImuConfigError, match='in_flight_s'):
        _ins(in_flight_s=-1.0)
    with pytest.raises(ImuConfigError, match='calibration_s needs flight_path.profile orbit'):
        ImuModel(_ins(calibration_s=10.0), G)


def test_the_attitude_study_turns_attitude_noise_into_its_pointing_error():
    """gimbal_loop.attitude_study on the ideal world: an attitude error isotropic with sd s
    per axis moves a direction by an angle whose RMS is s sqrt(2) (the two axes across it)."""
    from gimbal_loop.attitude_study import roi_attitude_error, scenario_values
    from gimbal_sim.worlds import world_values
    values = {**world_values('ideal'), **scenario_values('orbit_roi')}
    sigma = values.get('imu.orientation_noise_rad', ImuConfig().orientation_noise_rad)
    r = roi_attitude_error(values, duration_s=2.0, settle_s=0.5)
    assert r['rms_rad'] == pytest.approx(sigma * math.sqrt(2), rel=0.05)
