"""Direct and hybrid LOS stabilization (issue #15): the joint reference from a rate gyro on the
payload (``/gimbal/payload_imu``, frame ``camera_link``) instead of the base IMU.

Indirect stabilization (:mod:`los_stabilizer.stabilization`, the paper's section 5) measures
the base and computes where the joints must go; the LOS is only as still as that computation
and the inner loop's tracking of it. Direct stabilization measures the LOS itself: the payload
gyro senses the LOS frame's inertial rate ``omega_C`` (camera frame), whatever moved it (base
motion through friction, the cable, imbalance, the drive's errors).

**The payload attitude.** ``R_WC`` (camera frame in the world) is integrated from the payload
gyro, ``R_WC <- R_WC exp([omega_C dt]x)`` (:func:`propagate_attitude_into`, Rodrigues' formula,
exact for a rate constant over ``dt``). It is aligned once, when the mode starts, to what the
indirect path knows, ``R_WB R_0^2(q) R_2C`` (base attitude, encoders, the URDF's camera joint),
so that the joint reference does not jump. ``direct`` uses nothing else: its LOS drifts with
the payload gyro's bias (``b t``). ``hybrid`` pulls it back toward that base-IMU attitude with a
first-order complementary correction of time constant ``tau_h`` (``hybrid.time_constant_s``),

    R_WC <- R_WC exp([k h delta]x),   delta = vee((E - E^T) / 2),   E = R_WC^T R_WB R_0^2 R_2C,

``k = 1 / tau_h``, ``h = min(dt, tau_h)``: the base IMU feeds the LOS reference forward below
``1 / (2 pi tau_h)`` (no drift: the LOS stays referenced to the INS), the payload gyro closes
the loop above it.

**The joint reference.** From the payload attitude and gyro and the encoders ``(q, q_dot)``,
the base motion the payload has seen is

    R_WB~ = R_WC R_2C^T R_0^2(q)^T,     omega_B~ = R_0^2 R_2C omega_C - q1_dot z0 - q2_dot z1,

(:func:`payload_base_motion`; ``z0``, ``z1`` the joint axes in the base frame, eq. (1)) and
the reference is the indirect formula of :mod:`los_stabilizer.stabilization` on these, with
no base angular-acceleration term:

    q_d = IK(u_B),  qd_d = J^+ u_B_dot,  qdd_d = J^+ (u_B_ddot - J_dot qd_d),
    u_B = R~^T u_W,  u_B_dot = R~^T u_W_dot - omega_B~ x u_B,
    u_B_ddot = R~^T u_W_ddot - omega_B~ x (R~^T u_W_dot) - omega_B~ x u_B_dot.

Then the law's errors are the LOS's own: ``e = q_d - q = J^+ (u_target - u_LOS)`` to first
order, the LOS pointing error from the payload attitude, and ``e_dot = qd_d - q_dot =
J^+ (u_W_dot - omega_C x u)`` in base axes, the LOS rate error from the payload gyro (the
encoder rates cancel: ``J q_dot = (q1_dot z0 + q2_dot z1) x u``).

**The rate loop** is therefore the law itself, acting on inertial errors. For the
computed-torque PID with an exact model, per cross-LOS axis of inertia ``J``,

    theta'' + K_D theta' + K_P theta + K_I int theta = d / J,

``theta`` the LOS error, ``d`` the torque the model does not know. A disturbance that comes
from the base rate through an unmodelled viscous friction ``b`` (``d = b (omega_B - theta')``
along the axis) is attenuated as

    S(s) = theta' / omega_B = b s^2 / (J s^3 + (J K_D + b) s^2 + J K_P s + J K_I),

a rate loop of bandwidth about ``K_D`` (rad/s; the tuned gains: ``(s + 30)^3``, crossover
about 5 Hz) with the integral ``K_P`` and double integral ``K_I`` of the rate error
(``tests/test_direct_stabilization.py`` checks ``S(j omega)`` at a few frequencies). The
robust and adaptive laws act on the same errors with their own terms.

**Why no base angular acceleration.** The indirect formula adds ``-alpha_B x u_B`` to
``u_B_ddot``: the joint acceleration the base's acceleration demands. The laws' model is the
fixed-base one (``tau = D(q) y + N(q, q_dot)``), while the plant's base acceleration already
acts on the links through their inertia (a payload on frictionless joints stays still in
inertial space): fed forward through ``D(q)``, that term is applied twice. On the ideal world
with the tuned gains, removing it from the indirect reference improves its isolation from
-42 to -63 dB at 1 Hz and from -4 to -23 dB at 10 Hz (pitch, computed torque). ``indirect``
keeps the paper's formula; ``direct`` and ``hybrid`` leave the term out (the base IMU's
specific force still reaches the controller's gravity term, ``gravity_compensation``).

**Anti-windup.** The LOS error is computed from the attitude, not integrated from the rate
error, so the outer loop has no integrator to wind up: at a joint limit the elevation
reference is clamped (:func:`los_stabilizer.stabilization.joint_reference_kernel`) and the
law's integral uses its conditional integration and error clamp (``max_error_rad``).
"""
from __future__ import annotations

