"""The controller's gravity from the base IMU (issue #14, gimbal_control.gravity): the measured
tilt gives the model's gravity torque on a tilted base, the specific force also the vibration
torque on the imbalance; the Python and compiled loops agree with it on."""
import numpy as np
import pytest

from gimbal_control.gravity import GravityCompensation
from gimbal_control.laws import LAW_NAMES, make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_control.selector import LawSelector
from gimbal_model.dynamics import ClosedFormDynamics, model_array
from gimbal_model.moving_base import moving_base_bias
from gimbal_model.params import GimbalParams
from gimbal_model.rotations import euler_zyx_matrix
from gimbal_sim.imu import specific_force_kernel

TRUTH = GimbalParams.from_urdf()
Q = np.array([0.4, 0.9])
ROT = euler_zyx_matrix(0.2, -0.15, 0.7)


def _torque_at_rest(law):
    return law.compute((Q, np.zeros(2)), (Q, np.zeros(2), np.zeros(2)), 0.0).torque_nm


@pytest.mark.parametrize('law_name', LAW_NAMES)
def test_attitude_mode_compensates_the_tilted_gravity(law_name):
    law = make_law(law_name, TRUTH, load_gain_set('tuned'))
    g = TRUTH.gravity_m_s2
    upright = _torque_at_rest(law)
    GravityCompensation('attitude', g).update(law, ROT, np.zeros(3))
    tilted = _torque_at_rest(law)
    want = ClosedFormDynamics(TRUTH).gravity_torque(Q, ROT.T @ [0, 0, -g])
    np.testing.assert_allclose(tilted, want, rtol=1e-12, atol=1e-15)
    assert np.abs(tilted - upright).max() > 1e-3


def test_specific_force_mode_cancels_the_imbalance_torque_of_an_accelerating_base():
    """Static base accelerating at ``a``: the truth's holding torque (``moving_base_bias``) is
    the model's gravity term with ``g_B = -f_B``."""
    law = make_law('inverse_dynamics', TRUTH, load_gain_set('tuned'))
    a = np.array([3.0, -2.0, 4.0])
    f = specific_force_kernel(ROT, a, TRUTH.gravity_m_s2)
    GravityCompensation('specific_force', TRUTH.gravity_m_s2).update(law, ROT, f)
    zero = np.zeros(3)
    want = moving_base_bias(model_array(TRUTH), Q, np.zeros(2), ROT, zero, zero, a)
    np.testing.assert_allclose(_torque_at_rest(law), want, rtol=1e-12, atol=1e-15)


def test_selector_keeps_the_gravity_across_a_gain_change_and_rejects_a_bad_mode():
    sel = LawSelector(TRUTH, load_gain_set('tuned'), 'robust')
    GravityCompensation('attitude', TRUTH.gravity_m_s2).update(sel, ROT, np.zeros(3))
    before = _torque_at_rest(sel)
    sel.update_settings(load_gain_set('tuned'))
    np.testing.assert_allclose(_torque_at_rest(sel), before, rtol=1e-12)
    with pytest.raises(ValueError, match='one of'):
        GravityCompensation('level', 9.81)


@pytest.mark.slow
@pytest.mark.parametrize('mode', ['attitude', 'specific_force'])
def test_python_and_compiled_loops_agree_with_gravity_from_the_imu(mode):
    from gimbal_loop.experiments import shake_scenario
    runs = [shake_scenario('adaptive', 'tuned', True, duration_s=1.0, engine=engine,
                           world='realistic', gravity_compensation=mode)
            for engine in ('python', 'compiled')]
    for name in ('q_rad', 'torque_nm', 'los_error_rad'):
        np.testing.assert_allclose(getattr(runs[1], name), getattr(runs[0], name), rtol=0,
                                   atol=1e-9, err_msg=name)
    upright = shake_scenario('adaptive', 'tuned', True, duration_s=1.0, engine='compiled',
                             world='realistic')
    assert np.abs(upright.torque_nm - runs[1].torque_nm).max() > 1e-4
