"""Flat parameter names (as the ROS node declares them) <-> :class:`LawSettings`.

The gain files ``config/gains_paper.yaml`` and ``config/gains_tuned.yaml`` are ROS 2 parameter
files in these flat names; the node and the offline tests read them through this one mapping.
"""
from __future__ import annotations

from typing import Any, Mapping

import yaml

from gimbal_model.dynamics import N_PARAMETERS
from gimbal_ros.schema import FROM_CONFIG, Schema

from . import LawSettings
from .config import (AdaptiveConfig, CommonConfig, ControllerConfigError, PidGains,
                     RobustConfig)

#: Flat name -> (description with units, default or FROM_CONFIG[, schema options]), in order.
LAW_PARAMETERS: dict[str, tuple] = {
    'torque_limit_nm': ('Torque saturation per axis [az, el] (N m); default: URDF effort limits',
                        FROM_CONFIG),
    'friction_smoothing_rad_s': ('Velocity scale of the smooth sign tanh(qd/v) in friction '
                                 'compensation (rad/s)', FROM_CONFIG),
    'max_position_error_rad': ('Clamp of the position error the laws act on (rad): gentle '
                               'recovery from large upsets', FROM_CONFIG),
    'inverse_dynamics.kp': ('Computed-torque PID proportional gain K_P per axis (1/s^2), eq. (8)',
                            FROM_CONFIG),
    'inverse_dynamics.kd': ('Computed-torque PID derivative gain K_D per axis (1/s), eq. (8)',
                            FROM_CONFIG),
    'inverse_dynamics.ki': ('Computed-torque PID integral gain K_I per axis (1/s^3), eq. (8)',
                            FROM_CONFIG),
    'robust.kp': ('Robust law K_P per axis (1/s^2), eq. (25)', FROM_CONFIG),
    'robust.kd': ('Robust law K_D per axis (1/s), eq. (25)', FROM_CONFIG),
    'robust.ki': ('Robust law K_I per axis (1/s^3), eq. (25); > 0 so that H is Hurwitz',
                  FROM_CONFIG),
    'robust.rho': ('Uncertainty bound rho (rad/s^2), eq. (33)', FROM_CONFIG),
    'robust.epsilon': ('Boundary-layer width on |G^T Q zeta|, eq. (33b)', FROM_CONFIG),
    'robust.p_scale': ('P = p_scale * I in H^T Q + Q H = -P, eq. (31)', FROM_CONFIG),
    'robust.mass_matrix_estimate': ("D_hat: 'nominal' model D(q) or 'constant' (eq. (14))",
                                    FROM_CONFIG, {'choices': ('nominal', 'constant')}),
    'adaptive.lambda': ('Sliding-surface gain Lambda per axis (1/s), eq. (35)', FROM_CONFIG,
                        {'field': 'lambda_'}),
    'adaptive.kd': ('Damping gain K_D on s per axis (N m s/rad), eq. (38)', FROM_CONFIG),
    'adaptive.km': (f'Adaptation weights K_m, {N_PARAMETERS} values (Gamma = 1/K_m; .inf '
                    'freezes a parameter), eq. (43)', FROM_CONFIG),
    'adaptive.bound_ratio': ('Projection box of pi_hat around the nominal model (factor > 1)',
                             FROM_CONFIG),
}


#: The gains whose built-in default is the paper's section 6 value (the tuned set is a parameter
#: file, config/gains_tuned.yaml, which scripts/run_stack.sh loads by default); the description
#: says so, so that ``ros2 param describe`` tells a user which set a bare ``ros2 run`` gets.
PAPER_DEFAULT_GAINS = ('inverse_dynamics.kp', 'inverse_dynamics.kd', 'inverse_dynamics.ki',
                       'robust.kp', 'robust.kd', 'robust.ki', 'robust.rho', 'robust.epsilon',
                       'robust.p_scale', 'adaptive.lambda', 'adaptive.kd', 'adaptive.km')
for _name in PAPER_DEFAULT_GAINS:
    _description, *_rest = LAW_PARAMETERS[_name]
    LAW_PARAMETERS[_name] = (_description + "; built-in default: the paper's section 6 value "
                             '(config/gains_tuned.yaml holds the tuned set)', *_rest)

#: The laws' parameters of the controller node (:mod:`gimbal_ros.schema`).
LAW_SCHEMA = Schema('gimbal_controller', LAW_PARAMETERS, configs=(
    ('', CommonConfig), ('inverse_dynamics.', PidGains), ('robust.', PidGains),
    ('robust.', RobustConfig), ('adaptive.', AdaptiveConfig)))


def settings_from_flat(values: Mapping[str, Any]) -> LawSettings:
    """Build validated :class:`LawSettings` from flat parameter values (defaults for missing).

    Raises
    ------
    ControllerConfigError
        With the offending parameter's name in the message.
    """
    unknown = set(values) - set(LAW_PARAMETERS)
    if unknown:
        raise ControllerConfigError(f'unknown law parameters {sorted(unknown)}')
    s = LAW_SCHEMA
    try:
        s.check(values)
        pid = lambda prefix: s.config(PidGains, values, prefix)  # noqa: E731
        return LawSettings(common=s.config(CommonConfig, values), inverse_dynamics=pid(
            'inverse_dynamics.'), robust_pid=pid('robust.'),
            robust=s.config(RobustConfig, values, 'robust.'),
            adaptive=s.config(AdaptiveConfig, values, 'adaptive.'))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ControllerConfigError):
            raise
        raise ControllerConfigError(str(exc)) from exc


def read_parameter_file(path: str, node_name: str = 'gimbal_controller') -> dict[str, Any]:
    """Flat ``ros__parameters`` of ``node_name`` (or ``/**``) from a ROS 2 parameter YAML file."""
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    for key in (node_name, '/' + node_name, '/**'):
        if key in data:
            return _flatten(data[key].get('ros__parameters', {}))
    raise ControllerConfigError(f'{path}: no ros__parameters for {node_name!r}')


def _flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def law_values(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The subset of ``flat`` that :func:`settings_from_flat` takes."""
    return {k: flat[k] for k in flat if k in LAW_PARAMETERS}


#: The gain sets shipped in ``config/gains_<name>.yaml``: ``tuned`` (the defaults of
#: ``run_stack.sh``) and ``paper`` (section 6).
GAIN_SETS = ('tuned', 'paper')


def gain_file(name: str) -> str:
    """Path of the shipped gain set ``name`` (one of :data:`GAIN_SETS`): share dir or source
    tree."""
    import os
    candidates = [os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'config')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, os.path.join(get_package_share_directory('gimbal_control'),
                                          'config'))
    except Exception:  # noqa: BLE001 - not installed through colcon
        pass
    for base in candidates:
        path = os.path.join(base, f'gains_{name}.yaml')
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError(f'gain set {name!r} not found in {candidates}')


def load_gain_set(name: str) -> LawSettings:
    """:class:`LawSettings` of the shipped gain set ``name``."""
    return settings_from_flat(law_values(read_parameter_file(gain_file(name))))