import math

import numpy as np

from gimbal_model.jit import jitable, kernel
from gimbal_model.kinematics import camera_motion, link_rotations

from .stabilization import base_frame_los_kernel, joint_reference_kernel

#: The ``stabilization`` modes: the LOS target taken in the base frame; the paper's indirect
#: scheme (base IMU); the payload gyro alone; the payload gyro with the base IMU's attitude.
STABILIZATION_MODES = ('off', 'indirect', 'direct', 'hybrid')
#: Modes that need the payload gyro.
PAYLOAD_MODES = ('direct', 'hybrid')
#: ``stabilization`` values of existing scripts and bags (the parameter was a bool).
STABILIZATION_ALIASES = {True: 'indirect', False: 'off'}


class PayloadReferenceError(ValueError):
    """A payload mode without what it needs (the message says what)."""


def stabilization_mode(value) -> str:
    """The mode of a ``stabilization`` value: a mode name, or ``true``/``false`` (as
    ``indirect``/``off``). Raises :class:`PayloadReferenceError` for anything else."""
    if isinstance(value, bool):
        return STABILIZATION_ALIASES[value]
    if value in STABILIZATION_MODES:
        return value
    raise PayloadReferenceError(f'stabilization must be one of {", ".join(STABILIZATION_MODES)} '
                                f'(or true/false for indirect/off), got {value!r}')


@jitable
def propagate_attitude_into(r, wx: float, wy: float, wz: float, h: float) -> None:
    """``r <- r exp([w h]x)`` in place (``w`` in the frame of ``r``'s columns, rad/s; ``h`` s):
    Rodrigues' formula ``I + sin(a)/a K + (1 - cos a)/a^2 K^2``, ``K = [w h]x``, ``a = |w| h``
    (series below 1e-8 rad)."""
    ax, ay, az = wx * h, wy * h, wz * h
    a2 = ax * ax + ay * ay + az * az
    if a2 < 1e-16:
        s, c = 1.0, 0.5
    else:
        a = math.sqrt(a2)
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a2
    # E = I + s K + c K^2, K = [[0, -az, ay], [az, 0, -ax], [-ay, ax, 0]]
    e00 = 1.0 - c * (ay * ay + az * az)
    e11 = 1.0 - c * (ax * ax + az * az)
    e22 = 1.0 - c * (ax * ax + ay * ay)
    e01 = -s * az + c * ax * ay
    e10 = s * az + c * ax * ay
    e02 = s * ay + c * ax * az
    e20 = -s * ay + c * ax * az
    e12 = -s * ax + c * ay * az
    e21 = s * ax + c * ay * az
    for i in range(3):
        r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
        r[i, 0] = r0 * e00 + r1 * e10 + r2 * e20
        r[i, 1] = r0 * e01 + r1 * e11 + r2 * e21
        r[i, 2] = r0 * e02 + r1 * e12 + r2 * e22


@jitable
def payload_attitude_kernel(r_wc, omega_cam, dt: float, r_ref, gain_per_s: float) -> None:
    """One payload-attitude step in place: integrate the gyro ``omega_cam`` (rad/s, camera
    frame) over ``dt`` (s), then, for ``gain_per_s > 0`` (hybrid), the complementary
    correction toward ``r_ref`` (``R_WB R_0^2 R_2C`` from the base IMU) of the module
    docstring, ``h = min(dt, 1 / gain)``."""
    if dt > 0.0:
        propagate_attitude_into(r_wc, omega_cam[0], omega_cam[1], omega_cam[2], dt)
    if gain_per_s > 0.0 and dt > 0.0:
        e = r_wc.T @ r_ref
        k = gain_per_s * min(dt, 1.0 / gain_per_s)
        propagate_attitude_into(r_wc, 0.5 * (e[2, 1] - e[1, 2]), 0.5 * (e[0, 2] - e[2, 0]),
                                0.5 * (e[1, 0] - e[0, 1]), k)


