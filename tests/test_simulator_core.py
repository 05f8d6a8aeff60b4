"""The simulator core without ROS (gimbal_sim.simulator and its models): analytic expectations,
explicit tolerances; ``-m "not dds"`` runs them."""
import math

import numpy as np
import pytest

from gimbal_model.params import GimbalParams
from gimbal_sim.recorder_window import RecorderWindow
from gimbal_sim.simulator import (PinocchioPlant, Simulator, SimulatorConfig,
                                  SimulatorConfigError, make_plant)
from gimbal_sim.step_accounting import StepAccounting, TimerSlots, timer_next_due_s


def test_base_motion_memo_returns_the_same_state_as_a_fresh_evaluation():
    """The memo (keyed by t to 1 ns) must not change any value, and must be bounded."""
    from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
    cfg = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.04, 0.03),
                           frequency_hz=(1.0, 2.0, 3.0), phase_rad=(0.0, 1.0, 2.0))
    memo, fresh = BaseMotion(cfg), BaseMotion(cfg)
    dt = 1e-3
    for k in range(50):
        for t in (k * dt, k * dt + 0.25 * dt, k * dt + 0.5 * dt, (k * dt + 0.5 * dt) + 0.5 * dt):
            a = memo(t)
            fresh._memo.clear()
            b = fresh(t)
            np.testing.assert_allclose(a.rotation_world_from_base, b.rotation_world_from_base,
                                       atol=1e-12)
            np.testing.assert_allclose(a.angular_velocity_base_rad_s,
                                       b.angular_velocity_base_rad_s, atol=1e-12)
            np.testing.assert_allclose(a.angular_acceleration_base_rad_s2,
                                       b.angular_acceleration_base_rad_s2, atol=1e-9)
    assert len(memo._memo) <= 8
    assert memo(0.3) is memo(0.1 + 0.2)  # 0.30000000000000004: same instant to 1 ns


@pytest.mark.parametrize('profile', ['sinusoid', 'shake', 'random_swing', 'aircraft'])
def test_base_motion_rate_and_acceleration_are_exact_derivatives(profile):
    """``omega_B`` equals vee(R^T dR/dt) and ``omega_dot_B`` the derivative of ``omega_B``
    (central differences, h = 1e-5 s), for every profile."""
    from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
    cfg = BaseMotionConfig(profile=profile, amplitude_rad=(0.05, 0.04, 0.03),
                           frequency_hz=(1.0, 2.0, 3.0), phase_rad=(0.0, 1.0, 2.0),
                           start_s=0.5, stop_s=3.0, ramp_s=0.5, rms_rad=0.03,
                           bandwidth_hz=2.0, maneuver_start_s=1.0, maneuver_duration_s=2.0,
                           bank_rad=0.3, heading_change_rad=0.5, seed=3)
    motion, h = BaseMotion(cfg), 1e-5
    for t in np.linspace(0.2, 3.8, 37) + 0.0137:  # off the C2 window edges (FD is O(h) there)
        b, bp, bm = motion(t), motion(t + h), motion(t - h)
        r_dot = (bp.rotation_world_from_base - bm.rotation_world_from_base) / (2 * h)
        w_hat = b.rotation_world_from_base.T @ r_dot
        np.testing.assert_allclose([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]],
                                   b.angular_velocity_base_rad_s, atol=1e-7)
        np.testing.assert_allclose(
            (bp.angular_velocity_base_rad_s - bm.angular_velocity_base_rad_s) / (2 * h),
            b.angular_acceleration_base_rad_s2, atol=1e-5)


