"""Direct and hybrid LOS stabilization (los_stabilizer.payload_reference, issue #15 item 2):
the payload attitude, the base motion it implies, the rate loop's closed-loop response against
its transfer function, the modes' isolation, the live mode switch and the payload timeout."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gimbal_control.laws import make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_model.dynamics import ClosedFormDynamics
from gimbal_model.frames import GimbalFrames
from gimbal_model.jit import kernel
from gimbal_model.kinematics import camera_motion, los_vector
from gimbal_model.params import GimbalParams
from gimbal_ros.schema import ParameterValueError
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import ImuConfig
from gimbal_sim.payload_imu import PayloadImuConfig
from los_stabilizer.outer_loop import OuterLoop
from los_stabilizer.parameters import STABILIZER_SCHEMA, make_outer_loop
from los_stabilizer.payload_reference import (PayloadAttitude, PayloadReferenceError,
                                              payload_attitude_kernel, payload_base_motion,
                                              payload_reference_kernel,
                                              propagate_attitude_into, stabilization_mode)
from los_stabilizer.stabilization import StabilizerConfig, stabilized_reference_kernel

CAM = GimbalFrames.from_urdf().camera.rotation
LIMITS = (0.0, 2.9, 3.0, 50.0, 0.02, 0.1)   # el_lo, el_hi, max rate, max acc, damping, region


def test_rodrigues_step_is_the_exact_rotation():
    rng = np.random.default_rng(3)
    for _ in range(20):
        r0 = Rotation.random(random_state=rng).as_matrix()
        w, h = rng.normal(size=3) * 2.0, 1e-2 * rng.uniform(0.1, 5.0)
        r = r0.copy()
        kernel(propagate_attitude_into)(r, w[0], w[1], w[2], h)
        np.testing.assert_allclose(r, r0 @ Rotation.from_rotvec(w * h).as_matrix(), atol=1e-14)
    r = np.eye(3)
    kernel(propagate_attitude_into)(r, 1e-12, 0.0, 0.0, 1e-3)   # the series branch
    np.testing.assert_allclose(r, np.eye(3), atol=1e-15)


def test_hybrid_correction_decays_with_its_time_constant():
    """Without rate the attitude error to the reference decays as exp(-t / tau_h)
    (h = 1 ms, tau_h = 0.5 s: the discrete factor (1 - h / tau)^n)."""
    ref = np.eye(3)
    r = Rotation.from_rotvec([0.0, 0.01, 0.0]).as_matrix()
    step = kernel(payload_attitude_kernel)
    for _ in range(500):
        step(r, np.zeros(3), 1e-3, ref, 2.0)
    angle = Rotation.from_matrix(r).magnitude()
    assert angle == pytest.approx(0.01 * (1 - 2e-3) ** 500, rel=1e-4)
    assert angle == pytest.approx(0.01 * math.exp(-1.0), rel=2e-3)
    r = Rotation.from_rotvec([0.0, 0.01, 0.0]).as_matrix()   # direct: no correction
    step(r, np.zeros(3), 1e-3, ref, 0.0)
    assert Rotation.from_matrix(r).magnitude() == pytest.approx(0.01, rel=1e-12)


def test_payload_gyro_and_encoders_give_back_the_base_motion():
    """payload_base_motion inverts camera_motion: the base attitude and rate from the camera's
    attitude and rate and the joint state, at random poses."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        r_wb = Rotation.random(random_state=rng).as_matrix()
        w_b, q = rng.normal(size=3), np.array([rng.uniform(-3, 3), rng.uniform(0.1, 2.8)])
        qd = rng.normal(size=2)
        r_wc, w_c = kernel(camera_motion)(r_wb, w_b, q, qd, CAM)
        rot, omega = kernel(payload_base_motion)(r_wc, w_c, q, qd, CAM)
        np.testing.assert_allclose(rot, r_wb, atol=1e-13)
        np.testing.assert_allclose(omega, w_b, atol=1e-13)


