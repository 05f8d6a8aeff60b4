"""Gimbal kinematics (paper section 3): D-H forward kinematics, LOS, inverse kinematics, Jacobians.

Frames: base frame B = D-H frame 0 (z = azimuth axis), frame 1 = outer (azimuth) link, frame 2 =
inner (elevation) link whose z axis is the line of sight (LOS). ``theta1`` is the azimuth angle
about base z, ``theta2`` the elevation joint angle, which is the polar angle of the LOS from the
base z axis (spherical coordinates of section 3.3). The singularity is ``sin(theta2) = 0``: the
LOS lies along the azimuth axis and the azimuth angle is undefined.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import SingularityError
from .jit import jitable
from .vec3 import mat3_from_tuple, mat3_mat3_tuple

TWO_PI = 2.0 * math.pi


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix about z by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation matrix about x by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def dh_transform(theta_rad: float, d_m: float, a_m: float, alpha_rad: float) -> np.ndarray:
    """Standard D-H link transform ``A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (4x4), section 3.2.

    Parameters
    ----------
    theta_rad, alpha_rad : float
        Joint angle and link twist (rad).
    d_m, a_m : float
        Link offset and length (m).
    """
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return np.array([[ct, -st * ca, st * sa, a_m * ct],
                     [st, ct * ca, -ct * sa, a_m * st],
                     [0.0, sa, ca, d_m],
                     [0.0, 0.0, 0.0, 1.0]])


#: D-H table of the paper (Table 1): (a_m, alpha_rad, d_m) per joint; theta is the joint variable.
DH_TABLE = ((0.0, -math.pi / 2.0, 0.0), (0.0, math.pi / 2.0, 0.0))


def link_transforms(q_rad) -> tuple[np.ndarray, np.ndarray]:
    """Homogeneous transforms ``(T_0^1, T_0^2)`` (4x4) of the link frames in the base frame:
    Table 1's D-H parameters; ``T_0^2`` is eq. (1)."""
    (a1, al1, d1), (a2, al2, d2) = DH_TABLE
    t01 = dh_transform(q_rad[0], d1, a1, al1)
    return t01, t01 @ dh_transform(q_rad[1], d2, a2, al2)


@jitable
def dh_rotation_tuple(theta_rad: float, alpha_rad: float) -> tuple:
    """Rotation part of :func:`dh_transform`, ``Rz(theta) Rx(alpha)``, as a row-major 9-tuple
    (no allocation in compiled code)."""
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca


@jitable
def dh_rotation(theta_rad: float, alpha_rad: float) -> np.ndarray:
    """Rotation part of :func:`dh_transform`, ``Rz(theta) Rx(alpha)`` (3x3)."""
    return mat3_from_tuple(dh_rotation_tuple(theta_rad, alpha_rad))


@jitable
def link_rotation_tuples(q1_rad: float, q2_rad: float) -> tuple:
    """:func:`link_rotations` as two row-major 9-tuples (the per-stage plant's form)."""
    r01 = dh_rotation_tuple(q1_rad, DH_TABLE[0][1])
    return r01, mat3_mat3_tuple(r01, dh_rotation_tuple(q2_rad, DH_TABLE[1][1]))


@jitable
def camera_motion(rotation_world_from_base, omega_base_rad_s, q_rad, qd_rad_s,
                  camera_rotation) -> tuple:
    """``(R_WC, omega_C)``: attitude in the world and inertial rate (rad/s, camera frame) of
    the camera frame ``C`` fixed on the elevation link (``R_2C``: ``camera_rotation``, the
    URDF's camera joint). ``R_WC = R_WB R_0^2(q) R_2C`` and
    ``omega_C = R_2C^T R_0^2^T (omega_B + q1_dot z0 + q2_dot z1)``: the base rate ``omega_B`` (base
    frame) plus the joint rates about the D-H axes ``z0`` (azimuth, the base z) and ``z1``
    (elevation, ``R_0^1 e_z``), eq. (1)'s frames; what a payload gyro measures (its x component,
    along the LOS, is the roll about the LOS)."""
    r01, r02 = link_rotations(q_rad)
    r0c = r02 @ camera_rotation
    w = np.empty(3)
    for i in range(3):
        w[i] = omega_base_rad_s[i] + qd_rad_s[1] * r01[i, 2]
    w[2] += qd_rad_s[0]
    return rotation_world_from_base @ r0c, r0c.T @ w


