"""The gimbal's frame tree, ``world -> base_link -> azimuth_link -> elevation_link ->
camera_link``: one place for the transforms that ``/tf`` (bags, live view) and the analysis's
rendering show.

The joint frames are the D-H frames of the paper's Table 1 (eq. (1)): ``base_link ->
azimuth_link`` is ``Rz(q1) Rx(alpha1)``, ``azimuth_link -> elevation_link`` is ``Rz(q2)
Rx(alpha2)`` (:func:`gimbal_model.kinematics.dh_rotation`; the D-H offsets ``a``, ``d`` are
zero, so the translations are zero). ``world -> base_link`` is the base attitude ``R_WB``
(no translation: the scene is centred on the gimbal). ``elevation_link -> camera_link`` is the
URDF's fixed ``camera`` joint: REP 103's camera body frame, x along the line of sight (the
elevation link's z axis).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import DH_TABLE, dh_rotation
from .urdf_io import FixedJoint, read_fixed_joint

#: (parent, child) of every transform, root first.
#: The camera frame (the LOS frame: x along the LOS), where a payload IMU's rates are taken.
CAMERA_FRAME = 'camera_link'

FRAME_TREE = (('world', 'base_link'), ('base_link', 'azimuth_link'),
              ('azimuth_link', 'elevation_link'), ('elevation_link', 'camera_link'))
_ZERO = np.zeros(3)


@dataclass(frozen=True)
class Transform:
    """``child`` in ``parent``: a point ``p_child`` is ``translation_m + rotation @ p_child``
    in the parent frame."""

    parent: str
    child: str
    translation_m: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class GimbalFrames:
    """The frame tree of a gimbal whose camera mount is ``camera``."""

    camera: FixedJoint

    @classmethod
    def from_urdf(cls, source: str | None = None) -> 'GimbalFrames':
        """The tree of a URDF (default: the shipped one); it must hold the fixed joint to
        ``camera_link`` on ``elevation_link``."""
        camera = read_fixed_joint('camera_link', source)
        if camera.parent != 'elevation_link':
            raise ValueError(f'camera_link is fixed to {camera.parent!r}, not elevation_link')
        return cls(camera)

    def transforms(self, q_rad, rotation_world_from_base) -> list[Transform]:
        """The four transforms of :data:`FRAME_TREE` at joint angles ``q_rad`` (rad) and base
        attitude ``rotation_world_from_base`` (``R_WB``, base frame in world frame)."""
        rotations = (np.asarray(rotation_world_from_base, dtype=float),
                     dh_rotation(float(q_rad[0]), DH_TABLE[0][1]),
                     dh_rotation(float(q_rad[1]), DH_TABLE[1][1]))
        out = [Transform(p, c, _ZERO, r) for (p, c), r in zip(FRAME_TREE, rotations)]
        out.append(Transform(*FRAME_TREE[3], self.camera.xyz_m, self.camera.rotation))
        return out

    def world_poses(self, q_rad, rotation_world_from_base) -> dict[str, tuple]:
        """``{frame: (position_m, rotation)}`` of every frame in the world frame."""
        poses = {'world': (_ZERO, np.eye(3))}
        for t in self.transforms(q_rad, rotation_world_from_base):
            p, r = poses[t.parent]
            poses[t.child] = (p + r @ t.translation_m, r @ t.rotation)
        return poses
