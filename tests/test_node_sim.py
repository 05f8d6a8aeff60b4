"""gimbal_sim over DDS in lockstep: truth match, repeatability, moving base, bad input, IMU."""
import math
import threading
import time

import numpy as np
import pytest
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, Probe
from gimbal_model.integrators import integrate_zoh
from gimbal_model.params import GimbalParams
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.truth import TruthModel

pytestmark = [pytest.mark.dds, pytest.mark.slow]


def torque_sequence(k):
    return np.array([0.2 * math.sin(0.01 * k), 0.1 * math.cos(0.013 * k) - 0.05])


class LockstepPlantProbe:
    """Answers every joint state with ``torque(k)``; records states and truth IMU."""

    def __init__(self, probe, torque=torque_sequence, n_steps=1000, corrupt_at=()):
        self.states, self.truth, self.imu = [], [], []
        self.torque, self.n, self.corrupt_at = torque, n_steps, set(corrupt_at)
        self.rejected = None  # with corrupt_at: a callable that returns once the sim rejected
        self.done = threading.Event()
        node = probe.node
        self.pub = node.create_publisher(Float64MultiArray, '/gimbal/torque_command', RELIABLE)
        node.create_subscription(JointState, '/gimbal/joint_states', self.on_state, RELIABLE)
        node.create_subscription(Imu, '/sim/base_truth', lambda m: self.truth.append(m), RELIABLE)
        node.create_subscription(Imu, '/gimbal/base_imu', lambda m: self.imu.append(m), RELIABLE)

    def on_state(self, msg):
        k = len(self.states)
        self.states.append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                            list(msg.position), list(msg.velocity), list(msg.effort)))
        if k >= self.n:
            self.done.set()
            return
        if k in self.corrupt_at:  # malformed commands first; the sim must keep the last one
            self.pub.publish(Float64MultiArray(data=[float('nan'), 1.0]))
            self.pub.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
            # Handshake: the simulator's torque subscription keeps only the newest sample
            # (LOOP_QOS, depth 1), so a good torque sent at once could replace the bad ones
            # unread. It goes out once the simulator has said it rejected one.
            self.rejected()
        self.pub.publish(Float64MultiArray(data=[float(v) for v in self.torque(k)]))


def run_sim(params, n_steps, tmp_path=None, torque=torque_sequence, corrupt_at=()):
    probe = Probe()
    plant = LockstepPlantProbe(probe, torque, n_steps, corrupt_at)
    base = {'mode': 'lockstep', 'start_delay_s': 0.5,
            'duration_s': n_steps / 1000.0 + 0.0005, 'lockstep_timeout_s': 5.0}
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', dict(base, **params))

    def rejected(timeout_s=20.0):
        deadline = time.monotonic() + timeout_s
        while 'rejected torque command' not in sim.output():
            assert time.monotonic() < deadline, 'no rejection logged: ' + sim.output()[-2000:]
            time.sleep(0.005)
    plant.rejected = rejected
    try:
        assert plant.done.wait(60.0), 'lockstep run did not finish: ' + sim.output()[-2000:]
        assert sim.alive(), sim.output()
        return plant, sim.output()
    finally:
        sim.stop()
        probe.close()


def offline(params, n_steps, x0, base_motion=None, torque=torque_sequence):
    plant = GimbalPlant(PlantParams(TruthModel(params), base_motion, params.effort_limit_nm))
    x = np.array(x0, float)
    out = [x.copy()]
    for k in range(n_steps):
        x = integrate_zoh(plant, k * 1e-3, x, torque(k), 1e-3, 2)
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize('backend', ['closed_form', 'pinocchio'])
def test_lockstep_matches_offline_truth_and_repeats(tmp_path, backend):
    """Either plant backend reproduces the offline Pinocchio integration, and repeats exactly."""
    a, log = run_sim({'plant_backend': backend}, 1000)
    assert f'plant={backend}' in log
    q_node = np.array([s[1] for s in a.states[:1001]])
    q_off = offline(GimbalParams.from_urdf(), 1000, [0.0, 1.2, 0.0, 0.0])[:, :2]
    assert np.max(np.abs(q_node - q_off)) < 1e-9
    stamps = np.array([s[0] for s in a.states[:1001]])
    np.testing.assert_allclose(np.diff(stamps), 1e-3, atol=1e-9)
    b, _ = run_sim({'plant_backend': backend}, 1000)
    q_b = np.array([s[1] for s in b.states[:1001]])
    assert np.max(np.abs(q_node - q_b)) <= 1e-9


