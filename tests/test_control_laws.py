"""Inner-loop laws (paper section 5) in closed loop with the truth model, offline (no DDS)."""
import numpy as np
import pytest

from gimbal_analysis.metrics import rms, total_variation
from gimbal_loop.closed_loop import simulate
from gimbal_control.laws import (LAW_NAMES, AdaptiveConfig, ControllerConfigError, LawSettings,
                                 PidGains, RobustConfig, make_law)
from gimbal_control.laws.robust import constant_mass_estimate, lyapunov_q
from gimbal_control.laws.settings import load_gain_set, settings_from_flat
from gimbal_control.selector import LawSelector
from gimbal_model.dynamics import (ClosedFormDynamics, INERTIA_PARAMETERS, parameter_vector,
                                   regressor)
from gimbal_model.truth import TruthModel
from gimbal_model.params import GimbalParams
from los_stabilizer.trajectories import MultiAxisTrapezoid

PAPER_Q = np.array([
    [3.8178, 0, 0.3409, 0, 6.3173, 0], [0, 5.3707, 0, 0.6523, 0, 12.5461],
    [0.3409, 0, 0.1682, 0, 1.25, 0], [0, 0.6523, 0, 0.2305, 0, 2.5],
    [6.3173, 0, 1.25, 0, 25.1363, 0], [0, 12.5461, 0, 2.5, 0, 50.1305]])


def gain_set(name):
    return load_gain_set(name)


@pytest.fixture(scope='module')
def truth():
    """Coulomb friction 0.04 N m on both axes and the URDF's mass imbalance."""
    p = GimbalParams.from_urdf()
    assert np.allclose(p.coulomb_friction_nm, 0.04)
    assert np.any(p.links[1].com_m != 0)
    return p


@pytest.fixture(scope='module')
def nominal(truth):
    """The controller's model: 30 % off in inertia (and mass)."""
    return truth.scaled_inertia(1.3)


TRAJ = MultiAxisTrapezoid([0.0, 0.5], [1.0, 1.5], 0.5, 0.8)


def trapezoid(t, x):
    return TRAJ.sample(t - 0.2)


def run(truth, nominal, name, settings, duration=4.0):
    return simulate(truth, make_law(name, nominal, settings), trapezoid, duration)


@pytest.fixture(scope='module')
def paper_runs(truth, nominal):
    return {n: run(truth, nominal, n, gain_set('paper')) for n in LAW_NAMES}


@pytest.fixture(scope='module')
def tuned_runs(truth, nominal):
    return {n: run(truth, nominal, n, gain_set('tuned')) for n in LAW_NAMES}


def test_trapezoid_duration_matches_paper():
    assert TRAJ.duration_s == pytest.approx(2.625, abs=1e-12)


def test_printed_q_is_the_p_identity_solution():
    paper = gain_set('paper')
    np.testing.assert_allclose(lyapunov_q(paper.robust_pid, 1.0), PAPER_Q, atol=5e-5)
    np.testing.assert_allclose(lyapunov_q(paper.robust_pid, 10.0), 10 * PAPER_Q, atol=5e-4)


@pytest.mark.slow
def test_paper_gains_robust_and_adaptive_beat_inverse_dynamics(paper_runs):
    id_rms = rms(paper_runs['inverse_dynamics'].error_rad)
    for name in ('robust', 'adaptive'):
        assert np.all(rms(paper_runs[name].error_rad) < id_rms), name


@pytest.mark.slow
@pytest.mark.parametrize('name', LAW_NAMES)
def test_tuned_defaults_track_within_half_a_milliradian(tuned_runs, truth, name):
    r = tuned_runs[name]
    assert np.all(rms(r.error_rad) <= 0.5e-3), rms(r.error_rad)
    assert np.all(np.abs(r.torque_nm) <= truth.effort_limit_nm)
    assert not r.saturated.any()
    assert np.all(np.isfinite(r.torque_nm))


