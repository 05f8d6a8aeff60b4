"""Closed-form Lagrangian dynamics of the gimbal on a base at rest, upright or tilted (gravity in
the base frame), and its regressor (section 4). The moving base (an aircraft: rotating and
accelerating) is :mod:`gimbal_model.moving_base`.

Equation of motion (paper section 4.3, eq. (5)):

    D(q) q_ddot + C(q, q_dot) q_dot + F(q_dot) + g(q) = tau

Both joint axes pass through the gimbal centre, which is fixed on a static base, so each link's
kinetic energy is ``1/2 w_i^T J_i w_i`` with ``J_i`` the link inertia about the centre
(parallel-axis theorem on the CAD inertia and the centre-of-mass offset) and ``w_i`` the link
angular velocity in its own frame: ``w_1 = [0, -q1_dot, 0]``, ``w_2 = q1_dot a + q2_dot e_y``,
``a = [-s2, 0, c2]``. This gives (``s = sin q2``, ``c = cos q2``, ``J`` = ``J_2`` entries unless
marked):

    D11 = J1_yy + J_xx s^2 + J_zz c^2 - 2 J_xz s c,   D12 = -J_xy s + J_yz c,   D22 = J_yy

For diagonal inertias and no imbalance this is the paper's ``D(q)``. ``C`` follows from the
Christoffel symbols ``c_ijk = 1/2 (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i)``. With
``D11' = dD11/dq2`` and ``D12' = dD12/dq2``:

    C = [[ D11'/2 q2_dot,  D11'/2 q1_dot + D12' q2_dot ],
         [ -D11'/2 q1_dot, 0                           ]]

so that ``D_dot - 2 C`` is skew-symmetric. For the paper's diagonal inertias
``D11' = (I2_xx - I2_zz) sin(2 q2)``: the paper's printed ``C`` with its garbled subscripts read
as ``I2_11``, ``I2_33``. The paper's printed symbol formula ``dD_ij/dq_k - 1/2 dD_jk/dq_i`` gives
the same ``C q_dot`` but not a skew ``D_dot - 2 C`` (``tests/test_paper_claims.py``).

Friction is Coulomb with a smooth sign plus viscous: ``F_i = F_c,i tanh(q_i_dot / v_s) + b_i
q_i_dot``. Gravity enters through the first moments ``h_i = m_i c_i`` (mass imbalance):
``V = -g_B . (R_01 h_1 + R_02 h_2)`` with ``g_B`` the gravity vector in the base frame.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import jitable
from .kinematics import link_rotations, link_transforms
from .params import GimbalParams
from .vec3 import cross3, mat3_vec, mat3t_vec

#: Names of the entries of the base-parameter vector ``pi`` (eq. (34)); see
#: :func:`parameter_vector`.
PARAMETER_NAMES = (
    'J_az_el0_kgm2',      # J1_yy + J2_zz: azimuth inertia with the LOS along the azimuth axis
    'J_az_el90_kgm2',     # J1_yy + J2_xx: azimuth inertia with the LOS perpendicular to it
    'J2_xz_kgm2', 'J2_xy_kgm2', 'J2_yz_kgm2',
    'J2_yy_kgm2',         # elevation-axis inertia
    'h1_x_kgm', 'h1_y_kgm', 'h1_z_kgm',   # m1 c1 in frame 1
    'h2_x_kgm', 'h2_y_kgm', 'h2_z_kgm',   # m2 c2 in frame 2
    'fc_az_nm', 'fc_el_nm', 'b_az_nm_s_rad', 'b_el_nm_s_rad',
)
N_PARAMETERS = len(PARAMETER_NAMES)
#: Indices of the inertia-like parameters that must stay positive.
POSITIVE_PARAMETERS = (0, 1, 5)
#: Indices of the friction parameters that must stay non-negative.
NONNEGATIVE_PARAMETERS = (12, 13, 14, 15)
#: Indices of the inertia parameters (diagonal-type) of the convergence claim.
INERTIA_PARAMETERS = (0, 1, 5)


def gravity_in_base(gravity_m_s2: float, rotation_world_from_base=None) -> np.ndarray:
    """Gravity vector ``g_B = R_WB^T [0, 0, -g]`` in the base frame (m/s^2); world z is up."""
    g_world = np.array([0.0, 0.0, -gravity_m_s2])
    if rotation_world_from_base is None:
        return g_world
    return np.asarray(rotation_world_from_base).T @ g_world


def parameter_vector(params: GimbalParams) -> np.ndarray:
    """Base-parameter vector ``pi`` (16,) of ``params``: ``Y pi`` is the dynamics (eq. (34)).

    Inertias are about the gimbal centre in the D-H link frames (kg m^2), first moments in kg m,
    Coulomb levels in N m, viscous coefficients in N m s/rad, ordered as :data:`PARAMETER_NAMES`.
    ``J1_yy`` and ``J2_zz`` (and ``J2_xx``) enter the dynamics only through the two sums kept
    here. Identifiability still needs a tilted base, and even then ``h1_y`` never enters and
    ``h1_z``, ``h2_y`` enter only as their sum (rank 14; upright: 12, the ``h1`` and ``h2_y``
    columns are zero; ``tests/test_paper_claims.py``).
    """
    j1 = params.links[0].inertia_origin_kgm2
    j2 = params.links[1].inertia_origin_kgm2
    h1 = params.links[0].first_moment_kgm
    h2 = params.links[1].first_moment_kgm
    return np.array([
        j1[1, 1] + j2[2, 2], j1[1, 1] + j2[0, 0], j2[0, 2], j2[0, 1], j2[1, 2], j2[1, 1],
        h1[0], h1[1], h1[2], h2[0], h2[1], h2[2],
        params.joints[0].coulomb_friction_nm, params.joints[1].coulomb_friction_nm,
        params.joints[0].viscous_friction_nm_s_rad, params.joints[1].viscous_friction_nm_s_rad,
    ])


# --------------------------------------------------------------------------------------------
# Packed model and per-step kernels (plain Python from Python, compiled in the offline loop).
# Layout of the float64 model array of :func:`model_array` (offsets of each block):
MODEL_J1, MODEL_J2 = 0, 9        # link inertias about the centre, link frames, row-major 3x3
MODEL_H1, MODEL_H2 = 18, 21      # first moments m_i c_i, link frames (kg m)
MODEL_FC, MODEL_B = 24, 26       # Coulomb (N m) and viscous (N m s/rad) friction per joint
MODEL_VS = 28                    # smooth-sign velocity scale (rad/s)
MODEL_GB = 29                    # gravity in the base frame for a static base (m/s^2)
MODEL_G = 32                     # gravity magnitude (m/s^2)
MODEL_SIZE = 33


def model_array(params: GimbalParams, gravity_base_m_s2=None) -> np.ndarray:
    """Pack ``params`` into the flat array the kernels take (layout: the ``MODEL_*`` offsets)."""
    m = np.zeros(MODEL_SIZE)
    m[MODEL_J1:MODEL_J1 + 9] = params.links[0].inertia_origin_kgm2.ravel()
    m[MODEL_J2:MODEL_J2 + 9] = params.links[1].inertia_origin_kgm2.ravel()
    m[MODEL_H1:MODEL_H1 + 3] = params.links[0].first_moment_kgm
    m[MODEL_H2:MODEL_H2 + 3] = params.links[1].first_moment_kgm
    m[MODEL_FC:MODEL_FC + 2] = params.coulomb_friction_nm
    m[MODEL_B:MODEL_B + 2] = params.viscous_friction_nm_s_rad
    m[MODEL_VS] = params.friction_smoothing_rad_s
    m[MODEL_GB:MODEL_GB + 3] = (gravity_in_base(params.gravity_m_s2) if gravity_base_m_s2 is None
                                else np.asarray(gravity_base_m_s2, dtype=float))
    m[MODEL_G] = params.gravity_m_s2
    return m


@jitable
def mass_matrix_entries(m, q2: float) -> tuple:
    """``(D11, D12, D22)`` of ``D(q)`` (kg m^2), section 4.3 (see the module docstring)."""
    s, c = math.sin(q2), math.cos(q2)
    j = MODEL_J2
    d11 = m[MODEL_J1 + 4] + m[j] * s * s + m[j + 8] * c * c - 2.0 * m[j + 2] * s * c
    return d11, -m[j + 1] * s + m[j + 5] * c, m[j + 4]


@jitable
def mass_matrix_derivatives(m, q2: float) -> tuple:
    """``(dD11/dq2, dD12/dq2)``; ``D`` does not depend on ``q1``."""
    s, c = math.sin(q2), math.cos(q2)
    j = MODEL_J2
    return (2.0 * (m[j] - m[j + 8]) * s * c - 2.0 * m[j + 2] * (c * c - s * s),
            -m[j + 1] * c - m[j + 5] * s)


@jitable
def coriolis_product(m, q2: float, qd, v) -> np.ndarray:
    """``C(q, q_dot) v`` (N m) with ``C`` from the Christoffel symbols, section 4.3 (module
    docstring)."""
    d11p, d12p = mass_matrix_derivatives(m, q2)
    return np.array([0.5 * d11p * qd[1] * v[0] + (0.5 * d11p * qd[0] + d12p * qd[1]) * v[1],
                     -0.5 * d11p * qd[0] * v[0]])


@jitable
def friction_kernel(m, qd, smoothing_rad_s: float) -> np.ndarray:
    """``F = F_c tanh(q_dot / v_s) + b q_dot`` (N m) with smooth-sign scale ``v_s`` (rad/s): eq.
    (5)'s ``F_c sgn(q_dot)`` without the discontinuity, plus viscous friction."""
    return np.array([m[MODEL_FC] * math.tanh(qd[0] / smoothing_rad_s) + m[MODEL_B] * qd[0],
                     m[MODEL_FC + 1] * math.tanh(qd[1] / smoothing_rad_s)
                     + m[MODEL_B + 1] * qd[1]])