@jitable
def camera_attitude(rotation_world_from_base, q, r_2c) -> np.ndarray:
    """``R_WC = R_WB R_0^2(q) R_2C``: the camera frame in the world from a base attitude and
    the joint angles (:func:`gimbal_model.kinematics.camera_motion`)."""
    rot, _ = camera_motion(rotation_world_from_base, np.zeros(3), q, np.zeros(2), r_2c)
    return rot


@jitable
def payload_base_motion(r_wc, omega_cam, q, qd, r_2c) -> tuple:
    """``(R_WB~, omega_B~)``: the base attitude and body rate (base frame, rad/s) the payload
    attitude, the payload gyro and the encoders imply (module docstring)."""
    r01, r02 = link_rotations(q)
    r0c = r02 @ r_2c
    rot = r_wc @ r0c.T
    w = r0c @ omega_cam
    omega = np.empty(3)
    for i in range(3):
        omega[i] = w[i] - qd[1] * r01[i, 2]
    omega[2] -= qd[0]
    return rot, omega


@jitable
def payload_reference_kernel(u_w, u_w_dot, u_w_ddot, r_wc, omega_cam, q, qd, r_2c,
                             previous_azimuth: float, el_lo: float, el_hi: float,
                             max_rate: float, max_acc: float, damping0: float,
                             region: float) -> tuple:
    """``(q_d, qd_d, qdd_d)`` of the direct/hybrid reference (module docstring) from the
    payload attitude ``r_wc`` (already stepped for this sample), the payload gyro, and the
    encoders ``q`` (rad), ``qd`` (rad/s)."""
    rot, omega = payload_base_motion(r_wc, omega_cam, q, qd, r_2c)
    u, u_dot, u_ddot = base_frame_los_kernel(u_w, u_w_dot, u_w_ddot, rot, omega, np.zeros(3))
    return joint_reference_kernel(u, u_dot, u_ddot, previous_azimuth, el_lo, el_hi, max_rate,
                                  max_acc, damping0, region)


class PayloadAttitude:
    """The payload attitude ``R_WC`` of the module docstring (ROS-free state holder).

    Parameters
    ----------
    camera_rotation : array (3, 3)
        ``R_2C``: the camera frame in the elevation link's D-H frame 2 (the URDF's ``camera``
        joint, :class:`gimbal_model.frames.GimbalFrames`).
    """

    def __init__(self, camera_rotation):
        self.r_2c = np.ascontiguousarray(camera_rotation, dtype=float)
        if self.r_2c.shape != (3, 3) or not np.allclose(self.r_2c.T @ self.r_2c, np.eye(3),
                                                        atol=1e-9):
            raise PayloadReferenceError('camera_rotation must be a 3x3 rotation')
        self.r_wc = np.eye(3)
        self.aligned = False
        self._step = kernel(payload_attitude_kernel)
        self._camera = kernel(camera_attitude)

    def reference_attitude(self, rotation_world_from_base, q) -> np.ndarray:
        """``R_WB R_0^2(q) R_2C``: where the base IMU and the encoders put the camera."""
        return self._camera(np.ascontiguousarray(rotation_world_from_base, dtype=float),
                            np.asarray(q, dtype=float), self.r_2c)

    def align(self, rotation_world_from_base, q) -> None:
        """Set ``R_WC`` to :meth:`reference_attitude` (when a payload mode starts)."""
        self.r_wc = self.reference_attitude(rotation_world_from_base, q)
        self.aligned = True

    def update(self, omega_cam, dt: float, rotation_world_from_base, q,
               gain_per_s: float) -> None:
        """Integrate the gyro sample ``omega_cam`` (rad/s) over ``dt`` (s); with
        ``gain_per_s > 0`` correct toward the base IMU's attitude (hybrid)."""
        if not self.aligned:
            raise PayloadReferenceError('payload attitude not aligned')
        ref = (self.reference_attitude(rotation_world_from_base, q) if gain_per_s > 0.0
               else self.r_wc)
        self._step(self.r_wc, np.asarray(omega_cam, dtype=float), float(dt), ref,
                   float(gain_per_s))
