"""The gimbal on a moving base, in closed form: Newton-Euler about the gimbal centre (the truth
side of the compiled plant, :mod:`gimbal_sim.compiled_plant`).

The base (an aircraft) rotates with ``R_WB(t)``, ``omega_B``, ``alpha_B`` and its gimbal centre
accelerates with ``a_O``; both joint axes pass through the centre, so ``D(q)`` of
:mod:`gimbal_model.dynamics` is unchanged and the base motion enters only the bias torque
(eq. (5) with a moving base). Tested against Pinocchio's free-flyer model
(:mod:`gimbal_model.truth`) to 1e-10 (``tests/test_compiled_loop.py``).
"""
from __future__ import annotations

import numpy as np

from .dynamics import (MODEL_G, MODEL_H1, MODEL_H2, MODEL_J1, MODEL_J2, MODEL_VS, friction_kernel,
                       solve_mass_matrix_tuple)
from .jit import jitable
from .kinematics import link_rotation_tuples
from .vec3 import cross_tuple, mat3t_vec_tuple, mat9_vec_tuple, mat9t_vec_tuple


@jitable
def _link_torque(m, j_off: int, h_off: int, r, w, a, lin) -> tuple:
    """Torque about the centre that link ``i`` needs, in its own frame ``i``:
    ``n = J a + w x J w + h x lin`` with ``w``, ``a``, ``lin`` (tuples, base coordinates)
    rotated into the link frame by ``r = R_0^i`` (a row-major 9-tuple; ``J``, ``h`` at offsets
    of the model array)."""
    w0, w1, w2 = mat9t_vec_tuple(r, w[0], w[1], w[2])
    a0, a1, a2 = mat9t_vec_tuple(r, a[0], a[1], a[2])
    l0, l1, l2 = mat9t_vec_tuple(r, lin[0], lin[1], lin[2])
    j = j_off
    jw0 = m[j] * w0 + m[j + 1] * w1 + m[j + 2] * w2
    jw1 = m[j + 3] * w0 + m[j + 4] * w1 + m[j + 5] * w2
    jw2 = m[j + 6] * w0 + m[j + 7] * w1 + m[j + 8] * w2
    c0, c1, c2 = cross_tuple(w0, w1, w2, jw0, jw1, jw2)
    g0, g1, g2 = cross_tuple(m[h_off], m[h_off + 1], m[h_off + 2], l0, l1, l2)
    return (m[j] * a0 + m[j + 1] * a1 + m[j + 2] * a2 + c0 + g0,
            m[j + 3] * a0 + m[j + 4] * a1 + m[j + 5] * a2 + c1 + g1,
            m[j + 6] * a0 + m[j + 7] * a1 + m[j + 8] * a2 + c2 + g2)


@jitable
def moving_base_bias_tuple(m, q1: float, q2: float, q1d: float, q2d: float,
                           rotation_world_from_base, omega_b, alpha_b, accel_world) -> tuple:
    """:func:`moving_base_bias` on scalars, as a tuple (no allocation: the plant's per-stage
    form)."""
    r01, r02 = link_rotation_tuples(q1, q2)
    z1 = (r01[2], r01[5], r01[8])
    lin = mat3t_vec_tuple(rotation_world_from_base, accel_world[0], accel_world[1],
                          accel_world[2] + m[MODEL_G])
    w1 = (omega_b[0], omega_b[1], omega_b[2] + q1d)
    a1 = (alpha_b[0] + q1d * omega_b[1], alpha_b[1] - q1d * omega_b[0], alpha_b[2])  # w_B x z0
    w2 = (w1[0] + q2d * z1[0], w1[1] + q2d * z1[1], w1[2] + q2d * z1[2])
    c = cross_tuple(w1[0], w1[1], w1[2], z1[0], z1[1], z1[2])
    a2 = (a1[0] + q2d * c[0], a1[1] + q2d * c[1], a1[2] + q2d * c[2])
    n2l = _link_torque(m, MODEL_J2, MODEL_H2, r02, w2, a2, lin)   # frame 2
    n1l = _link_torque(m, MODEL_J1, MODEL_H1, r01, w1, a1, lin)   # frame 1
    n2 = mat9_vec_tuple(r02, n2l[0], n2l[1], n2l[2])
    n1z = r01[6] * n1l[0] + r01[7] * n1l[1] + r01[8] * n1l[2]
    return n1z + n2[2], z1[0] * n2[0] + z1[1] * n2[1] + z1[2] * n2[2]