def test_exact_payload_reference_is_the_indirect_one_without_base_acceleration():
    """With the true camera attitude and rate, the direct reference is the indirect formula on
    the true base motion, its angular-acceleration term left out."""
    rng = np.random.default_rng(9)
    for _ in range(10):
        r_wb = Rotation.random(random_state=rng).as_matrix()
        w_b, q = rng.normal(size=3) * 0.3, np.array([0.4, 1.1])
        qd = rng.normal(size=2) * 0.2
        u_w, ud, udd = los_vector([0.3, 1.2]), rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
        r_wc, w_c = kernel(camera_motion)(r_wb, w_b, q, qd, CAM)
        direct = kernel(payload_reference_kernel)(u_w, ud, udd, r_wc, w_c, q, qd, CAM, 0.4,
                                                  *LIMITS)
        indirect = kernel(stabilized_reference_kernel)(u_w, ud, udd, r_wb, w_b, np.zeros(3),
                                                       True, 0.4, *LIMITS)
        for a, b in zip(direct, indirect):
            np.testing.assert_allclose(a, b, atol=1e-12)


def test_stabilization_values_and_their_aliases():
    assert [stabilization_mode(v) for v in ('off', 'indirect', 'direct', 'hybrid', True, False)] \
        == ['off', 'indirect', 'direct', 'hybrid', 'indirect', 'off']
    with pytest.raises(PayloadReferenceError, match='one of off, indirect'):
        stabilization_mode('payload')
    with pytest.raises(PayloadReferenceError):
        stabilization_mode(1)          # an integer is not a bool alias
    p = STABILIZER_SCHEMA['stabilization']
    p.check(True)
    p.check('hybrid')
    with pytest.raises(ParameterValueError, match='true \\(= indirect\\)'):
        p.check('on')
    with pytest.raises(ParameterValueError):
        p.check(1)
    loop = make_outer_loop(dict(STABILIZER_SCHEMA.defaults, stabilization=False),
                           ((-6.0, 6.0), (0.0, 2.9)))
    assert loop.stabilization == 'off'
    with pytest.raises(ParameterValueError):
        make_outer_loop(dict(STABILIZER_SCHEMA.defaults, stabilization='bogus'),
                        ((-6.0, 6.0), (0.0, 2.9)))
    with pytest.raises(PayloadReferenceError, match='rotation'):
        PayloadAttitude(np.eye(3) * 2.0)