def test_encoder_model_quantizes_and_estimates_the_rate():
    """Core: ideal passthrough; angle error <= LSB/2; rate of a constant-rate ramp within
    LSB/dt of the truth (raw) and within 2 % once filtered; bad settings rejected."""
    from gimbal_sim.encoder import Encoder, EncoderConfig, EncoderConfigError
    ideal = Encoder(EncoderConfig())
    q, qd = ideal.measure([0.123456789, -1.0], [0.5, 0.25], 1e-3)
    assert q.tolist() == [0.123456789, -1.0] and qd.tolist() == [0.5, 0.25]
    cfg = EncoderConfig(resolution_bits=16, velocity_filter_tau_s=0.02)
    lsb, dt, rate = cfg.lsb_rad, 1e-3, np.array([0.3, -0.1])
    assert lsb == pytest.approx(2 * math.pi / 65536)
    raw, filt = Encoder(EncoderConfig(16, 0.0)), Encoder(cfg)
    for k in range(2000):
        q_true = np.array([0.2, 1.1]) + rate * k * dt
        qm, v_raw = raw.measure(q_true, rate, dt)
        _, v_f = filt.measure(q_true, rate, dt)
        assert np.all(np.abs(qm - q_true) <= lsb / 2 + 1e-15)
        assert np.allclose(np.round(qm / lsb) * lsb, qm)
        if k > 0:
            assert np.all(np.abs(v_raw - rate) <= lsb / dt + 1e-12)
    np.testing.assert_allclose(v_f, rate, rtol=0.02)
    for bad in ({'resolution_bits': -1}, {'resolution_bits': 40},
                {'velocity_filter_tau_s': -1.0}, {'velocity_filter_tau_s': math.nan}):
        with pytest.raises(EncoderConfigError):
            EncoderConfig(**bad)


@pytest.fixture(scope='module')
def params():
    return GimbalParams.from_urdf()


def test_command_hold_clip_and_timeout(params):
    """The torque is held from its arrival, clipped at the URDF effort limit, and zero once
    older than command_timeout_s of sim time (the first timed-out step says so, once)."""
    sim = Simulator(SimulatorConfig(command_timeout_s=0.0105), params)
    limit = np.asarray(params.effort_limit_nm)
    assert sim.held_torque(0.0) == (pytest.approx(np.zeros(2)), False)  # no command yet
    sim.command([10.0, -0.5])
    for _ in range(10):
        events = sim.step()
        np.testing.assert_array_equal(events.torque_nm, [limit[0], -0.5])
        assert not events.command_timed_out
    events = sim.step()  # t = 0.010: still within 10.5 ms
    assert not events.command_timed_out
    events = sim.step()  # t = 0.011: timed out
    assert events.command_timed_out and not np.any(events.torque_nm)
    assert not sim.step().command_timed_out  # reported once
    assert sim.command([0.1, 0.1]) is True   # commands are back
    np.testing.assert_array_equal(sim.step().torque_nm, [0.1, 0.1])


def test_divergence_holds_the_angles_at_rest(params):
    class Exploding:
        def step(self, t, x, u, dt, substeps):
            return np.full(4, np.nan)
    sim = Simulator(SimulatorConfig(initial_position_rad=(0.2, 1.0),
                                    initial_velocity_rad_s=(1.0, 2.0)), params)
    sim.plant = Exploding()
    events = sim.step()
    assert events.diverged
    np.testing.assert_array_equal(sim.x, [0.2, 1.0, 0.0, 0.0])


def test_both_plant_backends_give_the_same_motion(params):
    """Zero torque from rest under gravity and friction (the URDF imbalance swings the
    elevation), a shaking base: the closed-form and Pinocchio plants agree to 1e-10 after
    0.2 s."""
    from gimbal_sim.base_motion import BaseMotionConfig
    shake = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05))
    runs = {}
    for backend in ('closed_form', 'pinocchio'):
        sim = Simulator(SimulatorConfig(initial_position_rad=(0.3, 0.7), plant_backend=backend,
                                        base_motion=shake), params)
        for _ in range(200):
            sim.command([0.0, 0.0])
            sim.step()
        runs[backend] = sim.x
    np.testing.assert_allclose(runs['closed_form'], runs['pinocchio'], rtol=0, atol=1e-10)
    assert np.abs(runs['pinocchio'][2:]).max() > 1e-3  # it moved


def test_make_plant_builds_only_the_backend_asked_for(params):
    from gimbal_sim.compiled_plant import CompiledPlant
    assert isinstance(make_plant('closed_form', params, None), CompiledPlant)
    assert isinstance(make_plant('pinocchio', params, None), PinocchioPlant)
    with pytest.raises(SimulatorConfigError, match='closed_form, pinocchio|one of'):
        make_plant('mujoco', params, None)