@jitable
def link_rotations(q_rad) -> tuple:
    """Rotations ``(R_0^1, R_0^2)`` of the link frames in the base frame (rotation part of
    :func:`link_transforms`; the D-H offsets are zero, so this is the whole pose)."""
    r01, r02 = link_rotation_tuples(q_rad[0], q_rad[1])
    return mat3_from_tuple(r01), mat3_from_tuple(r02)


def forward_kinematics(q_rad) -> np.ndarray:
    """``T_0^2(theta1, theta2)``, eq. (1): pose of the camera (inner) frame in the base frame.

    ``[[c1 c2, -s1, c1 s2, 0], [s1 c2, c1, s1 s2, 0], [-s2, 0, c2, 0], [0, 0, 0, 1]]``.

    Parameters
    ----------
    q_rad : array_like (2,)
        Joint angles ``[theta1 (azimuth), theta2 (elevation)]`` (rad).
    """
    return link_transforms(q_rad)[1]


@jitable
def los_vector(q_rad) -> np.ndarray:
    """LOS unit vector ``u = [c1 s2, s1 s2, c2]`` in the base frame (frame 2's z, eq. (1))."""
    c1, s1 = math.cos(q_rad[0]), math.sin(q_rad[0])
    c2, s2 = math.cos(q_rad[1]), math.sin(q_rad[1])
    return np.array([c1 * s2, s1 * s2, c2])


@jitable
def wrap_to_nearest(angle_rad: float, reference_rad: float) -> float:
    """The representative ``angle + 2 pi k`` nearest to ``reference_rad`` (azimuth continuity)."""
    return angle_rad + TWO_PI * float(round((reference_rad - angle_rad) / TWO_PI))


def inverse_kinematics(u, previous_azimuth_rad: float = 0.0,
                       singular_tol: float = 1e-9) -> np.ndarray:
    """Joint angles that point the LOS along ``u`` (section 3.3).

    ``theta1 = atan2(y, x)``, ``theta2 = atan2(sqrt(x^2 + y^2), z)`` with ``theta2`` in [0, pi].
    The azimuth branch nearest ``previous_azimuth_rad`` is returned (no 2 pi jumps). At the
    singularity (``sqrt(x^2 + y^2) <= singular_tol |u|``, LOS along the azimuth axis) the azimuth
    is undefined and ``previous_azimuth_rad`` is kept.

    Parameters
    ----------
    u : array_like (3,)
        LOS direction in the base frame (any positive length).
    previous_azimuth_rad : float
        Azimuth (rad) the result should stay continuous with.
    singular_tol : float
        Relative horizontal-norm threshold of the singularity.
    """
    x, y, z = require_los_vector(u)
    return inverse_kinematics_unchecked(x, y, z, previous_azimuth_rad, singular_tol)


def require_los_vector(u) -> tuple[float, float, float]:
    """``(x, y, z)`` of ``u``; raises ``ValueError`` unless it is finite and non-zero."""
    x, y, z = float(u[0]), float(u[1]), float(u[2])
    norm = math.hypot(math.hypot(x, y), z)
    if not norm > 0.0 or not math.isfinite(norm):
        raise ValueError(f'LOS vector must be finite and non-zero, got {[x, y, z]}')
    return x, y, z


@jitable
def inverse_kinematics_unchecked(x: float, y: float, z: float, previous_azimuth_rad: float,
                                 singular_tol: float) -> np.ndarray:
    """:func:`inverse_kinematics` of a LOS ``[x, y, z]`` known to be finite and non-zero."""
    rho = math.hypot(x, y)
    norm = math.sqrt(rho * rho + z * z)
    theta2 = math.atan2(rho, z)
    if rho <= singular_tol * norm:
        return np.array([previous_azimuth_rad, theta2])
    return np.array([wrap_to_nearest(math.atan2(y, x), previous_azimuth_rad), theta2])


