"""Closed-form dynamics (section 4) against its own invariants, Pinocchio and the regressor."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from gimbal_model.base_state import BaseState
from gimbal_model.dynamics import (ClosedFormDynamics, N_PARAMETERS, gravity_in_base,
                                   parameter_vector, regressor)
from gimbal_model.errors import InvalidParameterError
from gimbal_model.integrators import integrate_zoh
from gimbal_model.kinematics import rot_x, rot_z
from gimbal_model.params import GimbalParams, load_params
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.truth import TruthModel


@pytest.fixture(scope='module')
def params():
    return GimbalParams.from_urdf()


def skewed_params(base):
    """A variant with full (rotated) inertia tensors and 3-D imbalance: exercises every term."""
    rot = rot_z(0.4) @ rot_x(-0.7)
    p = base
    for i, com in enumerate(([0.003, -0.002, 0.004], [0.002, 0.001, -0.005])):
        link = p.links[i]
        p = p.with_link(i, com_m=com, inertia_com_kgm2=rot @ link.inertia_com_kgm2 @ rot.T)
    return p


@pytest.fixture(scope='module', params=['urdf', 'skewed'])
def any_params(request, params):
    return params if request.param == 'urdf' else skewed_params(params)


def random_states(rng, n):
    return [(rng.uniform(-math.pi, math.pi, 2), rng.uniform(-3, 3, 2)) for _ in range(n)]


def test_paper_mass_matrix_for_diagonal_balanced_link(params):
    """With no imbalance, D(q) is the paper's expression in the I1, I2 entries."""
    p = params.balanced()
    cf = ClosedFormDynamics(p)
    i1, i2 = np.diag(p.links[0].inertia_com_kgm2), np.diag(p.links[1].inertia_com_kgm2)
    assert tuple(i1) == (0.065, 0.069, 0.07) and tuple(i2) == (0.018, 0.024, 0.025)
    for t2 in np.linspace(-3, 3, 13):
        expected = np.diag([i1[1] + i2[0] * math.sin(t2) ** 2 + i2[2] * math.cos(t2) ** 2,
                            i2[1]])
        np.testing.assert_allclose(cf.mass_matrix([0.7, t2]), expected, atol=1e-15)
        # The paper's C (its index typos corrected): D11' = (I2_11 - I2_33) sin(2 q2).
        qd = np.array([0.9, -1.4])
        k = 0.5 * (i2[0] - i2[2]) * math.sin(2 * t2)
        np.testing.assert_allclose(cf.coriolis_matrix([0.7, t2], qd),
                                   [[k * qd[1], k * qd[0]], [-k * qd[0], 0.0]], atol=1e-15)


def test_mass_matrix_symmetric_positive_definite(any_params, rng):
    cf = ClosedFormDynamics(any_params)
    for q, _ in random_states(rng, 300):
        d = cf.mass_matrix(q)
        np.testing.assert_array_equal(d, d.T)
        assert np.linalg.eigvalsh(d)[0] > 0


