"""One parameter schema per node: the shared callback enforces choices, the README tables are
generated from the schemas, and the flat names map onto the frozen configs."""
import os
from dataclasses import dataclass

import pytest

from gimbal_bringup import param_docs
from gimbal_ros.schema import FROM_CONFIG, ParameterValueError, Schema, SchemaError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCHEMAS = param_docs.node_schemas()
CHOICE_PARAMETERS = [(executable, p.name) for executable, schema in SCHEMAS.items()
                     for p in schema if p.choices is not None]


def test_every_loop_node_has_string_parameters_with_choices():
    names = {name for _, name in CHOICE_PARAMETERS}
    assert {'controller', 'robust.mass_matrix_estimate', 'mode', 'plant_backend',
            'base_motion.profile', 'realtime_stepping', 'trajectory.profile'} <= names


def test_readme_parameter_tables_are_generated_from_the_schemas():
    with open(os.path.join(ROOT, 'README.md'), encoding='utf-8') as fh:
        text = fh.read()
    assert param_docs.replace_block(text) == text, (
        'README parameter tables drifted: run python -m gimbal_bringup.param_docs --write '
        'README.md')
    for schema in SCHEMAS.values():
        for p in schema:
            assert f'| `{p.name}` |' in text


def test_schema_check_and_config_mapping():
    from gimbal_sim.imu_config import ImuConfig
    from gimbal_sim.parameters import SIM_SCHEMA, simulator_config
    cfg = simulator_config({'imu.gyro_noise_density': 2e-4, 'base_motion.profile': 'shake',
                            'initial_position_rad': [0.1, 0.2], 'encoder.resolution_bits': 16})
    assert cfg.imu.gyro_noise_density_rad_s_sqrt_hz == 2e-4
    assert cfg.base_motion.profile == 'shake' and cfg.initial_position_rad == (0.1, 0.2)
    assert cfg.encoder.resolution_bits == 16 and isinstance(cfg.encoder.resolution_bits, int)
    assert SIM_SCHEMA.config(ImuConfig, {}, 'imu.') == ImuConfig()  # defaults agree
    with pytest.raises(ParameterValueError, match='one of: realtime, lockstep'):
        SIM_SCHEMA.check({'mode': 'fast'})
    with pytest.raises(ParameterValueError, match=r'rate_hz = 5.0 outside \[10.0, 10000.0\]'):
        SIM_SCHEMA.check({'rate_hz': 5.0})
    with pytest.raises(ValueError, match='declared twice'):
        SIM_SCHEMA.merged(Schema('x', {'mode': ('m', 'realtime')}))


def test_schema_defaults_equal_the_core_config_defaults():
    """A default a core config holds is written there only (the table says FROM_CONFIG): the
    configs built from the nodes' default values are the configs' defaults, so a node and an
    offline run cannot disagree."""
    from gimbal_control.laws import LawSettings
    from gimbal_control.laws.settings import settings_from_flat
    from gimbal_sim.parameters import simulator_config
    from gimbal_sim.simulator import SimulatorConfig
    from los_stabilizer.parameters import make_outer_loop
    from los_stabilizer.stabilization import StabilizerConfig
    assert simulator_config({}) == SimulatorConfig()
    loop = make_outer_loop(SCHEMAS['los_stabilizer los_stabilizer_node'].defaults,
                           ((-6.3, 6.3), (0.0, 2.9)))
    assert loop.stabilizer.cfg == StabilizerConfig()
    a, b = settings_from_flat({}), LawSettings()
    assert repr(a) == repr(b)


@dataclass(frozen=True)
class _Toy:
    required_rad: float
    gain: float = 2
    limits_rad: tuple = (0, 1.5)
    count: int = 3
    mode: str = 'a'


