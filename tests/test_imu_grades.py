"""IMU grades and the attitude estimator (issue #14) against their closed forms: the Allan
deviation at 1 s is the angle random walk, its floor the bias instability (from long simulated
records); the complementary filter's static tilt error under an accelerometer bias, and its
tilt and yaw errors under a gyro bias with and without the integral term."""
import math
from dataclasses import replace

import numpy as np
import pytest

from gimbal_model.base_state import BaseState
from gimbal_model.rotations import euler_zyx_matrix
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import IMU_PRESETS, ImuConfig, ImuConfigError

G = 9.80665


def allan_deviation(rate: np.ndarray, fs_hz: float, taus_s) -> np.ndarray:
    """Overlapping Allan deviation of a rate record (IEEE Std 952, from the integrated angle)."""
    theta = np.concatenate(([0.0], np.cumsum(rate) / fs_hz))
    out = []
    for tau in taus_s:
        m = int(round(tau * fs_hz))
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[:-2 * m]
        out.append(math.sqrt(np.mean(d ** 2) / (2 * tau ** 2)))
    return np.array(out)


def _static_record(cfg: ImuConfig, n: int, base=None) -> np.ndarray:
    imu = ImuModel(cfg, G)
    base = base or BaseState.static()
    return np.array([imu.measure(k / cfg.rate_hz, base).angular_velocity_rad_s
                     for k in range(n)])


@pytest.mark.parametrize('grade', ['tactical', 'industrial', 'consumer'])
def test_allan_deviation_at_1s_is_the_angle_random_walk(grade):
    cfg = ImuConfig(grade=grade)
    gyro = _static_record(cfg, 100_000)[:, 0]          # 100 s at 1 kHz
    adev = allan_deviation(gyro - np.mean(gyro), cfg.rate_hz, [1.0])[0]
    assert adev == pytest.approx(cfg.gyro_noise_density_rad_s_sqrt_hz, rel=0.20)


@pytest.mark.slow
@pytest.mark.parametrize('grade', ['tactical', 'industrial', 'consumer'])
def test_allan_floor_is_the_bias_instability(grade):
    """2e5 s at 2 Hz (the same processes, the bandwidth off: it is far above 1 Hz): the median
    Allan deviation over 200-2000 s, where the random walk has fallen below the floor."""
    cfg = replace(ImuConfig(grade=grade), grade='custom', rate_hz=2.0, bandwidth_hz=0.0)
    gyro = _static_record(cfg, 400_000)[:, 1]
    taus = np.logspace(math.log10(200.0), math.log10(2000.0), 9)
    adev = allan_deviation(gyro - np.mean(gyro), cfg.rate_hz, taus)
    floor = np.median(np.sqrt(np.maximum(adev ** 2 - cfg.gyro_noise_density_rad_s_sqrt_hz ** 2
                                         / taus, 0.0)))
    assert floor == pytest.approx(cfg.gyro_bias_instability_rad_s, rel=0.20)


def _estimator(**kw) -> ImuConfig:
    base = dict(rate_hz=100.0, attitude='estimated', gyro_noise_density_rad_s_sqrt_hz=0.0,
                accel_noise_density_m_s2_sqrt_hz=0.0, heading_noise_rad=0.0)
    base.update(kw)
    return ImuConfig(**base)


def _run(imu: ImuModel, base: BaseState, seconds: float):
    for k in range(int(seconds * imu.cfg.rate_hz)):
        sample = imu.measure(k / imu.cfg.rate_hz, base)
    return sample


def test_estimator_static_tilt_error_under_an_accelerometer_bias_is_b_over_g():
    rot = euler_zyx_matrix(0.1, -0.05, 0.3)
    base = BaseState(rot, np.zeros(3), np.zeros(3), np.zeros(3))
    imu = ImuModel(_estimator(), G)
    imu.args.accel_bias[:] = [0.05, 0.0, 0.0]
    sample = _run(imu, base, 200.0)
    up_true, up_hat = rot.T @ [0, 0, 1.0], sample.rotation_world_from_base.T @ [0, 0, 1.0]
    tilt = math.acos(min(1.0, up_true @ up_hat))
    f = sample.specific_force_m_s2 / np.linalg.norm(sample.specific_force_m_s2)
    np.testing.assert_allclose(up_hat, f, atol=1e-6)   # converged on the measured vertical
    assert tilt == pytest.approx(math.atan(0.05 / G), rel=0.01)


def test_estimator_errors_under_a_gyro_bias_match_the_proportional_closed_form():
    """k_I = 0, level base: tilt error asin(|b_xy| / k_P), yaw error b_z / k_H."""
    bias = (2e-4, -1e-4, 3e-4)
    cfg = _estimator(gyro_bias_rad_s=bias, estimator_ki_rad_s2=0.0)
    imu = ImuModel(cfg, G)
    sample = _run(imu, BaseState.static(), 300.0)
    r = sample.rotation_world_from_base
    tilt = math.acos(min(1.0, r[2, 2]))
    yaw = math.atan2(r[1, 0], r[0, 0])
    assert tilt == pytest.approx(math.asin(math.hypot(bias[0], bias[1]) / cfg.estimator_kp_rad_s),
                                 rel=0.02)
    assert yaw == pytest.approx(bias[2] / cfg.heading_gain_rad_s, rel=0.02)  # runs ahead


def test_estimator_integral_term_learns_the_gyro_bias():
    bias = np.array([2e-4, -1e-4, 3e-4])
    imu = ImuModel(_estimator(gyro_bias_rad_s=tuple(bias)), G)
    sample = _run(imu, BaseState.static(), 600.0)
    r = sample.rotation_world_from_base
    assert math.acos(min(1.0, r[2, 2])) < 1e-4 and abs(math.atan2(r[1, 0], r[0, 0])) < 1e-4
    np.testing.assert_allclose(imu.args.est_bias, bias, rtol=0.02)


def test_grades_set_their_error_model_and_keep_rate_latency_and_seed():
    cfg = ImuConfig(grade='industrial', rate_hz=500.0, seed=3,
                    gyro_noise_density_rad_s_sqrt_hz=1.0)
    assert cfg.gyro_noise_density_rad_s_sqrt_hz == IMU_PRESETS['industrial'][
        'gyro_noise_density_rad_s_sqrt_hz']
    assert (cfg.rate_hz, cfg.seed, cfg.attitude) == (500.0, 3, 'estimated')
    assert ImuConfig(grade='ideal') == replace(ImuConfig(), grade='ideal')
    with pytest.raises(ImuConfigError, match='one of'):
        ImuConfig(grade='navigation')
    with pytest.raises(ImuConfigError, match='Nyquist'):
        ImuConfig(rate_hz=100.0, bandwidth_hz=80.0)
    # The tactical grade's consumer counterpart is worse in every term.
    t, c = IMU_PRESETS['tactical'], IMU_PRESETS['consumer']
    for name in ('gyro_noise_density_rad_s_sqrt_hz', 'gyro_bias_instability_rad_s',
                 'accel_noise_density_m_s2_sqrt_hz', 'heading_noise_rad'):
        assert c[name] > 5 * t[name]