@pytest.mark.parametrize('bad, match', [
    ({'plant_backend': 'mujoco'}, 'plant_backend'),
    ({'initial_position_rad': (0.0,)}, 'need 2 values'),
    ({'rate_hz': 1000.0, 'substeps': 0}, 'substeps'),
])
def test_simulator_config_rejects_bad_settings(bad, match):
    with pytest.raises(SimulatorConfigError, match=match):
        SimulatorConfig(**bad)


def test_imu_must_divide_the_step_rate():
    from gimbal_sim.imu_config import ImuConfig
    with pytest.raises(SimulatorConfigError, match='must divide'):
        SimulatorConfig(rate_hz=1000.0, imu=ImuConfig(rate_hz=300.0))
    assert SimulatorConfig(rate_hz=1000.0, imu=ImuConfig(rate_hz=250.0)).imu_decimation == 4


@pytest.mark.parametrize('rate', [300.0, 2000.0, -250.0, float('nan'), float('inf')])
def test_the_monitoring_rate_must_divide_the_step_rate(rate):
    with pytest.raises(SimulatorConfigError, match=r'monitor_rate_hz .* must divide rate_hz'):
        SimulatorConfig(rate_hz=1000.0, monitor_rate_hz=rate)
    for good in (0.0, 1000.0, 250.0, 0.5):
        assert SimulatorConfig(rate_hz=1000.0, monitor_rate_hz=good).monitor_rate_hz == good


def test_imu_is_sampled_at_its_own_rate(params):
    from gimbal_sim.imu_config import ImuConfig
    sim = Simulator(SimulatorConfig(imu=ImuConfig(rate_hz=250.0)), params)
    due = [k for k in range(12) if sim.imu_due(k) is not None]
    assert due == [0, 4, 8]
    assert [s.t_s for s in sim.imu_ready(11)] == pytest.approx([0.0, 0.004, 0.008])


def test_step_accounting_counts_late_and_stale_once():
    acc = StepAccounting(max_invalid_fraction=0.25)
    acc.count_step(stale=True)
    acc.count_lateness(-1e-4)           # stale only
    acc.count_step(stale=True)
    acc.count_lateness(2e-4)            # late and stale: one invalid step
    acc.count_step(stale=False)
    acc.count_lateness(3e-3, missed=2)  # late, and two skipped slots
    assert (acc.stale_steps, acc.overruns, acc.invalid_steps) == (2, 4, 5)
    assert acc.validity(20) == (True, 0.25)
    assert acc.validity(19)[0] is False
    assert StepAccounting(lockstep=True).validity(10) == (None, 0.0)


def test_a_run_is_called_invalid_only_once_the_rest_cannot_save_it():
    acc = StepAccounting(max_invalid_fraction=0.001)
    for _ in range(30):                 # a late start-up burst
        acc.count_step(stale=False)
        acc.count_lateness(1e-4)
    assert acc.validity(450)[0] is False                      # over the limit so far
    assert not acc.invalid_whatever_follows(450, 60000)            # 30 of 60 allowed
    assert acc.invalid_whatever_follows(450, 29999)                # 30 > 29.999
    assert acc.invalid_whatever_follows(450)                 # no planned end: so far counts
    assert not StepAccounting(lockstep=True).invalid_whatever_follows(450)


@pytest.mark.parametrize('duration_s, steps, finished, level, start', [
    (60.0, 450, False, 'WARN', 'real time at risk'),      # 30 late of the 60 the run allows
    (20.0, 450, False, 'ERROR', 'real time not held'),    # 30 late, 20 allowed: certain
    (0.0, 450, False, 'ERROR', 'real time not held'),     # no planned end
    (60.0, 20000, True, 'ERROR', 'done; real time not held'),   # ended over the limit
    (60.0, 60000, True, 'OK', 'done; running'),                 # ended within it
])
def test_plant_status_says_error_only_when_the_run_cannot_end_valid(duration_s, steps, finished,
                                                                    level, start):
    from types import SimpleNamespace

    from gimbal_ros.diagnostics import ERROR, OK, WARN, RollingStats
    from gimbal_sim.sim_diagnostics import plant_status
    acc = StepAccounting(max_invalid_fraction=0.001)
    acc.invalid_steps = acc.overruns = 30
    node = SimpleNamespace(
        sim=SimpleNamespace(k=steps, t_s=steps * 1e-3, dt=1e-3, command_timed_out=False),
        accounting=acc, window=RecorderWindow(100, 1.0), step_period=RollingStats(10),
        finished=finished, values={'mode': 'realtime', 'world': 'ideal', 'duration_s': duration_s})
    got_level, message, values = plant_status(node, steps * 1e-3)
    assert got_level == {'OK': OK, 'WARN': WARN, 'ERROR': ERROR}[level], message
    assert message.startswith(start), message
    assert values['valid_realtime'] == ('true' if 30 / steps <= 0.001 else 'false')


