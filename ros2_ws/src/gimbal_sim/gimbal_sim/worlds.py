"""World presets: one parameter file per world (``config/worlds/NAME.yaml``, ROS parameter-file
format for ``gimbal_sim``), read the same way by ``run_stack.sh --world NAME`` (as a
``--params-file`` of the simulator node) and by the offline loops (:func:`world_values`,
:func:`world_config`).

A world sets the truth side only: friction, cable and drive (:mod:`gimbal_sim.joint_world`),
base vibration, the IMU and the encoder. The scenario (base attitude profile, initial state,
commands) and the controller's model stay the scenario's.
"""
from __future__ import annotations

import os
from dataclasses import replace

import yaml

from gimbal_model.checks import require_one_of

from .parameters import SIM_SCHEMA, simulator_config
from .simulator import SimulatorConfig

#: The worlds shipped with the package.
WORLDS = ('ideal', 'realistic', 'harsh')


class WorldError(ValueError):
    """An unknown world or a world file the simulator's schema rejects."""


def worlds_dir() -> str:
    """The installed ``share/gimbal_sim/config/worlds`` (ament index), else the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('gimbal_sim'), 'config', 'worlds')
        if os.path.isdir(path):
            return path
    except Exception:  # noqa: BLE001 - no ament index: sources run in place
        pass
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
                        'worlds')


def world_file(name: str) -> str:
    """Path of world ``name`` (one of :data:`WORLDS`, or a path to a world file)."""
    if os.path.sep in name or name.endswith('.yaml'):
        path = name
    else:
        require_one_of('world', name, WORLDS, WorldError, hint=' (or the path of a file)')
        path = os.path.join(worlds_dir(), name + '.yaml')
    if not os.path.isfile(path):
        raise WorldError(f'world file {path} not found')
    return path


def world_values(name: str) -> dict:
    """The simulator parameters of world ``name`` (flat names), checked against the schema."""
    path = world_file(name)
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    values = (data.get('gimbal_sim') or {}).get('ros__parameters') or {}
    unknown = sorted(set(values) - set(SIM_SCHEMA.params))
    if unknown:
        raise WorldError(f'{path}: not simulator parameters: {unknown}')
    try:
        SIM_SCHEMA.check(values)
    except ValueError as exc:
        raise WorldError(f'{path}: {exc}') from exc
    return dict(values)


def world_config(name: str, base: SimulatorConfig | None = None, **values) -> SimulatorConfig:
    """``base`` (default :class:`SimulatorConfig()`) with the truth side of world ``name``:
    friction, cable, drive, IMU, encoder and the base vibration (the base's attitude profile
    stays ``base``'s). ``values``: more flat simulator parameters on top of the world's (dots
    as ``__``: ``imu__grade='tactical'``)."""
    flat = world_values(name)
    flat.update({k.replace('__', '.'): v for k, v in values.items()})
    return apply_world(base or SimulatorConfig(), simulator_config(flat))


#: The base-motion fields that belong to the world (the rest are the scenario's).
VIBRATION_FIELDS = ('vibration_rms_m_s2', 'vibration_band_hz', 'vibration_seed')


def apply_world(base: SimulatorConfig, world: SimulatorConfig) -> SimulatorConfig:
    """``base`` with the truth side of ``world`` (friction, cable, drive, IMU, encoder, base
    vibration, the payload IMU's grade; whether the payload IMU runs stays ``base``'s)."""
    vibration = {f: getattr(world.base_motion, f) for f in VIBRATION_FIELDS}
    return replace(base, friction=world.friction, cable=world.cable, drive=world.drive,
                   imu=world.imu, encoder=world.encoder,
                   payload_imu=replace(world.payload_imu, enabled=base.payload_imu.enabled),
                   base_motion=replace(base.base_motion, **vibration))
