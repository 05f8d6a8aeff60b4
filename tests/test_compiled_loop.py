"""The compiled offline loop (gimbal_loop.compiled_loop) against its oracles.

* the closed-form moving-base dynamics against Pinocchio (the truth model) on random states and
  random base motions;
* the whole compiled run against the Python loop (Pinocchio plant, interpreted kernels), per law,
  with and without stabilization and on a second base-motion profile.

The first test to compile pays numba's compile (about 20 s on a fresh checkout; cached after).
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gimbal_loop.compiled_loop import CompiledLoopError, simulate_los_hold
from gimbal_loop.experiments import LOS_TARGET, STANDARD_SHAKE, shake_scenario
from gimbal_control.laws import LAW_NAMES, make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_model.base_state import BaseState
from gimbal_model.dynamics import model_array
from gimbal_model.moving_base import moving_base_bias, moving_base_forward_dynamics
from gimbal_model.params import GimbalParams
from gimbal_model.truth import TruthModel
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import ImuConfig
from los_stabilizer.stabilization import StabilizerConfig, world_target_derivatives


@pytest.fixture(scope='module')
def imbalanced():
    """URDF gimbal with both centres of mass off the axes (gravity and base terms all active)."""
    p = GimbalParams.from_urdf()
    p = p.with_link(0, com_m=np.array([-0.001, 0.002, 0.0015]))
    return p.with_link(1, com_m=np.array([0.002, -0.001, 0.003]))


def test_moving_base_dynamics_equals_pinocchio(imbalanced, rng):
    truth, m = TruthModel(imbalanced), model_array(imbalanced)
    for i in range(200):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2), rng.uniform(-1.5, 1.5, 2)
        rot = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        omega, alpha, acc = rng.normal(0, 1, 3), rng.normal(0, 10, 3), rng.normal(0, 5, 3)
        want = truth.forward_dynamics(q, qd, tau, BaseState(rot, omega, alpha, acc))
        got = moving_base_forward_dynamics(m, q, qd, tau, rot, omega, alpha, acc)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_static_base_bias_is_coriolis_plus_gravity(imbalanced, rng):
    """On a static upright base the Newton-Euler bias is eq. (5)'s ``C(q, q_dot) q_dot + g(q)``."""
    truth, m = TruthModel(imbalanced), model_array(imbalanced)
    for _ in range(50):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2)
        want = truth.coriolis_torque(q, qd) + truth.gravity_torque(q)
        got = moving_base_bias(m, q, qd, np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def assert_same_run(a, b, tol=1e-9):
    for name in ('q_rad', 'qd_rad_s', 'q_ref_rad', 'qd_ref_rad_s', 'torque_nm', 'extra',
                 'los_error_rad'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=tol,
                                   err_msg=name)
    np.testing.assert_array_equal(a.saturated, b.saturated)


@pytest.mark.parametrize('law', LAW_NAMES)
@pytest.mark.parametrize('stabilize', [True, False, 'direct', 'hybrid'])
def test_compiled_run_equals_python_run(law, stabilize):
    """2 s of the standard shake: every recorded signal equal to 1e-9 (rad, rad/s, N m), in
    every stabilization mode (the payload modes with the tactical payload gyro's errors)."""
    compiled = shake_scenario(law, 'tuned', stabilize, 2.0, engine='compiled')
    python = shake_scenario(law, 'tuned', stabilize, 2.0, engine='python')
    assert_same_run(compiled, python)
    assert compiled.los_error_rad.max() > 0.0  # the comparison is not between two empty runs


def test_compiled_payload_modes_on_the_realistic_world_equal_the_python_loop():
    """direct and hybrid with every model of the realistic world on (friction, drive, encoder,
    the estimated base attitude the hybrid correction follows): 1e-9 after 1.5 s."""
    for mode in ('direct', 'hybrid'):
        runs = [shake_scenario('adaptive', 'tuned', mode, 1.5, engine=e, world='realistic')
                for e in ('compiled', 'python')]
        assert_same_run(*runs)


def test_compiled_run_equals_python_run_aircraft_motion_and_imu_errors():
    """Random-sine aircraft motion, gyro bias and bias random walk, paper gains."""
    motion = BaseMotionConfig(profile='aircraft', rms_rad=0.02, bandwidth_hz=1.5)
    imu = ImuConfig(gyro_bias_rad_s=(2e-4, -1e-4, 3e-4), gyro_bias_random_walk_rad_s2_sqrt_hz=1e-4,
                    seed=3)
    runs = [shake_scenario('robust', 'paper', True, 3.0, motion_cfg=motion, imu_cfg=imu,
                           engine=e) for e in ('compiled', 'python')]
    assert_same_run(*runs)


def test_compiled_run_leaves_the_law_and_imu_state_advanced():
    """The kernels update the law's own arrays: pi_hat after the run equals the last record."""
    truth = GimbalParams.from_urdf()
    law = make_law('adaptive', truth.scaled_inertia(1.3), load_gain_set('tuned'))
    imu = ImuModel(ImuConfig(gyro_bias_random_walk_rad_s2_sqrt_hz=1e-3), truth.gravity_m_s2)
    u_w, ud, udd = world_target_derivatives(np.array(LOS_TARGET), np.zeros(2), np.zeros(2))
    x0 = np.array([LOS_TARGET[0], LOS_TARGET[1], 0.0, 0.0])
    run = simulate_los_hold(truth, law, BaseMotion(STANDARD_SHAKE), imu, StabilizerConfig(),
                            u_w, ud, udd, 0.5, x0=x0, initial_azimuth_rad=LOS_TARGET[0])
    np.testing.assert_array_equal(law.pi_hat, run.extra[-1])
    assert not np.array_equal(law.pi_hat, law.pi_initial)
    assert np.any(imu.bias_walk != 0.0)


def test_compiled_loop_rejects_what_it_does_not_model():
    truth = GimbalParams.from_urdf()
    law = make_law('robust', truth, load_gain_set('tuned'))
    imu = ImuModel(ImuConfig(latency_s=0.002), truth.gravity_m_s2)
    u = np.array([0.0, 0.0, 1.0])
    with pytest.raises(CompiledLoopError, match='latency'):
        simulate_los_hold(truth, law, BaseMotion(STANDARD_SHAKE), imu, StabilizerConfig(), u,
                          0 * u, 0 * u, 0.1, x0=np.zeros(4))
    with pytest.raises(ValueError, match='engine'):
        shake_scenario('robust', 'tuned', True, 0.1, engine='fortran')
