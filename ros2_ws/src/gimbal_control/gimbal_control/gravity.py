"""The gravity the controller's model compensates, from the base IMU (ROS-free).

The laws' gravity and imbalance term is ``g(q)`` of eq. (4) for a gravity vector ``g_B`` in the
base frame (:func:`gimbal_model.dynamics.gravity_kernel`: ``-g_B . (z x R h)`` per joint).
``gravity_compensation`` chooses ``g_B``:

* ``upright``: ``[0, 0, -g]``, the base assumed level (the paper's model; the default);
* ``attitude``: ``R_hat^T [0, 0, -g]`` from the IMU's attitude: the measured base tilt;
* ``specific_force``: ``-f_B``, minus the accelerometer's specific force. On a base that also
  accelerates, ``f_B = R^T (a - g_W)``, and the torque of the mass imbalance is
  ``h x (R^T a - g_B)``: with ``-f_B`` in place of ``g_B`` the model's term cancels the
  vibration and manoeuvre torques on the imbalance as well as the tilted gravity (with the
  accelerometer's noise and bias).

Every path calls :func:`gravity_base_kernel` with the IMU sample of the step (the Python loop
and the node through :meth:`ControlLaw.set_gravity_base`, the compiled loop in place).
"""
from __future__ import annotations

import numpy as np

from gimbal_model.jit import jitable

GRAVITY_COMPENSATION = ('upright', 'attitude', 'specific_force')
GRAVITY_UPRIGHT, GRAVITY_ATTITUDE, GRAVITY_SPECIFIC_FORCE = range(3)


@jitable
def gravity_base_kernel(mode: int, rotation_world_from_base, specific_force_m_s2,
                        gravity_m_s2: float, out) -> None:
    """Write the compensated gravity ``g_B`` (m/s^2, base frame) of ``mode`` into ``out`` (3,);
    ``GRAVITY_UPRIGHT`` leaves ``out`` as it is."""
    if mode == GRAVITY_ATTITUDE:
        for i in range(3):
            out[i] = -gravity_m_s2 * rotation_world_from_base[2, i]
    elif mode == GRAVITY_SPECIFIC_FORCE:
        for i in range(3):
            out[i] = -specific_force_m_s2[i]


class GravityCompensation:
    """``gravity_compensation`` of one controller: turns IMU samples into ``g_B`` for the laws.

    Parameters
    ----------
    mode : str
        One of :data:`GRAVITY_COMPENSATION`.
    gravity_m_s2 : float
        Gravity magnitude of the controller's model.
    """

    def __init__(self, mode: str, gravity_m_s2: float):
        if mode not in GRAVITY_COMPENSATION:
            raise ValueError(f'gravity_compensation must be one of {GRAVITY_COMPENSATION}, got '
                             f'{mode!r}')
        self.mode, self.code, self.gravity = mode, GRAVITY_COMPENSATION.index(mode), gravity_m_s2
        self.gravity_base = np.array([0.0, 0.0, -gravity_m_s2])

    @property
    def active(self) -> bool:
        """True unless ``upright``: IMU samples change the compensated gravity."""
        return self.code != GRAVITY_UPRIGHT

    def update(self, controller, rotation_world_from_base, specific_force_m_s2) -> None:
        """Set ``controller``'s (a law or a :class:`LawSelector`) gravity from one IMU sample."""
        if not self.active:
            return
        gravity_base_kernel(self.code, np.asarray(rotation_world_from_base, dtype=float),
                            np.asarray(specific_force_m_s2, dtype=float), self.gravity,
                            self.gravity_base)
        controller.set_gravity_base(self.gravity_base)