def test_d_dot_minus_2c_is_skew_symmetric(any_params, rng):
    cf = ClosedFormDynamics(any_params)
    h = 1e-6
    for q, qd in random_states(rng, 300):
        d_dot = cf.mass_matrix_dot(q, qd)
        d_dot_fd = (cf.mass_matrix(q + h * qd) - cf.mass_matrix(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(d_dot, d_dot_fd, atol=1e-9)
        n = d_dot - 2 * cf.coriolis_matrix(q, qd)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-9)


def test_closed_form_matches_pinocchio_on_static_base(any_params, rng):
    cf, truth = ClosedFormDynamics(any_params), TruthModel(any_params)
    for q, qd in random_states(rng, 200):
        np.testing.assert_allclose(cf.mass_matrix(q), truth.mass_matrix(q), atol=1e-9, rtol=0)
        np.testing.assert_allclose(cf.coriolis_matrix(q, qd) @ qd, truth.coriolis_torque(q, qd),
                                   atol=1e-9, rtol=0)
        np.testing.assert_allclose(cf.gravity_torque(q), truth.gravity_torque(q), atol=1e-9,
                                   rtol=0)


def test_gravity_for_tilted_base_matches_pinocchio(any_params, rng):
    cf, truth = ClosedFormDynamics(any_params), TruthModel(any_params)
    for q, _ in random_states(rng, 100):
        r_wb = rot_z(rng.uniform(-3, 3)) @ rot_x(rng.uniform(-0.5, 0.5))
        gb = gravity_in_base(any_params.gravity_m_s2, r_wb)
        np.testing.assert_allclose(cf.gravity_torque(q, gb), truth.gravity_torque(q, r_wb),
                                   atol=1e-9, rtol=0)


def test_regressor_times_parameters_is_the_closed_form(any_params, rng):
    cf = ClosedFormDynamics(any_params)
    pi = parameter_vector(any_params)
    assert pi.shape == (N_PARAMETERS,)
    out = np.empty((2, N_PARAMETERS))
    for q, qd in random_states(rng, 300):
        v, a = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        y = regressor(q, qd, v, a, cf.gravity_base, any_params.friction_smoothing_rad_s, out=out)
        np.testing.assert_allclose(y @ pi, cf.regressor_torque(q, qd, v, a), atol=1e-10, rtol=0)


def test_unforced_frictionless_energy_is_conserved(params):
    """10 s at the simulator's step (1 kHz, 2 RK4 substeps): relative energy drift < 1e-6."""
    p = params.frictionless()
    cf = ClosedFormDynamics(p)
    plant = GimbalPlant(PlantParams(TruthModel(p), None, p.effort_limit_nm))
    x = np.array([0.3, 1.0, 1.5, -0.8])
    energy = lambda x: cf.kinetic_energy(x[:2], x[2:]) + cf.potential_energy(x[:2])  # noqa: E731
    e0 = energy(x)
    kinetic0 = cf.kinetic_energy(x[:2], x[2:])
    dt, worst = 1e-3, 0.0
    for k in range(10000):
        x = integrate_zoh(plant, k * dt, x, np.zeros(2), dt, substeps=2)
        worst = max(worst, abs(energy(x) - e0))
    # Relative to the kinetic energy (the potential's zero is arbitrary).
    assert worst / kinetic0 < 1e-6


def yaw_motion(amplitude, freq_hz):
    """Base yawing about the azimuth axis: psi = A cos(2 pi f t) (so psi_dot(0) = 0)."""
    w = 2 * math.pi * freq_hz

    def motion(t):
        psi = amplitude * math.cos(w * t)
        rate = -amplitude * w * math.sin(w * t)
        acc = -amplitude * w * w * math.cos(w * t)
        return BaseState(rot_z(psi), np.array([0, 0, rate]), np.array([0, 0, acc]), np.zeros(3))
    return motion, (lambda t: amplitude * math.cos(w * t))


def test_balanced_gimbal_keeps_inertial_heading_on_yawing_base(params):
    p = params.frictionless().balanced()
    motion, psi = yaw_motion(0.3, 1.0)
    plant = GimbalPlant(PlantParams(TruthModel(p), motion, p.effort_limit_nm))
    x = np.array([0.2, 1.1, 0.0, 0.0])
    heading0 = x[0] + psi(0.0)
    dt, worst = 1e-3, 0.0
    for k in range(5000):
        x = integrate_zoh(plant, k * dt, x, np.zeros(2), dt, substeps=2)
        worst = max(worst, abs(x[0] + psi((k + 1) * dt) - heading0))
    assert worst < 1e-6
    assert abs(x[1] - 1.1) < 1e-6


def test_friction_drags_gimbal_along_yawing_base(params):
    motion, psi = yaw_motion(0.3, 1.0)
    p = params.balanced()
    plant = GimbalPlant(PlantParams(TruthModel(p), motion, p.effort_limit_nm))
    x = np.array([0.2, 1.1, 0.0, 0.0])
    excursion = 0.0
    for k in range(2000):
        x = integrate_zoh(plant, k * 1e-3, x, np.zeros(2), 1e-3, substeps=2)
        excursion = max(excursion, abs(x[0] + psi((k + 1) * 1e-3) - 0.2 - 0.3))
    assert excursion > 1e-3


@pytest.mark.parametrize('change, match', [
    (dict(index=0, mass_kg=-1.0), 'mass_kg'),
    (dict(index=1, inertia_com_kgm2=np.diag([0.01, 0.02, -0.01])), 'positive definite'),
    (dict(index=1, inertia_com_kgm2=np.diag([0.01, 0.01, 0.05])), 'triangle'),
    (dict(index=0, com_m=[0.0, np.nan, 0.0]), 'finite'),
])
def test_invalid_link_parameters_raise(params, change, match):
    index = change.pop('index')
    with pytest.raises(InvalidParameterError, match=match):
        params.with_link(index, **change)


def test_invalid_joint_parameters_raise(params):
    with pytest.raises(InvalidParameterError, match='coulomb'):
        params.with_joint(0, coulomb_friction_nm=-0.1)
    with pytest.raises(InvalidParameterError, match='lower_rad'):
        params.with_joint(1, lower_rad=3.0, upper_rad=1.0)


def test_urdf_round_trip_and_yaml_overrides(params, tmp_path):
    again = GimbalParams.from_urdf(params.to_urdf())
    np.testing.assert_allclose(parameter_vector(again), parameter_vector(params), atol=0)
    cfg = tmp_path / 'variant.yaml'
    cfg.write_text('inertia_scale: 1.3\njoints:\n  azimuth: {coulomb_friction_nm: 0.1}\n'
                   'links:\n  elevation_link: {com_m: [0, 0, 0]}\n')
    variant = load_params(str(cfg))
    assert variant.joints[0].coulomb_friction_nm == 0.1
    assert variant.links[0].mass_kg == pytest.approx(1.3 * params.links[0].mass_kg)
    np.testing.assert_array_equal(variant.links[1].com_m, 0.0)


@pytest.mark.parametrize('text, reason', [
    ('links:\n  elevation_link: {mass: 1.0}\n', 'unknown keys'),
    ('joints:\n  azimuth: {viscous_friction_nm_s_rad: -1}\n', 'viscous'),
    ('joints:\n  azimuth: {friction: 0.1}\n', r"unknown keys \['friction'\] for joint azimuth"),
    ('links:\n  camera_link: {mass_kg: 1.0}\n', "unknown link 'camera_link'; links are"),
    ('joints:\n  roll: {coulomb_friction_nm: 0.1}\n', "unknown joint 'roll'; joints are"),
    ('masses: 2\n', r"unknown parameter keys \['masses'\]"),
])
def test_a_bad_yaml_override_is_rejected_with_the_reason(tmp_path, text, reason):
    cfg = tmp_path / 'variant.yaml'
    cfg.write_text(text)
    with pytest.raises(InvalidParameterError, match=reason):
        load_params(str(cfg))


def test_model_package_imports_no_rclpy():
    code = ('import sys, gimbal_model, gimbal_model.kinematics, gimbal_model.dynamics, '
            'gimbal_model.truth, gimbal_model.plant, gimbal_model.integrators; '
            'assert "rclpy" not in sys.modules, "rclpy imported"')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    subprocess.run([sys.executable, '-c', code], check=True, env=env)
