"""The payload IMU (gimbal_sim.payload_imu): its gyro measures the camera's inertial rate (the
elevation link's, in camera_link), core and over DDS."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gimbal_model.frames import GimbalFrames
from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import BaseMotionConfig
from gimbal_sim.payload_imu import PayloadImuConfig, PayloadImuError, payload_state
from gimbal_sim.simulator import Simulator, SimulatorConfig, SimulatorConfigError

SHAKE = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                         frequency_hz=(1.0, 2.0, 3.0), phase_rad=(0.0, 1.0, 2.0))


def _torque(k):
    return np.array([0.2 * math.sin(0.01 * k), 0.1 * math.cos(0.013 * k) - 0.05])


def _run(grade, n=4000):
    """n steps of the simulator core with the payload IMU on; (true states, camera attitudes,
    true camera rates, measured gyro) per step."""
    cfg = SimulatorConfig(base_motion=SHAKE, payload_imu=PayloadImuConfig(True, grade))
    sim = Simulator(cfg, GimbalParams.from_urdf())
    cam = GimbalFrames.from_urdf().camera.rotation
    rots, rates, gyro = [], [], []
    for k in range(n):
        base = sim.base_state(k * sim.dt)
        truth = payload_state(sim.x[:2], sim.x[2:], base, cam)
        (sample,) = sim.payload_imu_ready(k)
        assert sample.t_s == k * sim.dt
        rots.append(truth.rotation_world_from_base)
        rates.append(truth.angular_velocity_base_rad_s)
        gyro.append(sample.angular_velocity_rad_s)
        sim.command(_torque(k))
        sim.step()
    return np.array(rots), np.array(rates), np.array(gyro), sim


def test_the_true_payload_rate_is_the_derivative_of_the_camera_attitude():
    """omega_cam = vee(R^T dR/dt) of R_W,cam(t) along a shaken, driven trajectory (central
    differences of the simulated attitudes at 1 kHz). The held torque changes at every step, so
    q_ddot jumps and the difference is off by O(h |jump|): up to 8e-5 rad/s here, against rates
    of 0.1-0.5 rad/s (a wrong frame or sign is off by the rate itself)."""
    rots, rates, _, _ = _run('ideal', 2000)
    h, checked = 1e-3, []
    for k in range(1, len(rots) - 1, 97):
        d = Rotation.from_matrix(rots[k - 1].T @ rots[k + 1]).as_rotvec() / (2 * h)
        np.testing.assert_allclose(d, rates[k], atol=2e-4)
        checked.append(np.abs(rates[k]).max())
    assert max(checked) > 0.1  # the rates are not trivially small
    # The camera x axis is the LOS: the elevation link's z axis (REP 103).
    frames = GimbalFrames.from_urdf()
    np.testing.assert_allclose(frames.camera.rotation[:, 0], [0.0, 0.0, 1.0], atol=1e-12)


def test_the_payload_gyro_is_the_true_rate_to_its_noise_level():
    """Ideal grade (white noise only): gyro minus truth is zero-mean with the per-sample noise
    ``N sqrt(rate)``, std within 20 %."""
    _, rates, gyro, sim = _run('ideal')
    err = gyro - rates
    sigma = sim.payload_imu.model.cfg.gyro_sigma_rad_s
    np.testing.assert_allclose(err.std(axis=0) / sigma, 1.0, atol=0.2)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * sigma / math.sqrt(len(err)))


def test_a_tactical_payload_gyro_stays_within_its_error_budget():
    """Tactical grade: white noise, the 400 Hz bandwidth's lag (``omega_dot / (2 pi 400)``),
    scale factor 3e-4 and misalignment 5e-4 on the rate, turn-on bias 5 deg/h: the RMS error
    per axis is within 1.5x that budget and above the noise alone."""
    _, rates, gyro, sim = _run('tactical')
    cfg = sim.payload_imu.model.cfg
    err = gyro - rates
    wdot = np.gradient(rates, 1e-3, axis=0)
    lag = np.sqrt(np.mean(wdot ** 2, axis=0)) / (2 * math.pi * cfg.bandwidth_hz)
    scale = ((cfg.gyro_scale_factor_error + 2 * cfg.gyro_misalignment_rad)
             * np.sqrt(np.mean(rates ** 2)))
    budget = np.sqrt(cfg.gyro_sigma_rad_s ** 2 + lag ** 2 + scale ** 2
                     + (3 * cfg.gyro_turn_on_bias_rad_s) ** 2)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    assert np.all(rms < 1.5 * budget), (rms, budget)
    assert np.all(rms > 0.5 * cfg.gyro_sigma_rad_s)


def test_off_by_default_and_bad_settings_are_refused():
    sim = Simulator(SimulatorConfig(), GimbalParams.from_urdf())
    assert sim.payload_imu is None and sim.payload_imu_ready(0) == []
    with pytest.raises(PayloadImuError, match='grade'):
        PayloadImuConfig(True, 'custom')
    with pytest.raises(SimulatorConfigError, match='payload_imu.rate_hz'):
        SimulatorConfig(payload_imu=PayloadImuConfig(True, 'tactical', rate_hz=300.0))


@pytest.mark.dds
@pytest.mark.slow
def test_the_simulator_node_publishes_the_payload_imu_in_camera_link():
    """Lockstep, 1000 steps, shaken base: one /gimbal/payload_imu per joint state, frame
    camera_link, its covariance the grade's; its gyro minus the camera rate computed from the
    node's own joint states and /sim/base_truth is white noise of the grade's sigma (20 %)."""
    import time

    from dds import RELIABLE, NodeProcess, Probe
    from sensor_msgs.msg import Imu
    from test_node_sim import LockstepPlantProbe

    from gimbal_model.base_state import BaseState
    probe = Probe()
    plant = LockstepPlantProbe(probe, n_steps=1000)
    payload = []
    probe.node.create_subscription(Imu, '/gimbal/payload_imu', payload.append, RELIABLE)
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', {
        'mode': 'lockstep', 'start_delay_s': 0.5, 'duration_s': 1.0005,
        'lockstep_timeout_s': 5.0, 'payload_imu.enabled': True, 'payload_imu.grade': 'ideal',
        'base_motion.profile': 'sinusoid', 'base_motion.amplitude_rad': [0.05, 0.05, 0.05],
        'base_motion.frequency_hz': [1.0, 2.0, 3.0], 'base_motion.phase_rad': [0.0, 1.0, 2.0]})
    try:
        assert plant.done.wait(60.0), sim.output()[-2000:]
        deadline = time.monotonic() + 5.0  # the last samples may trail the last state
        while len(payload) < len(plant.states) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        sim.stop()
        probe.close()
    n = min(len(plant.states), len(plant.truth))
    assert len(payload) >= n > 1000
    assert payload[0].header.frame_id == 'camera_link'
    sigma = PayloadImuConfig(True, 'ideal').imu_config().gyro_sigma_rad_s
    assert payload[0].angular_velocity_covariance[0] == pytest.approx(sigma ** 2)
    cam = GimbalFrames.from_urdf().camera.rotation
    err = []
    for k in range(n):
        t, q, qd, _ = plant.states[k]
        tr = plant.truth[k]
        assert abs(tr.header.stamp.sec + 1e-9 * tr.header.stamp.nanosec - t) < 1e-9
        assert abs(payload[k].header.stamp.sec + 1e-9 * payload[k].header.stamp.nanosec - t) < 1e-9
        o = tr.orientation
        base = BaseState(Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix(),
                         np.array([tr.angular_velocity.x, tr.angular_velocity.y,
                                   tr.angular_velocity.z]), np.zeros(3), np.zeros(3))
        want = payload_state(q, qd, base, cam).angular_velocity_base_rad_s
        g = payload[k].angular_velocity
        err.append(np.array([g.x, g.y, g.z]) - want)
    err = np.array(err)
    np.testing.assert_allclose(err.std(axis=0) / sigma, 1.0, atol=0.2)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * sigma / math.sqrt(n))
