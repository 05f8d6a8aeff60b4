"""The payload IMU: a rate gyro and accelerometer on the camera (``camera_link``), for direct
LOS stabilization (issue #15).

Its motion is the elevation link's: attitude ``R_W,cam = R_WB R_0^2(q) R_2,cam`` and inertial
rate ``omega_cam = R_2,cam^T omega_2`` (the elevation link's inertial rate ``omega_2``,
:func:`gimbal_model.kinematics.camera_motion`; ``R_2,cam`` the URDF's fixed
``camera`` joint, :class:`gimbal_model.frames.GimbalFrames`). The sensor sits at the gimbal
centre: the accelerometer sees the centre's acceleration, not the lever arm of the lens offset
(a few centimetres; its centripetal term is below 1e-3 m/s^2 at the base rates here). The
errors are those of an :class:`gimbal_sim.imu.ImuModel` of the chosen grade, its own seed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_one_of, require_positive
from gimbal_model.base_state import BaseState
from gimbal_model.frames import CAMERA_FRAME
from gimbal_model.jit import kernel
from gimbal_model.kinematics import camera_motion

from .imu import ImuModel
from .imu_config import IMU_GRADES, ImuConfig

#: The topic and frame of the payload IMU.
PAYLOAD_IMU_TOPIC = '/gimbal/payload_imu'
PAYLOAD_FRAME = CAMERA_FRAME


_camera_motion = kernel(camera_motion)


class PayloadImuError(ValueError):
    """Invalid payload IMU settings."""


@dataclass(frozen=True)
class PayloadImuConfig:
    """The simulator's ``payload_imu.*`` parameters.

    Attributes
    ----------
    enabled : bool
        Simulate and publish the payload IMU.
    grade : str
        One of :data:`gimbal_sim.imu_config.IMU_GRADES` but ``custom`` (datasheet-class presets).
    rate_hz : float
        Sample rate (Hz); must divide the simulator's rate.
    seed : int
        Its noise seed (independent of the base IMU's).
    """

    enabled: bool = False
    grade: str = 'tactical'
    rate_hz: float = 1000.0
    seed: int = 17

    def __post_init__(self):
        require_one_of('payload_imu.grade', self.grade, IMU_GRADES[1:], PayloadImuError)
        require_positive(self, ('rate_hz',), PayloadImuError, prefix='payload_imu.')

    def imu_config(self) -> ImuConfig:
        """The error model of this grade (:class:`gimbal_sim.imu_config.ImuConfig`)."""
        return ImuConfig(rate_hz=self.rate_hz, grade=self.grade, seed=self.seed)


def payload_state(q_rad, qd_rad_s, base: BaseState, camera_rotation) -> BaseState:
    """The camera frame's motion as a :class:`BaseState` (what an IMU on it senses):
    ``R_W,cam``, ``omega_cam`` (camera frame, rad/s; :func:`gimbal_model.kinematics.camera_motion`)
    and the centre's acceleration (world). The angular acceleration is NaN: no IMU reads it,
    and it would need the joint accelerations."""
    f = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731  (one kernel signature)
    rot, omega = _camera_motion(f(base.rotation_world_from_base),
                                f(base.angular_velocity_base_rad_s), f(q_rad), f(qd_rad_s),
                                f(camera_rotation))
    return BaseState(rot, omega, np.full(3, np.nan), base.linear_acceleration_world_m_s2)


class PayloadImu:
    """The payload IMU model: samples of :func:`payload_state` through an :class:`ImuModel`."""

    def __init__(self, cfg: PayloadImuConfig, camera_rotation, gravity_m_s2: float):
        self.cfg = cfg
        self.camera_rotation = np.asarray(camera_rotation, dtype=float)
        self.model = ImuModel(cfg.imu_config(), gravity_m_s2)

    def measure(self, t_s: float, q_rad, qd_rad_s, base: BaseState):
        """A sample valid at ``t_s`` (queued by the model; read with :meth:`pop_ready`)."""
        return self.model.measure(t_s, payload_state(q_rad, qd_rad_s, base,
                                                     self.camera_rotation))

    def pop_ready(self, t_s: float):
        """Samples whose output time has come."""
        return self.model.pop_ready(t_s)
