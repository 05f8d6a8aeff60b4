"""Attitude estimation from a strapdown gyro and accelerometer: the explicit complementary filter
of Mahony, Hamel and Pflimlin ("Nonlinear complementary filters on the special orthogonal
group", IEEE TAC 53(5), 2008), ROS-free and jitable.

One filter, two users: the simulator's IMU model (``imu.attitude: estimated``, the attitude an
AHRS-grade IMU outputs, heading-aided) and the stabilizer's own estimate from the raw rates
(``attitude_source: estimate``, no heading aid). With ``R_hat`` the estimated rotation world
from base, ``f`` the specific force and ``omega_m`` the gyro (base frame):

    v_hat = R_hat^T e_3,  v_m = f / |f|,  w_a = v_m x v_hat
    e_psi = wrap(psi_aid - psi(R_hat)),  w_h = e_psi v_hat     (0 without a heading aid)
    R_hat <- R_hat Exp((omega_m - b_hat + k_P w_a + k_H w_h) dt)
    b_hat <- b_hat - k_I (w_a + w_h) dt

Closed forms it meets (``tests/test_imu_grades.py``, ``tests/test_attitude_source.py``): a static
accelerometer bias ``b_a`` tilts the estimate by ``b_a / g``; with ``k_I = 0`` a constant gyro
bias ``b`` leaves a tilt error ``b / k_P`` (and, heading-aided, a yaw error ``b_z / k_H``);
without a heading aid the yaw integrates ``b_z`` (it drifts at the bias rate).
"""
from __future__ import annotations

import math

import numpy as np

from .jit import jitable
from .rotations import euler_zyx_matrix
from .vec3 import cross3, mat3_mat3


@jitable
def small_rotation(v) -> np.ndarray:
    """Rotation matrix of the rotation vector ``v`` (Rodrigues):
    ``I + sin(a) K + (1 - cos(a)) K^2``, ``a = |v|``, ``K`` the cross matrix of ``v / a``."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    out = np.eye(3)
    if angle < 1e-12:
        return out
    kx, ky, kz = v[0] / angle, v[1] / angle, v[2] / angle
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    sa, ca = math.sin(angle), 1.0 - math.cos(angle)
    for i in range(3):
        for j in range(3):
            k2 = k[i, 0] * k[0, j] + k[i, 1] * k[1, j] + k[i, 2] * k[2, j]
            out[i, j] += sa * k[i, j] + ca * k2
    return out


@jitable
def level_alignment(specific_force, heading_rad: float) -> np.ndarray:
    """``R_hat`` of a static alignment: roll and pitch that make ``R_hat^T e_3 = f / |f|``
    (``roll = atan2(f_y, f_z)``, ``pitch = atan2(-f_x, sqrt(f_y^2 + f_z^2))``), yaw
    ``heading_rad`` (ZYX Euler angles, rotation world from base)."""
    a0, a1, a2 = specific_force[0], specific_force[1], specific_force[2]
    n0 = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    vx, vy, vz = a0 / n0, a1 / n0, a2 / n0
    return euler_zyx_matrix(math.atan2(vy, vz), math.atan2(-vx, math.sqrt(vy * vy + vz * vz)),
                            heading_rad)


@jitable
def complementary_filter_step(rot, bias, gyro, accel, heading_rad: float, kp: float, ki: float,
                              k_heading: float, dt: float) -> None:
    """One step of the filter of the module docstring, in place on ``rot`` (3x3, ``R_hat``)
    and ``bias`` (3, rad/s). ``gyro`` (rad/s) and ``accel`` (m/s^2, specific force) in base
    frame; ``heading_rad`` the heading aid, NaN for none; gains ``kp`` (rad/s), ``ki``
    (rad/s^2), ``k_heading`` (1/s); ``dt`` (s). A zero specific force (free fall) gives no
    tilt correction."""
    r = rot
    norm = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
    vh = np.array([r[2, 0], r[2, 1], r[2, 2]])          # R_hat^T e_3
    w_acc = np.zeros(3)
    if norm > 0.0:
        w_acc = cross3(accel / norm, vh)
    e_psi = 0.0
    if not math.isnan(heading_rad):
        e_psi = heading_rad - math.atan2(r[1, 0], r[0, 0])
        e_psi = math.atan2(math.sin(e_psi), math.cos(e_psi))
    step = np.empty(3)
    for i in range(3):
        bias[i] -= ki * (w_acc[i] + e_psi * vh[i]) * dt
        step[i] = (gyro[i] - bias[i] + kp * w_acc[i] + k_heading * e_psi * vh[i]) * dt
    r[:, :] = mat3_mat3(r, small_rotation(step))