@jitable
def los_jacobian(q_rad) -> np.ndarray:
    """LOS Jacobian ``J = du/dq`` (3x2), ``u_dot = J q_dot`` (base frame, per rad), section 3.4.

    ``J = [[-s1 s2, c1 c2], [c1 s2, s1 c2], [0, -s2]]``; its columns are orthogonal with norms
    ``|s2|`` and 1.
    """
    c1, s1 = math.cos(q_rad[0]), math.sin(q_rad[0])
    c2, s2 = math.cos(q_rad[1]), math.sin(q_rad[1])
    return np.array([[-s1 * s2, c1 * c2], [c1 * s2, s1 * c2], [0.0, -s2]])


def joint_rates_from_los_rate(q_rad, u_dot, damping: float = 0.0,
                              singular_tol: float = 1e-9) -> np.ndarray:
    """Joint rates ``q_dot`` (rad/s) giving the LOS rate ``u_dot`` (1/s, base frame), section 3.4.

    Least squares on :func:`los_jacobian`: ``theta2_dot = e2 . u_dot`` with
    ``e2 = [c1 c2, s1 c2, -s2]`` and ``theta1_dot = s2 (t1 . u_dot) / (s2^2 + damping^2)`` with
    ``t1 = [-s1, c1, 0]``. With ``damping = 0`` this is the exact inverse away from the singularity
    (raises :class:`SingularityError` when ``|s2| <= singular_tol``); with ``damping > 0`` it is
    the damped least-squares inverse, bounded by ``|t1 . u_dot| / (2 damping)`` near the
    singularity.
    """
    if not damping > 0.0 and abs(math.sin(q_rad[1])) <= singular_tol:
        raise SingularityError(f'azimuth rate undefined at theta2 = {q_rad[1]} rad '
                               '(LOS along the azimuth axis); use damping > 0')
    return damped_joint_rates(q_rad, u_dot, damping)


@jitable
def damped_joint_rates(q_rad, u_dot, damping: float) -> np.ndarray:
    """:func:`joint_rates_from_los_rate` without the singularity check (``damping >= 0``)."""
    c1, s1 = math.cos(q_rad[0]), math.sin(q_rad[0])
    c2, s2 = math.cos(q_rad[1]), math.sin(q_rad[1])
    t1_dot = -s1 * u_dot[0] + c1 * u_dot[1]
    el_rate = c1 * c2 * u_dot[0] + s1 * c2 * u_dot[1] - s2 * u_dot[2]
    if damping > 0.0:
        az_rate = s2 * t1_dot / (s2 * s2 + damping * damping)
    else:
        az_rate = t1_dot / s2
    return np.array([az_rate, el_rate])


def geometric_jacobian(q_rad) -> np.ndarray:
    """Geometric Jacobian of the camera frame, paper eq. (2) (6x2, base frame).

    Column i is ``[z_{i-1} x (p - p_{i-1}); z_{i-1}]``. Both joint axes pass through the gimbal
    centre, so ``p - p_{i-1} = 0`` and the linear rows vanish; the angular rows ``J_omega`` are
    ``z0 = [0, 0, 1]`` and ``z1 = [-s1, c1, 0]`` (the paper's ``J_omega_2`` columns).
    """
    c1, s1 = math.cos(q_rad[0]), math.sin(q_rad[0])
    jac = np.zeros((6, 2))
    jac[3:, 0] = (0.0, 0.0, 1.0)
    jac[3:, 1] = (-s1, c1, 0.0)
    return jac


@jitable
def los_acceleration_bias(q_rad, qd_rad_s) -> np.ndarray:
    """``J_dot(q, q_dot) q_dot`` (1/s^2): the velocity-product part of
    ``u_ddot = J q_ddot + J_dot q_dot``.

    ``[-c1 s2 (q1d^2 + q2d^2) - 2 s1 c2 q1d q2d, -s1 s2 (q1d^2 + q2d^2) + 2 c1 c2 q1d q2d,
    -c2 q2d^2]``.
    """
    c1, s1 = math.cos(q_rad[0]), math.sin(q_rad[0])
    c2, s2 = math.cos(q_rad[1]), math.sin(q_rad[1])
    a, b = qd_rad_s[0], qd_rad_s[1]
    sq = a * a + b * b
    return np.array([-c1 * s2 * sq - 2 * s1 * c2 * a * b, -s1 * s2 * sq + 2 * c1 * c2 * a * b,
                     -c2 * b * b])