@pytest.mark.slow
def test_boundary_layer_reduces_chattering(truth, nominal):
    paper = gain_set('paper')
    tv = {}
    for eps in (0.04, 1e-6):
        s = LawSettings(common=paper.common, inverse_dynamics=paper.inverse_dynamics,
                        robust_pid=paper.robust_pid, robust=RobustConfig(rho=10.0, epsilon=eps),
                        adaptive=paper.adaptive)
        tv[eps] = total_variation(run(truth, nominal, 'robust', s).torque_nm)
    assert np.all(tv[0.04] < 0.5 * tv[1e-6]), tv


def exciting_reference(t, x=None):
    """Two tones per axis; elevation swings 0.15..1.55 rad so both azimuth inertias show."""
    w = np.array([[1.1, 2.3], [1.7, 2.9]])
    a = np.array([[0.6, 0.3], [0.5, 0.2]])
    return (np.array([0.0, 0.85]) + (a * np.sin(w * t)).sum(1), (a * w * np.cos(w * t)).sum(1),
            -(a * w * w * np.sin(w * t)).sum(1))


@pytest.mark.slow
def test_adaptive_converges_and_lyapunov_function_does_not_increase(truth, nominal):
    """pi_hat within 10 % after 30 s; V of eq. (40) never increases along the run.

    Two checks of V: (1) its time derivative along the actual closed loop, evaluated at every
    control instant from the plant's true acceleration (there the held torque is exactly the
    law's torque), is <= 0, as eq. (41) states; (2) V sampled once per second decreases
    strictly. Between samples the zero-order hold lets V rise by a hair (below 1 % of V(0) per
    step, at about 8 % of the steps), which is the sampling, not the law.
    """
    settings = gain_set('tuned')
    cfg = settings.adaptive
    law = make_law('adaptive', nominal, settings)
    pi_true = parameter_vector(truth)
    adapted = np.isfinite(cfg.km)
    dyn = ClosedFormDynamics(truth)
    truth_model = TruthModel(truth)
    lam, kd = cfg.lambda_, cfg.kd
    values, rates = [], []

    def lyapunov(k, t, x, out):
        q, qd = x[:2], x[2:]
        q_d, qd_d, qdd_d = exciting_reference(t)
        e, e_dot = q - q_d, qd - qd_d
        s = e_dot + lam * e
        p_err = (pi_before[0] - pi_true)[adapted]   # pi_hat the torque was computed with
        d = dyn.mass_matrix(q)
        values.append(0.5 * s @ d @ s + e @ (lam * kd * e)
                      + 0.5 * p_err @ (cfg.km[adapted] * p_err))
        # V_dot at t_k:
        #   s^T D s_dot + 1/2 s^T D_dot s + 2 e^T Lambda K_D e_dot + pi~^T K_m pi_hat_dot
        qdd = truth_model.forward_dynamics(q, qd, out.torque_nm)
        s_dot = (qdd - qdd_d) + lam * e_dot
        y = regressor(q, qd, qd_d - lam * e, qdd_d - lam * e_dot, dyn.gravity_base,
                      settings.common.friction_smoothing_rad_s)
        pi_dot = -(1.0 / cfg.km) * (y.T @ s)
        rates.append(s @ d @ s_dot + 0.5 * s @ dyn.mass_matrix_dot(q, qd) @ s
                     + 2 * e @ (lam * kd * e_dot) + p_err @ (cfg.km[adapted] * pi_dot[adapted]))

    pi_before = [None]

    class RecordingLaw:  # keeps pi_hat as it was when the torque was computed
        extra_names = law.extra_names

        def reset(self):
            law.reset()

        def compute(self, state, ref, dt):
            pi_before[0] = law.pi_hat.copy()
            return law.compute(state, ref, dt)

    x0 = np.concatenate(exciting_reference(0.0)[:2])
    r = simulate(truth, RecordingLaw(), exciting_reference, 30.0, x0=x0, step_hook=lyapunov)
    idx = list(INERTIA_PARAMETERS)
    rel = np.abs(r.extra[-1, idx] - pi_true[idx]) / pi_true[idx]
    assert np.all(rel < 0.10), rel
    v, v_dot = np.array(values), np.array(rates)
    assert np.all(v_dot <= 1e-9 * v[0]), v_dot.max()
    assert np.all(np.diff(v[::1000]) < 0)
    assert np.max(np.diff(v)) < 1e-2 * v[0]
    assert v[-1] < 0.1 * v[0]
    assert not r.saturated.any()


