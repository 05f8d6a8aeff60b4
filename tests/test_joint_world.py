"""The truth's joint elements and base translation (issue #14), against closed forms: Stribeck
breakaway and the LuGre steady state, the cable's spring and hysteresis, the drive's step
response, ripple period, DAC and current limit, the vibration torque on the imbalance; and the
ideal settings reproduce the plant as it was."""
import math

import numpy as np
import pytest

from gimbal_model.dynamics import friction_kernel, model_array
from gimbal_model.integrators import integrate_zoh
from gimbal_model.moving_base import moving_base_bias
from gimbal_model.params import GimbalParams
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.truth import TruthModel
from gimbal_sim import joint_world as jw
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.simulator import Simulator, SimulatorConfig

TRUTH = GimbalParams.from_urdf()
STRIBECK = jw.FrictionConfig(model='stribeck', coulomb_nm=(0.05, 0.06), static_nm=(0.08, 0.09),
                             stribeck_velocity_rad_s=(0.01, 0.02), viscous_nm_s_rad=(0.014, 0.012))
LUGRE = jw.FrictionConfig(model='lugre', coulomb_nm=(0.05, 0.06), static_nm=(0.08, 0.09),
                          stribeck_velocity_rad_s=(0.01, 0.02), viscous_nm_s_rad=(0.014, 0.012),
                          bristle_stiffness_nm_rad=(2000.0, 1500.0),
                          bristle_damping_nm_s_rad=(2.0, 1.5))


def _sweep(world, q0, v, n, h=5e-4, u=(0.0, 0.0)):
    """Move the joints at constant rates ``v`` for ``n`` substeps of ``h``, carrying the
    elements' memory; returns the joint torque at the end."""
    x = np.array([*q0, *v], dtype=float)
    for i in range(n):
        jw.begin_substep(world.state, i * h, x)
        x = x.copy()
        x[:2] += np.asarray(v) * h
        jw.end_substep(world.settings, world.state, (i + 1) * h, x, np.asarray(u, float))
    jw.begin_substep(world.state, n * h, x)
    return np.array(jw.joint_torque(world.settings, world.state, n * h, x[:2], x[2:],
                                    np.asarray(u, float))), x


def test_nominal_friction_is_the_urdf_model_bit_for_bit():
    world, m = jw.JointWorld(TRUTH), model_array(TRUTH)
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, qd, u = rng.normal(size=2), rng.normal(scale=0.3, size=2), rng.normal(size=2)
        got = jw.joint_torque(world.settings, world.state, 0.0, q, qd, u)
        fr = friction_kernel(m, qd, m[28])
        assert got[0] == u[0] - fr[0] and got[1] == u[1] - fr[1]


def test_stribeck_curve_breakaway_and_sliding_levels():
    w = jw.JointWorld(TRUTH, STRIBECK)
    for i, (fc, fs, vst, b) in enumerate(zip(STRIBECK.coulomb_nm, STRIBECK.static_nm,
                                             STRIBECK.stribeck_velocity_rad_s,
                                             STRIBECK.viscous_nm_s_rad)):
        assert jw.stribeck_level(w.settings, i, 0.0) == pytest.approx(fs, rel=1e-15)
        assert jw.stribeck_level(w.settings, i, 1.0) == pytest.approx(fc, rel=1e-12)
        v = vst  # g(v_st) = F_c + (F_s - F_c) / e
        assert jw.stribeck_level(w.settings, i, v) == pytest.approx(fc + (fs - fc) / math.e)
        qd = np.zeros(2)
        qd[i] = 0.5
        f = jw.friction_torque(w.settings, w.state, np.zeros(2), qd)[i]
        assert f == pytest.approx(fc + b * 0.5, rel=1e-9)   # tanh(100) = 1, exp(-2500) = 0


def test_lugre_steady_state_is_the_stribeck_curve_and_presliding_is_a_spring():
    for v in (0.002, 0.01, 0.05, -0.03):
        world = jw.JointWorld(TRUTH, LUGRE)
        tau, _ = _sweep(world, (0.0, 1.0), (v, v), n=4000)
        for i in range(2):
            g = jw.stribeck_level(world.settings, i, v)
            want = math.copysign(g, v) + LUGRE.viscous_nm_s_rad[i] * v
            assert -tau[i] == pytest.approx(want, rel=1e-6)
    # Presliding: a small displacement d from rest at zero rate: a spring of stiffness sigma0,
    # softening as z = (g/sigma0)(1 - exp(-sigma0 d / g)) = d (1 - sigma0 d / (2 F_s) + ...).
    world = jw.JointWorld(TRUTH, LUGRE)
    d = 1e-7
    f = jw.friction_torque(world.settings, world.state, np.array([d, d]), np.zeros(2))
    for i in range(2):
        s0, fs = LUGRE.bristle_stiffness_nm_rad[i], LUGRE.static_nm[i]
        assert f[i] == pytest.approx(s0 * d * (1 - s0 * d / (2 * fs)), rel=1e-5)