def test_timer_slots_follow_the_timers_own_schedule():
    slots = TimerSlots(period_s=1e-3, due_s=1e-3)
    assert slots.tick(2e-3) == (pytest.approx(1e-3), 0)    # on time
    # dispatched 1.5 periods late: rcl skipped the 3 ms slot, the next call is due at 4 ms
    assert slots.tick(4e-3) == (pytest.approx(2e-3), 1)
    # after the skip the timer is on its schedule again: nothing more is skipped
    assert slots.tick(5e-3) == (pytest.approx(4e-3), 0)
    assert slots.tick(5.9995e-3) == (pytest.approx(5e-3), 0)   # reading jitter rounds away
    assert slots.tick(10e-3) == (pytest.approx(5.9995e-3), 3)


def test_timer_next_due_takes_the_tightest_clock_bracket():
    """due = t_0 + r + (t_1 - t_0)/2 of the tightest of the readings: a reading preempted
    inside its bracket does not shift the due time."""
    def scripted(times_s, lefts_ns):
        times, lefts = iter(times_s), iter(lefts_ns)
        return (lambda: next(times)), (lambda: next(lefts))
    # rcl read its clock at 10.000_200 s with the next call due at 10.001 s (800 µs left).
    # First reading preempted for 300 µs before rcl's read, second 2 µs wide: the second wins.
    clock, left = scripted([9.9999, 10.0002, 10.000199, 10.000201], [800_000, 800_000])
    assert timer_next_due_s(left, clock) == pytest.approx(10.001, abs=1.1e-6)
    # A tight first reading is taken at once (nothing more is read from the clock).
    clock, left = scripted([1.0, 1.000004], [None])  # a cancelled timer: 0 left
    assert timer_next_due_s(left, clock) == pytest.approx(1.000002, abs=1e-12)
    # All wide: the tightest of the three, error at most half its width.
    clock, left = scripted([0.0, 1e-3, 1e-3, 1.5e-3, 1.5e-3, 2.4e-3], [5e6, 4e6, 3e6])
    assert timer_next_due_s(left, clock) == pytest.approx(1e-3 + 4e-3 + 0.25e-3)
    with pytest.raises(ValueError, match='tries'):
        timer_next_due_s(left, clock, tries=0)


def test_recorder_window_blocks_resumes_and_gives_up():
    w = RecorderWindow(window_steps=10, timeout_s=5.0)
    assert w.supervise(True, 0.0) == 'appeared'
    assert w.may_step(9, 0.0)             # 9 - (-1) = 10 steps ahead: within the window
    w.progress(0)
    assert w.may_step(10, 0.1) and not w.may_step(11, 0.2)
    assert w.blocked and w.waits == 1
    assert not w.may_step(11, 0.3) and w.waits == 1   # one wait, however many tries
    assert w.progress(1) is True and w.may_step(11, 0.4) and not w.blocked
    assert not w.may_step(12 + 10, 1.0)
    assert w.supervise(True, 2.5) == 'waiting'
    assert w.supervise(True, 6.5) == 'timeout' and w.given_up and w.timeouts == 1
    assert w.may_step(1000, 7.0)          # a given-up recorder is not waited for again
    w.progress(500)
    assert not w.present
    gone = RecorderWindow(window_steps=1)
    gone.supervise(True, 0.0)
    assert not gone.may_step(5, 0.0)
    assert gone.supervise(False, 0.5) == 'gone' and gone.may_step(5, 0.6)