@pytest.mark.parametrize('name', LAW_NAMES)
def test_every_law_resets_and_stays_finite(truth, nominal, name):
    law = make_law(name, nominal, gain_set('tuned'))
    ref = (np.array([0.1, 1.0]), np.zeros(2), np.zeros(2))
    state = (np.array([0.0, 1.2]), np.zeros(2))
    first = law.compute(state, ref, 0.0).torque_nm.copy()
    for _ in range(50):
        out = law.compute(state, ref, 1e-3)
    assert np.all(np.isfinite(out.torque_nm)) and len(out.extra) == len(law.extra_names)
    law.reset()
    np.testing.assert_allclose(law.compute(state, ref, 0.0).torque_nm, first, atol=1e-12)


@pytest.mark.parametrize('name', LAW_NAMES)
def test_saturation_and_anti_windup(truth, nominal, name):
    settings = gain_set('tuned')
    law = make_law(name, nominal, settings)
    ref = (np.array([1.0, 1.0]), np.zeros(2), np.zeros(2))
    state = (np.array([0.0, 1.0]), np.zeros(2))  # gimbal stuck 1 rad off on azimuth
    for _ in range(2000):
        out = law.compute(state, ref, 1e-3)
        assert np.all(np.abs(out.torque_nm) <= settings.common.torque_limit_nm)
    assert out.saturated[0]
    if name != 'adaptive':
        assert abs(law.integral[0]) < 0.01  # conditional integration stopped the wind-up


def test_constant_mass_matrix_estimate_bound(nominal):
    d_hat, a = constant_mass_estimate(ClosedFormDynamics(nominal))
    assert 0 < a < 1
    assert d_hat[0, 0] == d_hat[1, 1] and d_hat[0, 1] == 0


@pytest.mark.parametrize('bad, match', [
    (dict(kp=[20, 20], kd=[5, 5], ki=[200, 0.2]), 'Hurwitz'),
    (dict(kp=[-1, 20]), '> 0'),
    (dict(kp=[20, 20, 20]), 'expected 2'),
    (dict(kd=[np.nan, 5]), 'finite'),
])
def test_bad_gains_are_rejected(bad, match):
    with pytest.raises(ControllerConfigError, match=match):
        PidGains(**bad)


def test_bad_robust_and_adaptive_settings_are_rejected(nominal):
    with pytest.raises(ControllerConfigError, match='epsilon'):
        RobustConfig(epsilon=0.0)
    with pytest.raises(ControllerConfigError, match='mass_matrix_estimate'):
        RobustConfig(mass_matrix_estimate='guess')
    with pytest.raises(ControllerConfigError, match='km'):
        AdaptiveConfig(km=[0.01] * 3)
    with pytest.raises(ControllerConfigError, match='Hurwitz'):
        make_law('robust', nominal, LawSettings(robust_pid=PidGains(ki=[0.0, 0.2])))
    with pytest.raises(ControllerConfigError, match='controller must be one of'):
        make_law('pid', nominal, LawSettings())
    with pytest.raises(ControllerConfigError, match='unknown law parameters'):
        settings_from_flat({'robust.rh0': 1.0})


def test_bumpless_switch_at_steady_tracking(truth, nominal):
    """Switch law every 0.5 s while tracking; the torque step at each switch <= 0.05 N m."""
    selector = LawSelector(nominal, gain_set('tuned'), active='robust')
    order = ['adaptive', 'inverse_dynamics', 'robust', 'inverse_dynamics', 'adaptive', 'robust']
    switch_steps = {1500 + 500 * i: n for i, n in enumerate(order)}

    class Switching:
        extra_names = ()

        def reset(self):
            selector.reset()

        def compute(self, state, ref, dt):
            self.k = getattr(self, 'k', -1) + 1
            if self.k in switch_steps:
                selector.select(switch_steps[self.k])
            out = selector.compute(state, ref, dt)
            out.extra = np.zeros(0)
            return out

    hold = (np.array([0.4, 1.1]), np.zeros(2), np.zeros(2))
    r = simulate(truth, Switching(), lambda t, x: hold, 5.0, x0=[0.35, 1.05, 0, 0])
    for k in switch_steps:
        step = np.abs(r.torque_nm[k] - r.torque_nm[k - 1])
        assert np.all(step <= 0.05), (k, step)
    assert np.all(np.abs(r.error_rad[-1]) < 1e-4)