def _rate_loop_run(frequency_hz, rate_amplitude=0.5, b=0.5):
    """Direct mode, inverse dynamics with the exact inertia and no friction model, the truth
    with a viscous friction b (N m s/rad) only; the base yaws sinusoidally under a level LOS
    (the azimuth axis is then the cross-LOS pan axis). Returns (measured S, analytic S)."""
    from gimbal_loop.compiled_loop import simulate_los_hold
    from gimbal_loop.isolation import stabilization_ratio
    urdf = GimbalParams.from_urdf()
    truth = dataclasses.replace(urdf, joints=tuple(dataclasses.replace(
        j, coulomb_friction_nm=0.0, viscous_friction_nm_s_rad=b) for j in urdf.joints))
    nominal = dataclasses.replace(urdf, joints=tuple(dataclasses.replace(
        j, coulomb_friction_nm=0.0, viscous_friction_nm_s_rad=0.0) for j in urdf.joints))
    gains = load_gain_set('tuned')
    law = make_law('inverse_dynamics', nominal, gains)
    w = 2 * math.pi * frequency_hz
    motion_cfg = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.0, 0.0, rate_amplitude / w),
                                  frequency_hz=(frequency_hz,) * 3, phase_rad=(0.0, 0.0, 0.0))
    motion = BaseMotion(motion_cfg, truth.gravity_m_s2)
    target = np.array([0.3, math.pi / 2])
    u_w = los_vector(target)
    # Start inertially still: the joints counter-rotate the base's initial yaw rate.
    x0 = np.array([target[0], target[1], -rate_amplitude, 0.0])
    settle, measure = 1.0, max(2.0, 8.0 / frequency_hz)
    run = simulate_los_hold(truth, law, motion, ImuModel(ImuConfig(), truth.gravity_m_s2),
                            StabilizerConfig(), u_w, np.zeros(3), np.zeros(3), settle + measure,
                            stabilize='direct', x0=x0, initial_azimuth_rad=target[0],
                            payload_imu=PayloadImuConfig(enabled=True, grade='ideal'))
    dt = run.t_s[1] - run.t_s[0]
    keep = run.t_s >= settle
    los_rate = np.gradient(run.los_error_vector, dt, axis=0)[keep]
    base_rate = np.array([motion(float(t)).angular_velocity_base_rad_s for t in run.t_s[keep]])
    measured = stabilization_ratio(run.t_s[keep], los_rate, base_rate, frequency_hz)
    j_az = ClosedFormDynamics(truth).mass_matrix(target)[0, 0]
    kp, kd, ki = (float(v[0]) for v in (gains.inverse_dynamics.kp, gains.inverse_dynamics.kd,
                                        gains.inverse_dynamics.ki))
    s = 1j * w
    analytic = abs(b * s ** 2 / (j_az * s ** 3 + (j_az * kd + b) * s ** 2 + j_az * kp * s
                                 + j_az * ki))
    assert not np.any(run.saturated)
    return measured, analytic


@pytest.mark.slow
@pytest.mark.parametrize('frequency_hz', [0.5, 2.0, 8.0])
def test_rate_loop_response_matches_its_transfer_function(frequency_hz):
    """The docstring's S(s) = b s^2 / (J s^3 + (J K_D + b) s^2 + J K_P s + J K_I): the base
    rate reaches the LOS only through the friction the model lacks, attenuated by the law's
    PID acting on the payload gyro's errors. Within 0.5 dB (the 'ideal' payload gyro's noise
    and the elevation coupling are the rest; measured 0.03-0.17 dB). Indirect stabilization,
    whose reference feeds the base's acceleration forward, is 28 dB above direct at 1 Hz on
    yaw (the isolation table), so a wrong mode or sign cannot pass."""
    measured, analytic = _rate_loop_run(frequency_hz)
    db = 20 * math.log10(measured / analytic)
    print(f'{frequency_hz} Hz: S measured {20 * math.log10(measured):.2f} dB, '
          f'analytic {20 * math.log10(analytic):.2f} dB')
    assert abs(db) < 0.5


def _shake_loop(stabilization, **cfg):
    """A Python closed loop of the standard shake (ideal world, robust law), its outer loop."""
    from gimbal_loop.experiments import LOS_TARGET, STANDARD_SHAKE, plant_and_model
    from los_stabilizer.stabilization import LosStabilizer, world_target_derivatives
    truth, nominal = plant_and_model()
    scfg = StabilizerConfig(**cfg)
    base0 = BaseMotion(STANDARD_SHAKE, truth.gravity_m_s2)(0.0)
    u_w, ud, udd = world_target_derivatives(np.array(LOS_TARGET), np.zeros(2), np.zeros(2))
    q0, qd0, _ = LosStabilizer(scfg, LOS_TARGET[0]).reference(
        u_w, ud, udd, base0.rotation_world_from_base, base0.angular_velocity_base_rad_s, 0.0)
    outer = OuterLoop(scfg, stabilization=stabilization)
    outer.initialize(0.0, q0, base0.rotation_world_from_base)
    return truth, nominal, outer, np.concatenate((q0, qd0))