def test_lugre_breakaway_torque_on_a_slow_torque_ramp():
    """Azimuth on an upright static base (no gravity torque): a torque ramp of 0.05 N m/s
    sticks until about the static level, then the joint breaks away."""
    cfg = SimulatorConfig(rate_hz=1000.0, substeps=2, plant_backend='closed_form',
                          command_timeout_s=math.inf, friction=LUGRE)
    sim = Simulator(cfg, TRUTH)
    breakaway = None
    for k in range(3000):
        u = 0.05 * k * 1e-3
        sim.command([u, 0.0])
        sim.step()
        if breakaway is None and sim.x[2] > 0.01:
            breakaway = u
    assert breakaway == pytest.approx(LUGRE.static_nm[0], rel=0.10), breakaway
    assert breakaway > 1.3 * LUGRE.coulomb_nm[0]


def test_cable_spring_and_hysteresis_loop():
    cable = jw.CableConfig(stiffness_nm_rad=0.05, neutral_rad=0.1, hysteresis_nm=0.01,
                           hysteresis_angle_rad=0.01)
    world = jw.JointWorld(TRUTH, cable=cable)
    w = world.settings
    world.state[jw.S_Q0] = 0.3
    assert jw.cable_torque(w, world.state, 0.3) == pytest.approx(0.05 * 0.2)  # no motion yet
    _sweep(world, (0.0, 1.0), (0.5, 0.0), n=800)          # +0.2 rad: hysteresis saturated up
    up = jw.cable_torque(w, world.state, 0.2)
    assert up == pytest.approx(0.05 * 0.1 + 0.01, rel=1e-6)
    world.state[:] = 0.0
    _sweep(world, (0.5, 1.0), (-0.5, 0.0), n=400)          # down to 0.3 from above
    down = jw.cable_torque(w, world.state, 0.3)
    assert down == pytest.approx(0.05 * 0.2 - 0.01, abs=1e-9)   # the loop is 2 H wide


def test_drive_step_response_ripple_period_dac_and_current_limit():
    tau_s = 1e-3
    drive = jw.DriveConfig(current_loop_time_constant_s=tau_s, torque_constant_error=(0.05, -0.1),
                           ripple_amplitude_nm=(0.01, 0.02), ripple_periods_per_rev=(24.0, 36.0),
                           ripple_phase_rad=(0.3, 0.0), dac_bits=12, current_limit_nm=(1.0, 0.5))
    world = jw.JointWorld(TRUTH, jw.FrictionConfig(), drive=drive)
    w, s = world.settings, world.state
    u = np.array([0.4, 0.3])
    x = np.zeros(4)
    for k in range(6):  # 6 substeps of 0.5 ms: the lag's exact solution at each end
        jw.begin_substep(s, k * 5e-4, x)
        jw.end_substep(w, s, (k + 1) * 5e-4, x, u)
        step = 2 * 1.5 / 2 ** 12
        uq = step * np.floor(u / step + 0.5)
        np.testing.assert_allclose(s[jw.S_CURRENT:jw.S_CURRENT + 2],
                                   uq * (1 - math.exp(-(k + 1) * 5e-4 / tau_s)), rtol=1e-12)
    assert abs(jw.quantize_command(w, 0, 0.4) - 0.4) <= step / 2
    # Ripple: period 2 pi / n in the joint angle, amplitude A (no friction at rest, ideal lag
    # state at the command).
    s[jw.S_CURRENT:jw.S_CURRENT + 2] = [jw.quantize_command(w, i, 0.0) for i in range(2)]
    qs = np.linspace(0, 2 * math.pi / 24, 200)
    ripple = [jw.joint_torque(w, s, 3e-3, np.array([q, 0.0]), np.zeros(2), np.zeros(2))[0]
              for q in qs]
    assert ripple[0] == pytest.approx(ripple[-1], abs=1e-12)
    assert max(ripple) == pytest.approx(0.01, rel=1e-3)
    assert min(ripple) == pytest.approx(-0.01, rel=1e-3)
    # Current limit and torque-constant error on a settled large command.
    s[jw.S_CURRENT:jw.S_CURRENT + 2] = [1.4, 1.4]
    s[jw.S_T0] = -1.0
    tau = jw.joint_torque(w, s, 0.0, np.zeros(2), np.zeros(2), np.array([1.4, 1.4]))
    assert tau[0] == pytest.approx(1.0 * 1.05 + 0.01 * math.sin(0.3), rel=1e-9)
    assert tau[1] == pytest.approx(0.5 * 0.9, rel=1e-9)