@jitable
def gravity_kernel(m, q, gb) -> np.ndarray:
    """Gravity torque (N m) for gravity ``gb`` in the base frame, eq. (4):
    ``g_1 = -g_B . (z0 x (R_01 h_1 + R_02 h_2))``, ``g_2 = -g_B . (z1 x R_02 h_2)``."""
    r01, r02 = link_rotations(q)
    p2 = mat3_vec(r02, m[MODEL_H2:MODEL_H2 + 3])
    p = mat3_vec(r01, m[MODEL_H1:MODEL_H1 + 3]) + p2
    z1 = r01[:, 2].copy()
    return np.array([-(gb[0] * -p[1] + gb[1] * p[0]), -(gb[0] * (z1[1] * p2[2] - z1[2] * p2[1])
                     + gb[1] * (z1[2] * p2[0] - z1[0] * p2[2])
                     + gb[2] * (z1[0] * p2[1] - z1[1] * p2[0]))])


@jitable
def solve_mass_matrix(m, q2: float, rhs) -> np.ndarray:
    """``D(q)^-1 rhs`` by the closed-form 2x2 inverse (``D`` is SPD)."""
    return np.array(solve_mass_matrix_tuple(m, q2, rhs[0], rhs[1]))


@jitable
def solve_mass_matrix_tuple(m, q2: float, r1: float, r2: float) -> tuple:
    """:func:`solve_mass_matrix` of ``rhs = (r1, r2)``, as a tuple (no allocation)."""
    d11, d12, d22 = mass_matrix_entries(m, q2)
    det = d11 * d22 - d12 * d12
    return (d22 * r1 - d12 * r2) / det, (d11 * r2 - d12 * r1) / det