def test_a_config_held_default_is_taken_from_the_config_and_written_nowhere_else():
    toy = Schema('toy', {'toy.gain': ('g', FROM_CONFIG), 'toy.limits_rad': ('l', FROM_CONFIG),
                         'toy.n': ('n', FROM_CONFIG, {'field': 'count'}),
                         'toy.required_rad': ('r', 0.25), 'other': ('o', 0.5)},
                 configs=[('toy.', _Toy)])
    # A float field's integral default is a double parameter; a tuple with a float, double[].
    # A field without a default takes the table's value.
    assert toy.defaults == {'toy.gain': 2.0, 'toy.limits_rad': [0.0, 1.5], 'toy.n': 3,
                            'toy.required_rad': 0.25, 'other': 0.5}
    assert type(toy['toy.gain'].default) is float and toy['toy.limits_rad'].type_name == \
        'double[]' and toy['toy.n'].type_name == 'integer'
    assert toy.config(_Toy, {'toy.n': 5}, 'toy.') == _Toy(0.25, count=5, limits_rad=(0.0, 1.5))
    assert toy.with_defaults(other=1.0).merged(Schema('x', {})).configs == toy.configs
    with pytest.raises(SchemaError, match=r"toy.mode: the default is _Toy.mode's; write "
                       'FROM_CONFIG'):
        Schema('toy', {'toy.mode': ('m', 'a')}, configs=[('toy.', _Toy)])
    for name in ('toy.other', 'toy.required_rad'):
        with pytest.raises(SchemaError, match=f'{name}: FROM_CONFIG, but none of the configs'):
            Schema('toy', {name: ('o', FROM_CONFIG)}, configs=[('toy.', _Toy)])
    with pytest.raises(SchemaError, match=r"\('x.', _Toy\) is not one of the configs"):
        toy.config(_Toy, {}, 'x.')


#: Values another choice needs (a cross-parameter rule, checked with its own reason): the
#: manager's pitch can follow the vehicle only with the yaw following it.
PRECONDITIONS = {('los_stabilizer los_stabilizer_node', 'pointing.pitch_mode'):
                 [('pointing.yaw_mode', 'follow')]}


def _make_node(executable, overrides=()):
    import rclpy
    from rclpy.parameter import Parameter
    from gimbal_analysis.view_node import GimbalView
    from gimbal_control.controller_node import GimbalControllerNode
    from gimbal_sim.sim_node import GimbalSimNode
    from los_stabilizer.stabilizer_node import LosStabilizerNode
    cls = {'gimbal_sim gimbal_sim_node': GimbalSimNode,
           'gimbal_control gimbal_controller_node': GimbalControllerNode,
           'los_stabilizer los_stabilizer_node': LosStabilizerNode,
           'gimbal_analysis gimbal_view': GimbalView}[executable]
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        return cls(context=context, parameter_overrides=[Parameter(n, value=v)
                                                         for n, v in overrides]), context
    except BaseException:
        rclpy.shutdown(context=context)
        raise


@pytest.mark.dds
@pytest.mark.parametrize('executable,name', CHOICE_PARAMETERS)
def test_a_value_outside_the_choices_is_rejected_with_the_choices(executable, name):
    """Read-only choices: the node refuses to start, naming the choices. Live ones: ``ros2 param
    set`` (the same rclpy path) is rejected by the shared callback with the choices, the value
    is kept and the node goes on."""
    import rclpy
    from rclpy.parameter import Parameter
    param = SCHEMAS[executable][name]
    listed = 'one of: ' + ', '.join(param.choices)
    if param.read_only:
        with pytest.raises(SystemExit, match=listed):
            _make_node(executable, [(name, 'no_such_choice')])
        return
    node, context = _make_node(executable, PRECONDITIONS.get((executable, name), ()))
    try:
        before = node.get_parameter(name).value
        (result,) = node.set_parameters([Parameter(name, value='no_such_choice')])
        assert not result.successful and listed in result.reason, result.reason
        assert node.get_parameter(name).value == before
        other = next(c for c in param.choices if c != before)
        (result,) = node.set_parameters([Parameter(name, value=other)])
        assert result.successful, result.reason
    finally:
        if hasattr(node, 'close'):
            node.close()
        node.destroy_node()
        rclpy.shutdown(context=context)
