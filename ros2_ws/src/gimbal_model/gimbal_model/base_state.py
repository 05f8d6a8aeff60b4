"""Prescribed motion of the gimbal base (the aircraft), as the dynamics consume it."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BaseState:
    """Kinematic state of the base at one instant.

    Attributes
    ----------
    rotation_world_from_base : ndarray (3, 3)
        Attitude ``R_WB`` of the base frame in the world frame (world z up).
    angular_velocity_base_rad_s : ndarray (3,)
        Base angular velocity relative to the world, in the base frame (rad/s).
    angular_acceleration_base_rad_s2 : ndarray (3,)
        Time derivative of the base angular velocity, in the base frame (rad/s^2).
    linear_acceleration_world_m_s2 : ndarray (3,)
        Acceleration of the gimbal centre in the world frame (m/s^2), gravity excluded.
    """

    rotation_world_from_base: np.ndarray
    angular_velocity_base_rad_s: np.ndarray
    angular_acceleration_base_rad_s2: np.ndarray
    linear_acceleration_world_m_s2: np.ndarray

    @staticmethod
    def static() -> 'BaseState':
        """The base at rest, upright (base frame = world frame)."""
        return BaseState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