def test_malformed_torque_is_rejected_and_last_one_kept():
    """A NaN and a wrong-length torque command at step 100 are rejected with the reason, and
    the step takes the good one sent after them: the trajectory is the offline one."""
    a, log = run_sim({}, 300, corrupt_at=(100,))
    q_node = np.array([s[1] for s in a.states[:301]])
    assert np.all(np.isfinite(q_node))
    q_off = offline(GimbalParams.from_urdf(), 300, [0.0, 1.2, 0.0, 0.0])[:, :2]
    assert np.max(np.abs(q_node - q_off)) < 1e-6  # the bad messages changed nothing
    assert 'rejected torque command' in log


def yaw_from_quaternion(o):
    return math.atan2(2 * (o.w * o.z + o.x * o.y), 1 - 2 * (o.y * o.y + o.z * o.z))


def moving_base_run(tmp_path, friction):
    cfg = tmp_path / 'truth.yaml'
    lines = ['links:', '  azimuth_link: {com_m: [0, 0, 0]}',
             '  elevation_link: {com_m: [0, 0, 0]}']
    if not friction:
        no_friction = '{coulomb_friction_nm: 0.0, viscous_friction_nm_s_rad: 0.0}'
        lines += ['joints:', f'  azimuth: {no_friction}', f'  elevation: {no_friction}']
    cfg.write_text('\n'.join(lines) + '\n')
    params = {'model.params_file': str(cfg), 'base_motion.profile': 'sinusoid',
              'base_motion.amplitude_rad': [0.0, 0.0, 0.2],
              'base_motion.frequency_hz': [1.0, 1.0, 0.7],
              'base_motion.phase_rad': [0.0, 0.0, math.pi / 2]}  # psi_dot(0) = 0: starts at rest
    run, _ = run_sim(params, 5000, torque=lambda k: np.zeros(2))
    n = min(len(run.states), len(run.truth), 5001)
    theta1 = np.array([s[1][0] for s in run.states[:n]])
    psi = np.array([yaw_from_quaternion(m.orientation) for m in run.truth[:n]])
    return theta1 + psi


def test_balanced_frictionless_gimbal_keeps_inertial_heading(tmp_path):
    heading = moving_base_run(tmp_path, friction=False)
    assert np.max(np.abs(heading - heading[0])) < 1e-4


def test_friction_drags_the_gimbal_along(tmp_path):
    heading = moving_base_run(tmp_path, friction=True)
    assert np.max(np.abs(heading - heading[0])) > 1e-2


def test_imu_noise_and_bias_statistics():
    density, bias = 2e-4, [0.01, -0.02, 0.005]
    run, _ = run_sim({'imu.gyro_noise_density': density, 'imu.gyro_bias_rad_s': bias},
                     10000, torque=lambda k: np.zeros(2))
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                     for m in run.imu])
    assert len(gyro) >= 10000
    sigma = density * math.sqrt(1000.0)
    std = gyro.std(axis=0)
    assert np.all(np.abs(std / sigma - 1) < 0.10), std / sigma
    np.testing.assert_allclose(gyro.mean(axis=0), bias, atol=4 * sigma / math.sqrt(len(gyro)))
    cov = run.imu[0].angular_velocity_covariance
    assert cov[0] == pytest.approx(sigma ** 2)
    assert run.imu[0].header.frame_id == 'base_link'


def test_sim_publishes_quantized_encoder_angles():
    a, _ = run_sim({'encoder.resolution_bits': 12, 'encoder.velocity_filter_tau_s': 0.0}, 200)
    lsb = 2 * math.pi / 4096
    q = np.array([s[1] for s in a.states[:201]])
    np.testing.assert_allclose(q / lsb, np.round(q / lsb), atol=1e-9)
    q_off = offline(GimbalParams.from_urdf(), 200, [0.0, 1.2, 0.0, 0.0])[:, :2]
    assert np.max(np.abs(q - q_off)) <= lsb / 2 + 1e-9  # the truth is integrated unchanged