@jitable
def nonlinear_kernel(m, q, qd, smoothing_rad_s: float, gb) -> np.ndarray:
    """``N(q, q_dot) = C(q, q_dot) q_dot + F(q_dot) + g(q)`` (N m) on a static base, eq. (10)."""
    return coriolis_product(m, q[1], qd, qd) + friction_kernel(m, qd, smoothing_rad_s) + \
        gravity_kernel(m, q, gb)


class ClosedFormDynamics:
    """Closed-form ``D``, ``C``, ``F``, ``g`` of one parameter set (static base).

    Parameters
    ----------
    params : GimbalParams
        Physical parameters (the truth, or a controller's nominal model).
    gravity_base_m_s2 : array_like (3,), optional
        Gravity in the base frame; default ``[0, 0, -g]`` (upright base).
    """

    def __init__(self, params: GimbalParams, gravity_base_m_s2=None):
        self.params = params
        self.gravity_base = (gravity_in_base(params.gravity_m_s2) if gravity_base_m_s2 is None
                             else np.asarray(gravity_base_m_s2, dtype=float))
        #: Packed parameters (:func:`model_array`) the kernels take.
        self.packed = model_array(params, self.gravity_base)
        self._h1 = params.links[0].first_moment_kgm.copy()
        self._h2 = params.links[1].first_moment_kgm.copy()
        self._vs = params.friction_smoothing_rad_s

    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix ``D(q)`` (kg m^2), section 4.3; symmetric positive definite."""
        d11, d12, d22 = mass_matrix_entries(self.packed, float(q[1]))
        return np.array([[d11, d12], [d12, d22]])

    def _mass_matrix_derivatives(self, q2: float) -> tuple[float, float]:
        """``(dD11/dq2, dD12/dq2)``; ``D`` does not depend on ``q1``."""
        return mass_matrix_derivatives(self.packed, float(q2))

    def mass_matrix_dot(self, q, qd) -> np.ndarray:
        """``D_dot = dD/dq2 * q2_dot`` (kg m^2/s); ``D_dot - 2 C`` is skew (section 5.2, eq.
        (36))."""
        d11p, d12p = self._mass_matrix_derivatives(q[1])
        return np.array([[d11p, d12p], [d12p, 0.0]]) * qd[1]

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, q_dot)`` (kg m^2/s) from the Christoffel symbols,
        ``c_ij = sum_k c_ijk q_k_dot`` (section 4.3, with the symbols of the module docstring)."""
        d11p, d12p = self._mass_matrix_derivatives(q[1])
        return np.array([[0.5 * d11p * qd[1], 0.5 * d11p * qd[0] + d12p * qd[1]],
                         [-0.5 * d11p * qd[0], 0.0]])

    def friction_torque(self, qd) -> np.ndarray:
        """Friction ``F(q_dot) = F_c tanh(q_dot / v_s) + b q_dot`` (N m), on the
        relative joint rates (eq. (5)'s ``F_c sgn(q_dot)``, smoothed, plus viscous)."""
        return friction_kernel(self.packed, np.asarray(qd, dtype=float), self._vs)

    def gravity_torque(self, q, gravity_base_m_s2=None) -> np.ndarray:
        """Gravity torque ``g(q) = dV/dq`` (N m) for gravity ``g_B`` in the base frame, eq. (4).

        ``g_1 = -g_B . (z0 x (R_01 h_1 + R_02 h_2))``, ``g_2 = -g_B . (z1 x R_02 h_2)``.
        """
        gb = self.gravity_base if gravity_base_m_s2 is None else np.asarray(
            gravity_base_m_s2, dtype=float)
        return gravity_kernel(self.packed, np.asarray(q, dtype=float), gb)

    def potential_energy(self, q, gravity_base_m_s2=None) -> float:
        """Gravitational potential ``V = -g_B . (R_01 h_1 + R_02 h_2)`` (J), eq. (4)."""
        gb = self.gravity_base if gravity_base_m_s2 is None else np.asarray(gravity_base_m_s2)
        t01, t02 = link_transforms(q)
        return float(-gb @ (t01[:3, :3] @ self._h1 + t02[:3, :3] @ self._h2))

    def kinetic_energy(self, q, qd) -> float:
        """Kinetic energy ``K = 1/2 q_dot^T D(q) q_dot`` (J), eq. (3)."""
        qd = np.asarray(qd, dtype=float)
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    def nonlinear_torque(self, q, qd) -> np.ndarray:
        """``N(q, q_dot) = C(q, q_dot) q_dot + F(q_dot) + g(q)`` (N m), as in eq. (10)."""
        return nonlinear_kernel(self.packed, np.asarray(q, dtype=float),
                                np.asarray(qd, dtype=float), self._vs, self.gravity_base)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``tau = D(q) q_ddot + N(q, q_dot)`` (N m), eq. (5)-(6)."""
        return self.mass_matrix(q) @ np.asarray(qdd) + self.nonlinear_torque(q, qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """``q_ddot = D^-1 (tau - N)`` (rad/s^2) on a static base: eq. (5) solved for
        ``q_ddot``."""
        return solve_mass_matrix(self.packed, float(q[1]),
                                 np.asarray(tau, dtype=float) - self.nonlinear_torque(q, qd))

    def regressor_torque(self, q, qd, v, a) -> np.ndarray:
        """``D(q) a + C(q, q_dot) v + F(q_dot) + g(q)`` (N m): what :func:`regressor` factors as
        ``Y pi`` (eq. (34); ``Y(q, q_dot, q_dot_r, q_ddot_r)`` of eq. (38) with ``v, a``)."""
        return self.mass_matrix(q) @ np.asarray(a) + self.coriolis_matrix(q, qd) @ np.asarray(v) \
            + self.friction_torque(qd) + self.gravity_torque(q)


def regressor(q, qd, v, a, gravity_base_m_s2, friction_smoothing_rad_s: float,
              out: np.ndarray | None = None) -> np.ndarray:
    """Regressor ``Y(q, q_dot, v, a)`` (2x16) with ``Y pi = D a + C(q, q_dot) v + F(q_dot) + g``.

    Paper eq. (34) (``v = q_dot``, ``a = q_ddot``) and the Slotine-Li form of eq. (38)
    (``v = q_dot_r``, ``a = q_ddot_r``). Columns follow :data:`PARAMETER_NAMES`.

    Parameters
    ----------
    q, qd : array_like (2,)
        Joint angles (rad) and rates (rad/s).
    v, a : array_like (2,)
        Velocity-like (rad/s) and acceleration-like (rad/s^2) arguments.
    gravity_base_m_s2 : array_like (3,)
        Gravity vector in the base frame (m/s^2).
    friction_smoothing_rad_s : float
        Smooth-sign velocity scale (rad/s).
    out : ndarray (2, 16), optional
        Pre-allocated output (avoids an allocation per call at 1 kHz).
    """
    y = np.zeros((2, N_PARAMETERS)) if out is None else out
    f = lambda x: np.asarray(x, dtype=float)  # noqa: E731
    regressor_into(f(q), f(qd), f(v), f(a), f(gravity_base_m_s2), float(friction_smoothing_rad_s),
                   y)
    return y


@jitable
def regressor_into(q, qd, v, a, gb, friction_smoothing_rad_s: float, y) -> None:
    """:func:`regressor` written into ``y`` (2, 16) (the kernel form)."""
    y[:, :] = 0.0
    s, c = math.sin(q[1]), math.cos(q[1])
    s2, c2 = 2.0 * s * c, c * c - s * s
    q1d, q2d = qd[0], qd[1]
    v1, v2 = v[0], v[1]
    a1, a2 = a[0], a[1]
    k1 = 0.5 * (q2d * v1 + q1d * v2)
    k2 = -0.5 * q1d * v1
    y[0, 0], y[1, 0] = c * c * a1 - s2 * k1, -s2 * k2
    y[0, 1], y[1, 1] = s * s * a1 + s2 * k1, s2 * k2
    y[0, 2], y[1, 2] = -2.0 * s * c * a1 - 2.0 * c2 * k1, -2.0 * c2 * k2
    y[0, 3], y[1, 3] = -s * a2 - c * q2d * v2, -s * a1
    y[0, 4], y[1, 4] = c * a2 - s * q2d * v2, c * a1
    y[1, 5] = a2
    # Gravity: g_i = -(R^T (g_B x z)) . h for each first moment h (scalar triple product).
    r01, r02 = link_rotations(q)
    g_x_z0 = np.array([gb[1], -gb[0], 0.0])  # g_B x [0, 0, 1]
    g_x_z1 = cross3(gb, r01[:, 2])
    y[0, 6:9] = -mat3t_vec(r01, g_x_z0)
    y[0, 9:12] = -mat3t_vec(r02, g_x_z0)
    y[1, 9:12] = -mat3t_vec(r02, g_x_z1)
    y[0, 12] = math.tanh(q1d / friction_smoothing_rad_s)
    y[1, 13] = math.tanh(q2d / friction_smoothing_rad_s)
    y[0, 14] = q1d
    y[1, 15] = q2d
