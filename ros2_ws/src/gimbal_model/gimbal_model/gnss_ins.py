"""A loosely coupled GNSS/INS: strapdown attitude and velocity from a gyro and accelerometer,
corrected by GNSS velocity and a heading aid through an error-state (multiplicative) Kalman
filter that also estimates both sensors' biases. ROS-free and jitable.

It is the navigation solution a GNSS-aided AHRS or INS of an aircraft outputs (P. D. Groves,
*Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems*, 2nd ed., 2013,
ch. 14, the loosely coupled integration; J. Sola, "Quaternion kinematics for the error-state
Kalman filter", 2017, for the error-state form). Unlike the complementary filter of
:mod:`gimbal_model.attitude_filter`, it separates a tilt error from an accelerometer bias: both
give the same specific-force error while the vehicle holds its heading (``b_a / g``, the
alignment error), and different ones once it turns, because the bias turns with the body and
the tilt error does not.

Nominal state: ``R_hat`` (rotation world from base), ``v_hat`` (m/s, world), gyro bias
``b_g`` (rad/s), accelerometer bias ``b_a`` (m/s^2), both in the base frame, and the gyro's
scale-factor and misalignment error ``S_hat`` (3, 3; the gyro measures ``(I + S) omega + b_g``,
Groves section 4.4). With ``omega_m`` the gyro and ``f_m`` the accelerometer (base frame),
``omega_c = (I - S_hat) (omega_m - b_g)`` (first order in ``S``) and ``g_W = [0, 0, -g]``:

    R_hat <- R_hat Exp(omega_c dt),   v_hat <- v_hat + (R_hat (f_m - b_a) + g_W) dt

Error state ``x = [dv, phi, db_a, db_g, dS]`` (21; ``dS`` row-major), with ``R = (I + [phi
x]) R_hat`` (``phi`` in the world frame), ``dv = v - v_hat``, ``db = b - b_hat``, ``dS = S -
S_hat``; its dynamics (the linearization of the above about the estimate)

    dv'   = -[(R_hat f) x] phi - R_hat db_a - R_hat n_a
    phi'  = -R_hat db_g - R_hat dS omega_c - R_hat n_g
    db_a' = w_a,  db_g' = w_g,  dS' = 0

propagate the covariance over a few samples at a time (:func:`ins_propagate_covariance`:
``Phi = I + A T + (A T)^2 / 2`` at the interval's mean, ``Q = diag(N_a^2, N_g^2, W_a^2, W_g^2,
W_S^2) T``; ``N``: white-noise densities, ``W``: random-walk densities). Measurements, taken as
sequential scalar updates: GNSS velocity ``v_G = v + n_v`` (``H = [I 0 0 0 0]``) and the
heading ``psi = atan2(R_10, R_00) + n_psi``, whose linearization in ``phi`` is
``d psi = phi_z - (R_00 R_20 phi_x + R_10 R_20 phi_y) / (R_00^2 + R_10^2)``. After an epoch's
updates the error estimate is injected into the nominal state (``R_hat <- Exp(phi) R_hat``)
and reset; the covariance reset's ``phi`` Jacobian (``I - [phi/2 x]``) is left out (second
order).

Closed forms it meets (``tests/test_gnss_ins.py``, through :class:`gimbal_sim.imu.ImuModel`): at
rest only ``phi + J (b_a - b_a_hat) / g`` is observed (``J`` the horizontal quarter turn), so a
level alignment's tilt ``b_a / g`` stays, while the gyro bias is found from the zero velocity;
turning, the bias turns with the body and the tilt does not, and both are found; in a steady turn
at ``W`` a gyro misalignment ``S`` is a constant body-frame rate error ``S omega``, whose tilt
``|(R S R^T W e_3)_horizontal| / W`` turns with the body like an accelerometer bias and stays:
one turn rate cannot tell ``S omega`` from a gyro bias, a tilt and an accelerometer bias
together. Turns both ways (``omega`` of both signs: the ``calibration_s`` manoeuvre of
:class:`gimbal_sim.imu.ImuModel`) separate ``S omega`` from the gyro bias. What they leave is
the rotation ``a`` of the gyro axes against the accelerometers' (``(S - S^T) / 2 = [a x]``): the
filter takes the gyro axes for the body's, and while the specific force stays on the body z
axis at one magnitude (level coordinated turns, either way round) an accelerometer bias
explains the difference, so the roll error is ``-a_x``; a heave (the specific force's
magnitude changing) separates them.
"""
from __future__ import annotations

import math

import numpy as np

from .attitude_filter import small_rotation
from .jit import jitable

#: Size of the error state and the offsets of its blocks.
INS_STATES = 21
DV, PHI, BA, BG, MS = 0, 3, 6, 9, 12
#: Length of the running sums of :func:`ins_mechanize`: ``R_hat f`` (3), ``R_hat`` (9),
#: ``omega_c`` (3), the count.
INS_MEAN = 16