@jitable
def moving_base_bias(m, q, qd, rotation_world_from_base, omega_b, alpha_b,
                     accel_world) -> np.ndarray:
    """Joint torques (N m) that hold ``q_ddot = 0`` on a moving base, friction excluded.

    Newton-Euler about the gimbal centre ``O`` (fixed in the base), vectors in base coordinates:
    ``w1 = w_B + q1_dot z0``, ``a1 = alpha_B + q1_dot (w_B x z0)``, ``w2 = w1 + q2_dot z1``,
    ``a2 = a1 + q2_dot (w1 x z1)``; per link ``n_i = J_i a_i + w_i x J_i w_i + h_i x (a_O - g)``
    (Euler's equation about an accelerating point), ``tau_2 = z1 . n_2``,
    ``tau_1 = z0 . (n_1 + n_2)``. With ``w_B = alpha_B = 0`` this is ``C(q, q_dot) q_dot + g(q)``
    of eq. (5). The truth model (:mod:`gimbal_model.truth`, Pinocchio) is the test oracle.

    Parameters
    ----------
    m : ndarray
        :func:`gimbal_model.dynamics.model_array`.
    q, qd : array (2,)
        Joint angles (rad) and relative rates (rad/s).
    rotation_world_from_base : array (3, 3)
        ``R_WB``.
    omega_b, alpha_b : array (3,)
        Base angular velocity (rad/s) and its derivative (rad/s^2), base frame.
    accel_world : array (3,)
        Acceleration of the gimbal centre (m/s^2), world frame, gravity excluded.
    """
    return np.array(moving_base_bias_tuple(m, q[0], q[1], qd[0], qd[1], rotation_world_from_base,
                                           omega_b, alpha_b, accel_world))


@jitable
def moving_base_accel_tuple(m, q1: float, q2: float, q1d: float, q2d: float, tau1: float,
                            tau2: float, rotation_world_from_base, omega_b, alpha_b,
                            accel_world) -> tuple:
    """:func:`moving_base_joint_dynamics` on scalars, as a tuple (the plant's per-stage form)."""
    b1, b2 = moving_base_bias_tuple(m, q1, q2, q1d, q2d, rotation_world_from_base, omega_b,
                                    alpha_b, accel_world)
    return solve_mass_matrix_tuple(m, q2, tau1 - b1, tau2 - b2)


@jitable
def moving_base_joint_dynamics(m, q, qd, tau_joint, rotation_world_from_base, omega_b, alpha_b,
                               accel_world) -> np.ndarray:
    """``q_ddot = D(q)^-1 (tau_joint - bias)`` (rad/s^2) on a moving base, eq. (5), for the net
    joint torque ``tau_joint`` (N m: motor torque minus friction and any other joint load).

    ``bias`` is :func:`moving_base_bias`; ``D`` does not depend on the base motion (both axes
    pass through the centre).
    """
    return np.array(moving_base_accel_tuple(m, q[0], q[1], qd[0], qd[1], tau_joint[0],
                                            tau_joint[1], rotation_world_from_base, omega_b,
                                            alpha_b, accel_world))


@jitable
def moving_base_forward_dynamics(m, q, qd, tau, rotation_world_from_base, omega_b, alpha_b,
                                 accel_world) -> np.ndarray:
    """:func:`moving_base_joint_dynamics` with the model's own friction
    ``F = F_c tanh(q_dot / v_s) + b q_dot``: ``q_ddot = D(q)^-1 (tau - F(q_dot) - bias)``."""
    fr = friction_kernel(m, qd, m[MODEL_VS])
    return moving_base_joint_dynamics(m, q, qd, np.array([tau[0] - fr[0], tau[1] - fr[1]]),
                                      rotation_world_from_base, omega_b, alpha_b, accel_world)
