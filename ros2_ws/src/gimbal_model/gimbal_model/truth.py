"""Truth model of the gimbal on a moving base: Pinocchio rigid-body dynamics from the URDF.

The base motion enters as prescribed motion of a free-flyer root joint: with the base spatial
acceleration ``a_B`` fixed, the joint rows of ``M(q) [a_B; q_ddot] + h(q, v) = [f_B; tau]`` give

    M_jj q_ddot = tau - F(q_dot) - rnea(q, v, [a_B; 0])_j

(``rnea`` includes gravity, Coriolis and the base's inertial effects). The root translation
velocity is set to zero: a uniform base velocity does not change the joint dynamics (Galilean
invariance), and with zero body velocity Pinocchio's spatial acceleration of the root equals the
classical acceleration of the gimbal centre, ``R_WB^T p_ddot``.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base_state import BaseState
from .params import GimbalParams
from .rotations import quaternion_xyzw


class TruthModel:
    """Forward dynamics ``q_ddot = f(q, q_dot, tau, base)`` of the URDF gimbal (Pinocchio).

    Parameters
    ----------
    params : GimbalParams
        Physical parameters; the Pinocchio model is built from ``params.to_urdf()``, so the URDF
        stays the one source of the physical parameters.
    """

    def __init__(self, params: GimbalParams):
        self.params = params
        self.model = pin.buildModelFromXML(params.to_urdf(), pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array([0.0, 0.0, -params.gravity_m_s2])
        self.data = self.model.createData()
        self.joint_ids = [self.model.getJointId(n) for n in ('azimuth', 'elevation')]
        self.idx_q = [self.model.joints[j].idx_q for j in self.joint_ids]
        self.idx_v = [self.model.joints[j].idx_v for j in self.joint_ids]
        if self.idx_v != [6, 7] or self.idx_q != [7, 8]:
            raise RuntimeError(f'unexpected Pinocchio joint layout {self.idx_q}, {self.idx_v}')
        self._q = pin.neutral(self.model)
        self._v = np.zeros(self.model.nv)
        self._a = np.zeros(self.model.nv)
        self._fc = params.coulomb_friction_nm
        self._b = params.viscous_friction_nm_s_rad
        self._vs = params.friction_smoothing_rad_s

    def _set_base(self, base: BaseState) -> None:
        self._q[3:7] = quaternion_xyzw(np.asarray(base.rotation_world_from_base, dtype=float))
        self._v[3:6] = base.angular_velocity_base_rad_s
        self._a[0:3] = np.asarray(base.rotation_world_from_base).T @ \
            np.asarray(base.linear_acceleration_world_m_s2)
        self._a[3:6] = base.angular_acceleration_base_rad_s2

    def friction_torque(self, qd) -> np.ndarray:
        """Joint friction on the relative rates (N m): ``F_c tanh(q_dot / v_s) + b q_dot``."""
        qd = np.asarray(qd, dtype=float)
        return self._fc * np.tanh(qd / self._vs) + self._b * qd

    def forward_dynamics(self, q, qd, tau, base: BaseState | None = None,
                         friction: bool = True) -> np.ndarray:
        """Joint accelerations (rad/s^2) for joint torques ``tau`` (N m) on a moving base.

        Parameters
        ----------
        q, qd : array_like (2,)
            Joint angles (rad) and relative joint rates (rad/s).
        tau : array_like (2,)
            Motor torques (N m).
        base : BaseState, optional
            Prescribed base motion; default static and upright.
        friction : bool
            Subtract the model's friction from ``tau`` (default); ``False``: ``tau`` is the net
            joint torque, friction already in it.
        """
        self._set_base(BaseState.static() if base is None else base)
        self._q[7:9] = q
        self._v[6:8] = qd
        bias = pin.rnea(self.model, self.data, self._q, self._v, self._a)[6:8]
        mass = pin.crba(self.model, self.data, self._q)[6:8, 6:8]
        rhs = np.asarray(tau, dtype=float)
        if friction:
            rhs = rhs - self.friction_torque(qd)
        rhs = rhs - bias
        # 2x2 symmetric solve by hand (faster than np.linalg.solve for this size).
        m11, m12, m22 = mass[0, 0], mass[0, 1], mass[1, 1]
        det = m11 * m22 - m12 * m12
        return np.array([(m22 * rhs[0] - m12 * rhs[1]) / det, (m11 * rhs[1] - m12 * rhs[0]) / det])

    # Static-base quantities, for checking the closed form.
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia ``D(q)`` (kg m^2) from CRBA."""
        self._set_base(BaseState.static())
        self._q[7:9] = q
        return pin.crba(self.model, self.data, self._q)[6:8, 6:8].copy()

    def coriolis_torque(self, q, qd) -> np.ndarray:
        """``C(q, q_dot) q_dot`` (N m) on a static base: RNEA at zero acceleration and gravity."""
        static = BaseState.static()
        self._set_base(static)
        self._q[7:9] = q
        self._v[6:8] = qd
        with_v = pin.rnea(self.model, self.data, self._q, self._v, self._a)[6:8].copy()
        self._v[6:8] = 0.0
        without_v = pin.rnea(self.model, self.data, self._q, self._v, self._a)[6:8].copy()
        return with_v - without_v

    def gravity_torque(self, q, rotation_world_from_base=None) -> np.ndarray:
        """Gravity torque (N m) with the base at attitude ``R_WB`` and at rest."""
        base = BaseState.static() if rotation_world_from_base is None else BaseState(
            np.asarray(rotation_world_from_base), np.zeros(3), np.zeros(3), np.zeros(3))
        self._set_base(base)
        self._q[7:9] = q
        self._v[6:8] = 0.0
        return pin.rnea(self.model, self.data, self._q, self._v, self._a)[6:8].copy()
