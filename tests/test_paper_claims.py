"""What the README says about the paper's equations, checked (issue #13, item 6).

* The paper's adaptive law (eq. (35)-(43), q~ = q_d - q, sigma = q_r_dot - q_dot,
  tau = Y pi_hat + K_D sigma, pi_hat_dot = K_m^-1 Y^T sigma) is sign-consistent and is the
  project's law (e = -q~, s = -sigma).
* The printed C matrix, with its garbled subscripts read as I2_11 and I2_33, is the Christoffel
  C of the textbook formula (D_dot - 2C skew); the paper's own Christoffel formula
  c_ijk = dd_ij/dq_k - 1/2 dd_jk/dq_i gives the same C q_dot but a C whose D_dot - 2C is not
  skew.
* Identifiability of the 16-entry parameter vector: on an upright base the h1 and h2_y columns
  of the regressor are zero (rank 12); on a tilted base the rank is 14: h1_y (along the azimuth
  axis) never enters, h1_z and h2_y (both along the elevation axis) only as their sum.
"""
import math

import numpy as np
import pytest

from gimbal_control.laws import AdaptiveConfig, CommonConfig, LawSettings, make_law
from gimbal_model.dynamics import PARAMETER_NAMES, ClosedFormDynamics, regressor
from gimbal_model.params import GimbalParams
from gimbal_model.rotations import euler_zyx_matrix

G = 9.80665
UPRIGHT = np.array([0.0, 0.0, -G])


@pytest.fixture(scope='module')
def paper_gimbal():
    """The paper's links: diagonal inertias I1, I2, no imbalance."""
    return GimbalParams.from_urdf().balanced()


def test_paper_adaptive_law_is_the_projects_law(paper_gimbal, rng):
    lam, kd, km = np.array([5.0, 7.0]), np.array([2.5, 3.0]), np.full(16, 0.02)
    settings = LawSettings(common=CommonConfig(torque_limit_nm=np.array([1e3, 1e3]),
                                               max_position_error_rad=1.0),
                           adaptive=AdaptiveConfig(lambda_=lam, kd=kd, km=km, bound_ratio=2.0))
    law = make_law('adaptive', paper_gimbal.scaled_inertia(1.2), settings)
    dt = 1e-6  # one small adaptation step: inside the projection box, so the law is all there is
    for _ in range(50):
        law.reset()
        pi_hat = law.pi_hat.copy()
        q, qd = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        q_d = q + rng.uniform(-0.05, 0.05, 2)
        qd_d, qdd_d = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)
        # The paper's form, eq. (35)-(43) with sigma = q_r_dot - q_dot:
        q_t, q_t_dot = q_d - q, qd_d - qd
        qd_r, qdd_r = qd_d + lam * q_t, qdd_d + lam * q_t_dot
        sigma = qd_r - qd
        np.testing.assert_allclose(sigma, q_t_dot + lam * q_t, atol=1e-15)  # its right side
        y = regressor(q, qd, qd_r, qdd_r, law.model.gravity_base,
                      settings.common.friction_smoothing_rad_s)
        tau_paper = y @ pi_hat + kd * sigma
        pi_next_paper = pi_hat + dt * (1.0 / km) * (y.T @ sigma)
        out = law.compute((q, qd), (q_d, qd_d, qdd_d), dt)
        np.testing.assert_allclose(out.torque_nm, tau_paper, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(law.pi_hat, pi_next_paper, rtol=1e-12, atol=1e-15)
        assert np.abs(law.pi_hat - pi_hat).max() > 0  # it adapted


def _christoffel_c(dd, qd, paper_formula: bool) -> np.ndarray:
    """``C_ij = sum_k c_ijk q_k_dot`` from ``dd[i, j, k] = dd_ij/dq_k``."""
    c = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            for k in range(2):
                if paper_formula:  # as printed: dd_ij/dq_k - 1/2 dd_jk/dq_i
                    cijk = dd[i, j, k] - 0.5 * dd[j, k, i]
                else:              # textbook: 1/2 (dd_ij/dq_k + dd_ik/dq_j - dd_jk/dq_i)
                    cijk = 0.5 * (dd[i, j, k] + dd[i, k, j] - dd[j, k, i])
                c[i, j] += cijk * qd[k]
    return c


def test_printed_c_is_the_christoffel_c_and_the_printed_formula_is_not(paper_gimbal, rng):
    cf = ClosedFormDynamics(paper_gimbal)
    i2 = np.diag(paper_gimbal.links[1].inertia_com_kgm2)   # I2_11, I2_22, I2_33
    h = 1e-6
    worst_paper_skew = 0.0
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        dd = np.zeros((2, 2, 2))
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            dd[:, :, k] = (cf.mass_matrix(q + e) - cf.mass_matrix(q - e)) / (2 * h)
        c_textbook = _christoffel_c(dd, qd, paper_formula=False)
        c_paper_formula = _christoffel_c(dd, qd, paper_formula=True)
        k2 = 0.5 * (i2[0] - i2[2]) * math.sin(2 * q[1])       # I2_1 -> I2_11, I2_31 -> I2_33
        c_printed = np.array([[k2 * qd[1], k2 * qd[0]], [-k2 * qd[0], 0.0]])
        np.testing.assert_allclose(c_printed, c_textbook, atol=1e-9)
        np.testing.assert_allclose(cf.coriolis_matrix(q, qd), c_textbook, atol=1e-9)
        np.testing.assert_allclose(c_paper_formula @ qd, c_textbook @ qd, atol=1e-9)
        n_textbook = cf.mass_matrix_dot(q, qd) - 2 * c_textbook
        n_paper = cf.mass_matrix_dot(q, qd) - 2 * c_paper_formula
        np.testing.assert_allclose(n_textbook, -n_textbook.T, atol=1e-9)
        worst_paper_skew = max(worst_paper_skew, np.abs(n_paper + n_paper.T).max())
    assert worst_paper_skew > 1e-3, worst_paper_skew  # not skew (about |D11'| |q2_dot|)


def _stacked_regressor(rng, gravity_base, n=300) -> np.ndarray:
    rows = [regressor(rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2),
                      rng.uniform(-5, 5, 2), gravity_base, 0.005) for _ in range(n)]
    return np.vstack(rows)


def test_parameter_identifiability_upright_and_tilted(rng):
    col = {name: i for i, name in enumerate(PARAMETER_NAMES)}
    up = _stacked_regressor(rng, UPRIGHT)
    for name in ('h1_x_kgm', 'h1_y_kgm', 'h1_z_kgm', 'h2_y_kgm'):
        assert np.abs(up[:, col[name]]).max() < 1e-12, name
    assert np.linalg.matrix_rank(up) == 12
    tilted = _stacked_regressor(rng, euler_zyx_matrix(0.3, 0.2, 0.0).T @ UPRIGHT)
    assert np.linalg.matrix_rank(tilted) == 14
    assert np.abs(tilted[:, col['h1_y_kgm']]).max() < 1e-12          # never enters
    np.testing.assert_allclose(tilted[:, col['h1_z_kgm']], tilted[:, col['h2_y_kgm']],
                               atol=1e-12)                              # only as h1_z + h2_y
    assert np.abs(tilted[:, col['h1_z_kgm']]).max() > 0.1
    keep = [i for i, name in enumerate(PARAMETER_NAMES) if name not in ('h1_y_kgm', 'h2_y_kgm')]
    assert np.linalg.matrix_rank(tilted[:, keep]) == 14                # the rest: identifiable