def test_vibration_torque_on_a_static_gimbal_is_the_imbalance_cross_the_acceleration():
    """tau = z . (h x R^T a): ``moving_base_bias`` with an acceleration minus without is the
    torque the motors need against the vibration, ``m d x a`` of each link about its axis."""
    m = model_array(TRUTH)
    q = np.array([0.3, 0.7])
    a = np.array([0.0, 4.0, -3.0])
    rot = np.eye(3)
    zero = np.zeros(3)
    got = moving_base_bias(m, q, np.zeros(2), rot, zero, zero, a) - \
        moving_base_bias(m, q, np.zeros(2), rot, zero, zero, zero)
    from gimbal_model.kinematics import link_rotations
    r01, r02 = link_rotations(q)
    h1 = r01 @ TRUTH.links[0].first_moment_kgm
    h2 = r02 @ TRUTH.links[1].first_moment_kgm
    z0, z1 = np.array([0, 0, 1.0]), r01[:, 2]
    want = [z0 @ np.cross(h1 + h2, a), z1 @ np.cross(h2, a)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_vibration_has_its_rms_and_band_and_reaches_the_accelerometer():
    cfg = BaseMotionConfig(vibration_rms_m_s2=(4.9, 2.0, 0.0), vibration_band_hz=(10.0, 200.0))
    motion = BaseMotion(cfg)
    t = np.arange(0, 20.0, 2e-4)
    a = np.array([motion(ti).linear_acceleration_world_m_s2 for ti in t[::5]])
    rms = np.sqrt(np.mean(a ** 2, axis=0))
    np.testing.assert_allclose(rms, [4.9, 2.0, 0.0], rtol=0.05, atol=1e-12)
    freq = motion.kernel_args.vib_omega / (2 * math.pi)
    assert freq.min() >= 10.0 and freq.max() <= 200.0
    sim = Simulator(SimulatorConfig(base_motion=cfg, command_timeout_s=math.inf), TRUTH)
    base = sim.imu_due(0)
    (sample,) = sim.imu_ready(0)
    np.testing.assert_allclose(sample.specific_force_m_s2 - [0, 0, TRUTH.gravity_m_s2],
                               base.linear_acceleration_world_m_s2, atol=0.2)  # 1 mg noise


def test_coordinated_turn_keeps_the_specific_force_in_the_body_xz_plane():
    cfg = BaseMotionConfig(profile='aircraft', rms_rad=0.0, bank_rad=0.3)
    motion = BaseMotion(cfg, TRUTH.gravity_m_s2)
    base = motion(6.0)  # mid-manoeuvre
    r = base.rotation_world_from_base
    f_body = r.T @ (base.linear_acceleration_world_m_s2 + [0, 0, TRUTH.gravity_m_s2])
    assert abs(f_body[1]) < 1e-9 * TRUTH.gravity_m_s2
    assert np.linalg.norm(base.linear_acceleration_world_m_s2) > 0.5


@pytest.mark.parametrize('backend', ['closed_form', 'pinocchio'])
def test_ideal_world_reproduces_the_rigid_body_plant(backend):
    """Ideal friction, cable and drive: the same trajectory as the rigid-body plant with the
    URDF's friction inside (the plant as it was before the joint elements), to 1e-12."""
    shake = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                             phase_rad=(0.0, 1.0, 2.0))
    sim = Simulator(SimulatorConfig(plant_backend=backend, base_motion=shake,
                                    command_timeout_s=math.inf), TRUTH)
    f = GimbalPlant(PlantParams(TruthModel(TRUTH), BaseMotion(shake), TRUTH.effort_limit_nm))
    x = sim.x.copy()
    for k in range(300):
        u = np.array([0.3 * math.sin(0.05 * k), -0.2 * math.cos(0.03 * k)])
        sim.command(u)
        sim.step()
        x = integrate_zoh(f, k * 1e-3, x, u, 1e-3, 2)
        np.testing.assert_allclose(sim.x, x, rtol=0, atol=1e-12)


def test_bad_settings_are_rejected_with_the_reason():
    with pytest.raises(jw.JointWorldError, match='static_nm .* must be >= friction.coulomb_nm'):
        jw.FrictionConfig(model='stribeck', coulomb_nm=(0.05, 0.05), static_nm=(0.04, 0.06))
    with pytest.raises(jw.JointWorldError, match='one of'):
        jw.FrictionConfig(model='dahl')
    with pytest.raises(jw.JointWorldError, match='time_constant'):
        jw.DriveConfig(current_loop_time_constant_s=-1e-3)
    with pytest.raises(ValueError, match='vibration_band_hz'):
        BaseMotionConfig(vibration_rms_m_s2=(1.0, 0, 0), vibration_band_hz=(200.0, 10.0))