@jitable
def ins_mechanize(rot, vel, bias_g, bias_a, scale_g, gyro, accel, gravity: float, dt: float,
                  mean) -> None:
    """The strapdown step of the module docstring, in place on the nominal state: ``rot`` (3,
    3), ``vel`` (3,), with the bias estimates ``bias_g``, ``bias_a`` (3,) and the gyro's
    scale-factor and misalignment estimate ``scale_g`` (3, 3); ``gyro`` (rad/s) and ``accel``
    (m/s^2) the measurements (base frame); ``gravity`` (m/s^2); ``dt`` (s). Adds this step's
    ``R_hat (f_m - b_a)``, ``R_hat`` and ``omega_c`` to the running sums ``mean``
    (:data:`INS_MEAN`) that :func:`ins_propagate_covariance` takes."""
    f = np.empty(3)
    u = np.empty(3)
    w = np.empty(3)
    for i in range(3):
        f[i] = accel[i] - bias_a[i]
        u[i] = gyro[i] - bias_g[i]
    for i in range(3):
        w[i] = u[i] - (scale_g[i, 0] * u[0] + scale_g[i, 1] * u[1] + scale_g[i, 2] * u[2])
        mean[12 + i] += w[i]
        w[i] *= dt
    fw = rot @ f                                     # specific force, world frame
    vel[0] += fw[0] * dt
    vel[1] += fw[1] * dt
    vel[2] += (fw[2] - gravity) * dt
    for i in range(3):
        mean[i] += fw[i]
        for j in range(3):
            mean[3 + 3 * i + j] += rot[i, j]
    mean[15] += 1.0
    rot[:, :] = rot @ small_rotation(w)


@jitable
def ins_propagate_covariance(cov, mean, noise_psd, dt: float) -> None:
    """Propagate ``cov`` (:data:`INS_STATES` square) over the steps summed in ``mean``
    (:func:`ins_mechanize`; reset here), ``T = n dt``: ``P <- Phi P Phi^T + Q T`` with ``Phi =
    I + A T + (A T)^2 / 2``, ``A`` the error dynamics of the module docstring at the interval's
    mean ``R_hat f``, ``R_hat`` and ``omega_c`` (a few ms: the vehicle's attitude, acceleration
    and rate barely change over it), and ``Q = diag(N_a^2, N_g^2, W_a^2, W_g^2, W_S^2)`` from
    ``noise_psd`` (5,: (m/s^2)^2/Hz, (rad/s)^2/Hz, (m/s^3)^2/Hz, (rad/s^2)^2/Hz, 1/s)."""
    n = mean[15]
    if n <= 0.0:
        return
    span = n * dt
    fw = mean[0:3] / n
    a = np.zeros((INS_STATES, INS_STATES))
    a[DV + 0, PHI + 1], a[DV + 0, PHI + 2] = fw[2], -fw[1]      # -[fw x]
    a[DV + 1, PHI + 0], a[DV + 1, PHI + 2] = -fw[2], fw[0]
    a[DV + 2, PHI + 0], a[DV + 2, PHI + 1] = fw[1], -fw[0]
    for i in range(3):
        for j in range(3):
            r = mean[3 + 3 * i + j] / n
            a[DV + i, BA + j] = -r
            a[PHI + i, BG + j] = -r
            for k in range(3):   # -R_hat dS omega_c: d/d dS[j, k] of row i is -R_ij w_k
                a[PHI + i, MS + 3 * j + k] = -r * mean[12 + k] / n
    at = a * span
    phi = np.eye(INS_STATES) + at + 0.5 * (at @ at)
    p = phi @ cov @ phi.T
    for blk in range(4):
        for i in range(3):
            p[3 * blk + i, 3 * blk + i] += noise_psd[blk] * span
    for i in range(9):
        p[MS + i, MS + i] += noise_psd[4] * span
    cov[:, :] = 0.5 * (p + p.T)
    mean[:] = 0.0


@jitable
def ins_scalar_update(cov, dx, h, innovation: float, variance: float) -> None:
    """One scalar measurement ``z = h x + n`` (``var(n) = variance``) of the error state: the
    Kalman update of the accumulated estimate ``dx`` (:data:`INS_STATES`,) and of ``cov`` in
    place (Joseph form, ``P <- (I - k h) P (I - k h)^T + k r k^T``), with ``innovation = z - h
    dx``."""
    ph = cov @ h
    s = h @ ph + variance
    if s <= 0.0:
        return
    k = ph / s
    for i in range(INS_STATES):
        dx[i] += k[i] * innovation
    ikh = np.eye(INS_STATES) - np.outer(k, h)
    cov[:, :] = ikh @ cov @ ikh.T + variance * np.outer(k, k)


@jitable
def ins_correct(rot, vel, bias_g, bias_a, scale_g, cov, v_meas, sigma_v: float,
                heading_rad: float, sigma_heading: float) -> None:
    """One aiding epoch: the GNSS velocity ``v_meas`` (m/s, world; ``sigma_v`` its noise std)
    and, unless NaN, the heading ``heading_rad`` (``sigma_heading``, rad), sequential scalar
    updates (:func:`ins_scalar_update`), then the injection of the module docstring."""
    dx = np.zeros(INS_STATES)
    h = np.zeros(INS_STATES)
    for i in range(3):
        h[:] = 0.0
        h[DV + i] = 1.0
        ins_scalar_update(cov, dx, h, v_meas[i] - vel[i] - dx[DV + i], sigma_v * sigma_v)
    if not math.isnan(heading_rad):
        r00, r10, r20 = rot[0, 0], rot[1, 0], rot[2, 0]
        n = r00 * r00 + r10 * r10
        if n > 1e-9:   # the heading is defined (the base x axis is not vertical)
            h[:] = 0.0
            h[PHI + 0] = -r00 * r20 / n
            h[PHI + 1] = -r10 * r20 / n
            h[PHI + 2] = 1.0
            e = heading_rad - math.atan2(r10, r00)
            e = math.atan2(math.sin(e), math.cos(e))
            ins_scalar_update(cov, dx, h, e - (h @ dx), sigma_heading * sigma_heading)
    for i in range(3):
        vel[i] += dx[DV + i]
        bias_a[i] += dx[BA + i]
        bias_g[i] += dx[BG + i]
        for j in range(3):
            scale_g[i, j] += dx[MS + 3 * i + j]
    rot[:, :] = small_rotation(dx[PHI:PHI + 3]) @ rot
