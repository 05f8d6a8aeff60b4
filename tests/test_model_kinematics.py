"""Kinematics of paper section 3 against eq. (1), finite differences and round trips."""
import math

import numpy as np
import pytest

from gimbal_model import kinematics as kin
from gimbal_model.errors import SingularityError


def paper_eq1(t1, t2):
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    return np.array([[c1 * c2, -s1, c1 * s2, 0], [s1 * c2, c1, s1 * s2, 0], [-s2, 0, c2, 0],
                     [0, 0, 0, 1]])


def test_fk_reproduces_eq1_entry_by_entry(rng):
    for t1, t2 in rng.uniform(-math.pi, math.pi, size=(200, 2)):
        np.testing.assert_allclose(kin.forward_kinematics([t1, t2]), paper_eq1(t1, t2),
                                   atol=1e-14, rtol=0)


def test_los_is_z_axis_of_inner_frame(rng):
    for q in rng.uniform(-3, 3, size=(50, 2)):
        np.testing.assert_allclose(kin.los_vector(q), kin.forward_kinematics(q)[:3, 2], atol=1e-15)


def test_ik_inverts_fk_away_from_singularity(rng):
    for _ in range(500):
        q = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(0.05, math.pi - 0.05)])
        u = kin.los_vector(q)
        np.testing.assert_allclose(kin.inverse_kinematics(u, previous_azimuth_rad=q[0]), q,
                                   atol=1e-12)


def test_ik_azimuth_continuity_picks_nearest_branch():
    u = kin.los_vector([0.1, 1.0])
    q = kin.inverse_kinematics(u, previous_azimuth_rad=2 * math.pi + 0.05)
    assert q[0] == pytest.approx(2 * math.pi + 0.1, abs=1e-12)
    q = kin.inverse_kinematics(u, previous_azimuth_rad=-4 * math.pi)
    assert q[0] == pytest.approx(-4 * math.pi + 0.1, abs=1e-12)


def test_ik_singularity_keeps_previous_azimuth():
    for prev in (0.0, 1.3, -7.0):
        q = kin.inverse_kinematics([0.0, 0.0, 1.0], previous_azimuth_rad=prev)
        assert q[0] == prev and q[1] == 0.0
    q = kin.inverse_kinematics([0.0, 0.0, -2.0], previous_azimuth_rad=0.4)
    assert q[0] == 0.4 and q[1] == pytest.approx(math.pi)
    with pytest.raises(ValueError):
        kin.inverse_kinematics([0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        kin.inverse_kinematics([np.nan, 0.0, 1.0])


def test_los_jacobian_matches_finite_differences(rng):
    h = 1e-6
    for q in rng.uniform(-3, 3, size=(100, 2)):
        fd = np.column_stack([(kin.los_vector(q + h * e) - kin.los_vector(q - h * e)) / (2 * h)
                              for e in np.eye(2)])
        np.testing.assert_allclose(kin.los_jacobian(q), fd, atol=1e-9)


def test_rate_map_inverts_jacobian_away_from_singularity(rng):
    for _ in range(200):
        q = np.array([rng.uniform(-3, 3), rng.uniform(0.1, 3.0)])
        qd = rng.uniform(-2, 2, 2)
        u_dot = kin.los_jacobian(q) @ qd
        np.testing.assert_allclose(kin.joint_rates_from_los_rate(q, u_dot), qd, atol=1e-12)


def test_rate_map_at_singularity_raises_or_is_bounded():
    with pytest.raises(SingularityError):
        kin.joint_rates_from_los_rate([0.3, 0.0], [1.0, 0.0, 0.0])
    damping = 0.05
    for theta2 in np.linspace(-0.2, 0.2, 401):
        rates = kin.joint_rates_from_los_rate([0.3, theta2], [0.0, 1.0, 0.0], damping=damping)
        assert np.all(np.isfinite(rates))
        assert abs(rates[0]) <= 1.0 / (2 * damping) + 1e-12


def skew_to_vec(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def test_geometric_jacobian_matches_finite_differences(rng):
    """Angular velocity of the inner frame: R_dot R^T = [J_omega q_dot]x (eq. (2))."""
    h = 1e-6
    for _ in range(100):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        r_plus = kin.forward_kinematics(q + h * qd)[:3, :3]
        r_minus = kin.forward_kinematics(q - h * qd)[:3, :3]
        r0 = kin.forward_kinematics(q)[:3, :3]
        omega_fd = skew_to_vec((r_plus - r_minus) / (2 * h) @ r0.T)
        jac = kin.geometric_jacobian(q)
        np.testing.assert_allclose(jac[3:] @ qd, omega_fd, atol=1e-8)
        np.testing.assert_allclose(jac[:3], 0.0)


def test_quaternion_round_trip(rng):
    from gimbal_model.rotations import quaternion_matrix, quaternion_xyzw
    for _ in range(500):
        a, b, c = rng.uniform(-3, 3, 3)
        r = kin.rot_z(a) @ kin.rot_x(b) @ kin.rot_z(c)
        q = quaternion_xyzw(r)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        np.testing.assert_allclose(quaternion_matrix(*q), r, atol=1e-12)
    with pytest.raises(ValueError):
        quaternion_matrix(0.0, 0.0, 0.0, 0.0)


def test_scalar_and_vectorized_quaternion_matrices_agree(rng):
    """The scalar path (stabilizer, per IMU sample) and the vectorized one (bag analysis)."""
    from gimbal_model.rotations import quaternion_matrices, quaternion_matrix
    q = rng.normal(size=(200, 4)) * rng.uniform(0.1, 10.0, size=(200, 1))  # not normalized
    many = quaternion_matrices(q)
    for qi, ri in zip(q, many):
        np.testing.assert_allclose(quaternion_matrix(*qi), ri, atol=1e-14)


def test_cross3_and_angle_between_match_numpy(rng):
    from gimbal_model.vec3 import angle_between, cross3
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=0, atol=1e-15)
        u, v = a / np.linalg.norm(a), b / np.linalg.norm(b)
        assert angle_between(u, v) == pytest.approx(math.acos(np.clip(u @ v, -1, 1)), abs=1e-7)
    assert angle_between([0, 0, 1], [0, 0, 1]) == 0.0
    assert angle_between([0, 0, 1.0], [0, 1e-9, 1.0]) == pytest.approx(1e-9, rel=1e-6)