@pytest.mark.parametrize('name', LAW_NAMES)
@pytest.mark.parametrize('x0', [[0.3, -1.5, 0.0, -3.0], [1.5, 2.8, 2.0, 3.0]])
def test_large_upset_is_recovered_gently(truth, nominal, name, x0):
    """From radians away and moving (a released or restarted gimbal): approach at <= ~1.5 rad/s,
    no more than 0.05 rad of overshoot, settled within 4 s (the error clamp and anti-windup)."""
    hold = (np.array([0.3, 1.2]), np.zeros(2), np.zeros(2))
    r = simulate(truth, make_law(name, nominal, gain_set('tuned')), lambda t, x: hold, 4.0, x0=x0)
    assert np.all(np.abs(r.error_rad[-1]) < 1e-4)
    tail = r.qd_rad_s[int(0.5 / 1e-3):]  # after the initial velocity has been braked
    assert np.abs(tail).max() <= 3.2
    over = np.sign(np.array(x0[:2]) - [0.3, 1.2]) * (r.q_rad - [0.3, 1.2])  # < 0: passed it
    assert over.min() >= -0.05


@pytest.mark.parametrize('law', LAW_NAMES)
def test_encoder_in_the_loop_the_law_reads_counts_not_the_truth(law):
    """With a 16-bit encoder between plant and law (offline harness), every law still tracks
    the paper trapezoid (RMS < 20 mrad) and its torque carries the quantization: the
    high-frequency RMS rises above the ideal-sensor value."""
    from gimbal_loop.experiments import trapezoid_scenario
    from gimbal_analysis.metrics import high_frequency_rms
    from gimbal_sim.encoder import EncoderConfig
    ideal = trapezoid_scenario(law, 'paper')
    coded = trapezoid_scenario(law, 'paper', encoder=EncoderConfig(16, 0.002))
    assert np.all(rms(coded.error_rad) < 0.02)
    assert np.all(high_frequency_rms(coded.torque_nm) > high_frequency_rms(ideal.torque_nm))


@pytest.mark.parametrize('law', LAW_NAMES + ('robust_constant_mass',))
def test_compiled_and_interpreted_kernels_agree(truth, nominal, law, monkeypatch, rng):
    """The one source of each law runs interpreted or compiled (GIMBAL_KERNELS): same torques,
    errors, extras and internal state over 500 random steps (saturation included)."""
    name = 'robust' if law == 'robust_constant_mass' else law
    settings = load_gain_set('tuned')
    if law == 'robust_constant_mass':
        settings = LawSettings(settings.common, settings.inverse_dynamics, settings.robust_pid,
                               RobustConfig(mass_matrix_estimate='constant'), settings.adaptive)
    laws = {}
    for mode in ('interpreted', 'compiled'):
        monkeypatch.setenv('GIMBAL_KERNELS', mode)
        laws[mode] = make_law(name, nominal, settings)
    assert laws['compiled']._kernel is not laws['interpreted']._kernel
    for k in range(500):
        state = (rng.uniform(-1, 1, 2) + [0.0, 1.2], rng.uniform(-2, 2, 2))
        ref = (state[0] + rng.normal(0, 0.02 if k % 50 else 0.5, 2), rng.normal(0, 1, 2),
               rng.normal(0, 5, 2))
        a, b = (laws[m].compute(state, ref, 1e-3 if k else 0.0)
                for m in ('interpreted', 'compiled'))
        for field in ('torque_nm', 'error_rad', 'error_rate_rad_s', 'extra'):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-12,
                                       atol=1e-14, err_msg=field)
        np.testing.assert_array_equal(a.saturated, b.saturated)