def _switching_run(schedule, transition_s):
    """The standard shake through the Python loop, the mode switched at the scheduled steps;
    (torques, LOS errors, the modes run) per step."""
    from gimbal_loop.closed_loop import simulate
    from gimbal_loop.experiments import STANDARD_SHAKE
    truth, nominal, outer, x0 = _shake_loop(schedule[0][1], mode_transition_s=transition_s)
    modes = []

    def hook(k, t, x, out):
        modes.append(outer.active_mode)
        for step, mode in schedule:
            if k + 1 == step:
                outer.stabilization = mode

    law = make_law('robust', nominal, load_gain_set('tuned'))
    run = simulate(truth, law, outer, 3.2, x0=x0, base_motion=STANDARD_SHAKE,
                   plant_backend='closed_form', step_hook=hook,
                   payload_imu=PayloadImuConfig(enabled=True, grade='ideal'))
    return run.torque_nm, run.los_error_rad, modes


SCHEDULE = [(0, 'indirect'), (600, 'direct'), (1200, 'hybrid'), (1800, 'off'),
            (2400, 'indirect'), (2800, 'hybrid')]


def _switch_jumps(tau, schedule, w=10):
    """The change of the torque's 10 ms mean across each switch (N m, the larger axis): the
    mean over the w steps from the switch minus the mean over the w steps before it."""
    c = np.cumsum(np.vstack([np.zeros(2), tau]), axis=0)
    mean = (c[w:] - c[:-w]) / w                  # mean[i]: steps i .. i + w - 1
    return [float(np.abs(mean[s] - mean[s - w]).max()) for s, _ in schedule[1:]]


@pytest.mark.slow
def test_live_mode_switches_are_bumpless():
    """Each switch blends the references over 0.2 s (stabilization_transition_s): the torque's
    10 ms mean moves by under 0.05 N m (3 % of the limit) across every switch; without the
    blend (1 ms) a switch between off and indirect, whose references differ by the base's
    attitude, jumps by over 1 N m. The torque stays within its limit and the LOS error is
    bounded in every stabilized mode (off leaves the LOS to the base)."""
    tau, los, modes = _switching_run(SCHEDULE, 0.2)
    assert [modes[s] for s, _ in SCHEDULE] == [m for _, m in SCHEDULE]
    jumps = _switch_jumps(tau, SCHEDULE)
    print('10 ms torque mean change at each switch (N m):', np.round(jumps, 4))
    assert max(jumps) < 0.05
    assert np.all(np.abs(tau) < 1.5)
    assert los[:1800].max() < 1e-3
    assert los[3000:].max() < 1e-3              # hybrid again, after the off segment's 60 mrad
    tau_jump, _, _ = _switching_run(SCHEDULE, 1e-3)
    assert max(_switch_jumps(tau_jump, SCHEDULE)) > 1.0


def test_payload_mode_without_payload_samples_runs_indirect_and_comes_back():
    """direct with no payload sample: indirect; samples: direct (aligned: the reference does
    not jump); samples stop for longer than payload_timeout_s: indirect again."""
    _, _, outer, x0 = _shake_loop('direct', payload_timeout_s=0.005, mode_transition_s=1e-3)
    from gimbal_loop.experiments import STANDARD_SHAKE
    motion = BaseMotion(STANDARD_SHAKE)
    q = x0[:2].copy()
    refs, modes = [], []
    for k in range(40):
        t = k * 1e-3
        base = motion(t)
        rot, w = base.rotation_world_from_base, base.angular_velocity_base_rad_s
        payload = None
        if 10 <= k < 20:
            _, w_c = kernel(camera_motion)(rot, w, q, np.zeros(2), CAM)
            payload = (w_c, q, np.zeros(2))
        refs.append(outer.step(t, rot, w, payload)[0])
        modes.append(outer.active_mode)
    assert modes[:10] == ['indirect'] * 10
    assert modes[10:25] == ['direct'] * 15          # held up to 5 ms after the last sample
    assert modes[25:] == ['indirect'] * 15
    jumps = np.abs(np.diff(np.array(refs), axis=0)).max(axis=1)
    assert jumps.max() < 1e-3                        # rad per ms: the base rates of the shake
