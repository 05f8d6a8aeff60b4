"""One parameter schema per node: declaration, type, range, choices, read-only, description,
validation and the mapping to the core's frozen config dataclasses, in one table (ROS-free).

The idea of ``generate_parameter_library``, in Python: a node's table is a dict
``{name: (description with units, default, {options})}`` with the options

``minimum``, ``maximum``
    numeric range (rclpy enforces it from the descriptor; :meth:`Schema.check` too);
``choices``
    the allowed strings of a string parameter (enforced here: ROS has no such constraint);
``read_only``
    structural: set at start only;
``aliases``
    ``{old value: choice}`` a string parameter with choices also accepts (values of an older
    type, e.g. ``true``/``false`` of a former bool); declared dynamically typed so that ROS
    lets them through, mapped by :meth:`Param.normalize`;
``field``
    the config dataclass field the value maps to (default: the name after its prefix).

A schema names the core configs its parameters map to, ``configs=((prefix, cls), ...)``: the
parameter ``prefix + field`` is ``cls``'s field. Such a parameter's default is the one the
core's dataclass holds, written there only: its table entry says :data:`FROM_CONFIG` in place
of a value, and a value written in the table as well is refused (a value stored twice can
drift, and a node and an offline run would then disagree silently).

:mod:`gimbal_ros.parameters` declares a schema on a node and installs the shared
set-parameters callback that enforces it; :meth:`Schema.config` builds a core config from the
flat values; :meth:`Schema.markdown` writes the README's tables
(``python -m gimbal_ros.param_docs``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

OPTIONS = ('minimum', 'maximum', 'choices', 'read_only', 'field', 'aliases')


class _FromConfig:
    """The type of :data:`FROM_CONFIG`."""

    def __repr__(self) -> str:
        return 'FROM_CONFIG'


#: A table entry's default that is the bound config dataclass field's default (module docstring).
FROM_CONFIG = _FromConfig()

#: The ``realtime_priority`` parameter every node of the loop declares.
REALTIME_PRIORITY_PARAMETER = {
    'realtime_priority': ('SCHED_FIFO priority (1-98) of every thread of this node in real-time '
                          'operation; 0: the default scheduler. Like ros2_control\'s '
                          'thread_priority: needs CAP_SYS_NICE or an rtprio limit, else a '
                          'warning. Ignored with sim time (a lockstep run is CPU-bound and '
                          'would starve the machine)', 0,
                          {'read_only': True, 'minimum': 0, 'maximum': 98}),
}


def monitor_rate_parameter(topics: str, read_only: bool = False, rule: str = '',
                           default: Any = 0.0) -> tuple:
    """The :mod:`gimbal_ros.schema` entry of a node's ``monitor_rate_hz`` parameter: the
    samples a second of its monitoring ``topics`` (:class:`gimbal_ros.decimation.StampDecimator`,
    by the stamps); ``rule``: what else the node requires of it; ``default``: 0.0, or
    :data:`FROM_CONFIG` where a config holds it."""
    return (f'Samples a second of {topics} (Hz of stamp time): the samples whose stamps are '
            'whole multiples of 1/rate, so every node keeps the same stamps, a lockstep run '
            'repeats and a lost sample is counted missing; use a rate that divides the '
            f'simulator\'s rate_hz{rule}. For a real-time run with a recorder, where each message '
            'of a 1 kHz monitoring topic costs the loop a publish to another process; the loop '
            'topics keep every sample. 0: every sample', default,
            {'minimum': 0.0, 'maximum': 100000.0, 'read_only': read_only})


def min_subscribers_parameter(topic: str, readers: str) -> tuple:
    """The :mod:`gimbal_ros.schema` entry ``(description, default, constraints)`` of a node's
    ``min_*_subscribers`` parameter for ``topic``, read by ``readers``."""
    return (f'Matched subscriptions {topic} must have before this node takes its inputs '
            f'(joint states, IMU), so that its first message reaches them ({readers}); '
            'read at start', 1, {'read_only': True, 'minimum': 0, 'maximum': 64})


class ParameterValueError(ValueError):
    """A parameter value outside its schema (the message names the parameter and the rule)."""


class SchemaError(ValueError):
    """A schema table that breaks a rule of :mod:`gimbal_ros.schema` (the message says which)."""


@dataclass(frozen=True)
class Param:
    """One parameter of a node's schema."""

    name: str
    description: str
    default: Any
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    field: str | None = None
    aliases: tuple | None = None      #: ((old value, choice), ...)

    def normalize(self, value: Any) -> Any:
        """``value``, or the choice an alias stands for (an alias is matched by type and
        value: ``True`` is not ``1``)."""
        for old, choice in self.aliases or ():
            if type(value) is type(old) and value == old:
                return choice
        return value

    @property
    def type_name(self) -> str:
        """The ROS parameter type of the default: ``bool``, ``integer``, ``double[]``, ..."""
        d = self.default
        if isinstance(d, (list, tuple)):
            inner = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}
            kinds = {type(v) for v in d}
            if kinds <= {int, float} and float in kinds:
                return 'double[]'
            return (inner.get(kinds.pop(), 'string') if len(kinds) == 1 else 'string') + '[]'
        return {bool: 'bool', int: 'integer', float: 'double', str: 'string'}[type(d)]

    def check(self, value: Any) -> None:
        """Raise :class:`ParameterValueError` if ``value`` breaks a choice or range rule."""
        value = self.normalize(value)
        if self.choices is not None and (not isinstance(value, str) or
                                         value not in self.choices):
            also = ''.join(f', {_default_text(old)} (= {choice})'
                           for old, choice in self.aliases or ())
            raise ParameterValueError(
                f'{self.name} must be one of: {", ".join(self.choices)}{also} (got {value!r})')
        if self.minimum is None and self.maximum is None or isinstance(value, (str, bool)):
            return
        values = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') \
            else [value]
        for v in values:
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if (self.minimum is not None and v < self.minimum) or \
                        (self.maximum is not None and v > self.maximum) or math.isnan(v):
                    raise ParameterValueError(
                        f'{self.name} = {value!r} outside [{self.minimum}, {self.maximum}]')


class Schema:
    """The parameters of one node, in declaration order.

    Parameters
    ----------
    node_name : str
        The node the table belongs to (README section, parameter files).
    table : mapping
        ``{name: (description, default or FROM_CONFIG[, {options}])}`` (module docstring).
    configs : iterable of (str, type)
        ``(prefix, config dataclass)`` pairs the parameters map to (module docstring): the
        source of the :data:`FROM_CONFIG` defaults and the pairs :meth:`config` builds.

    Raises
    ------
    SchemaError
        An unknown option; a default written for a parameter that a config holds, or
        :data:`FROM_CONFIG` for one that no config holds.
    """

    def __init__(self, node_name: str, table: Mapping[str, tuple] | Iterable[Param],
                 configs: Iterable[tuple[str, type]] = ()):
        self.node_name = node_name
        self.configs: tuple[tuple[str, type], ...] = tuple(configs)
        if isinstance(table, Mapping):
            params = []
            for name, entry in table.items():
                options = dict(entry[2]) if len(entry) > 2 else {}
                unknown = set(options) - set(OPTIONS)
                if unknown:
                    raise SchemaError(f'{node_name}.{name}: unknown schema options {unknown}')
                if 'choices' in options:
                    options['choices'] = tuple(options['choices'])
                if 'aliases' in options:
                    options['aliases'] = tuple(dict(options['aliases']).items())
                default = self._default(name, entry[1], options.get('field'))
                params.append(Param(name, entry[0], default, **options))
        else:
            params = list(table)
        self.params: dict[str, Param] = {p.name: p for p in params}

    def _default(self, name: str, written: Any, field: str | None) -> Any:
        """The default of parameter ``name``: its config field's default, or ``written`` where
        no config holds one (a field without a default takes the table's value)."""
        held = [(cls, f) for prefix, cls in self.configs if name.startswith(prefix)
                for f in dataclasses.fields(cls) if f.name == _field_name(name, prefix, field)
                and (f.default is not dataclasses.MISSING or
                     f.default_factory is not dataclasses.MISSING)]
        where = ' and '.join(f'{cls.__name__}.{f.name}' for cls, f in held)
        if held and written is not FROM_CONFIG:
            raise SchemaError(f'{self.node_name}.{name}: the default is {where}\'s; write '
                              'FROM_CONFIG in the table (one value, stored once)')
        if not held:
            if written is FROM_CONFIG:
                raise SchemaError(f'{self.node_name}.{name}: FROM_CONFIG, but none of the '
                                  'configs has a default for it')
            return written
        values = [_parameter_value(f) for _, f in held]
        if any(repr(v) != repr(values[0]) for v in values):
            raise SchemaError(f'{self.node_name}.{name}: {where} have different defaults')
        return values[0]

    def __iter__(self):
        return iter(self.params.values())

    def __contains__(self, name: str) -> bool:
        return name in self.params

    def __getitem__(self, name: str) -> Param:
        return self.params[name]

    @property
    def defaults(self) -> dict[str, Any]:
        """Every parameter's default, by name."""
        return {p.name: p.default for p in self}

    def with_defaults(self, **defaults) -> 'Schema':
        """The same schema with some defaults replaced (e.g. taken from the model's URDF)."""
        unknown = set(defaults) - set(self.params)
        if unknown:
            raise KeyError(f'{self.node_name}: no parameters {sorted(unknown)}')
        return Schema(self.node_name, [dataclasses.replace(p, default=defaults[p.name])
                                       if p.name in defaults else p for p in self],
                      self.configs)

    def merged(self, other: 'Schema') -> 'Schema':
        """This schema followed by ``other``'s parameters (one node, two tables)."""
        clash = set(self.params) & set(other.params)
        if clash:
            raise SchemaError(f'{self.node_name}: parameters declared twice: {sorted(clash)}')
        return Schema(self.node_name, [*self, *other], self.configs + other.configs)

    def subset(self, names) -> 'Schema':
        """The parameters of this schema named in ``names`` (a schema or names), in order."""
        return Schema(self.node_name, [p for p in self if p.name in names], self.configs)

    def check(self, values: Mapping[str, Any]) -> None:
        """Check the values of known parameters (unknown names are not this schema's)."""
        for name, value in values.items():
            if name in self.params:
                self.params[name].check(value)

    def config(self, cls, values: Mapping[str, Any], prefix: str = '', **fixed):
        """``cls(**fields)`` from the flat ``values`` of the parameters named ``prefix...``.

        Each parameter maps to the field its ``field`` option names, else to its name without
        ``prefix``; list values become tuples (frozen configs hold tuples), integral
        fields get ints. ``fixed`` adds fields that are not parameters. The dataclass checks
        its own invariants (and raises its own errors). ``(prefix, cls)`` must be one of the
        schema's ``configs`` (else :class:`SchemaError`): the pair its defaults come from.
        """
        if (prefix, cls) not in self.configs:
            raise SchemaError(f'{self.node_name}: ({prefix!r}, {cls.__name__}) is not one of '
                              'the configs the schema names')
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kwargs = dict(fixed)
        for p in self:
            if not p.name.startswith(prefix):
                continue
            key = _field_name(p.name, prefix, p.field)
            if key not in fields:
                continue
            value = p.normalize(values.get(p.name, p.default))
            if isinstance(value, list) or hasattr(value, 'tolist'):
                value = tuple(value.tolist() if hasattr(value, 'tolist') else value)
            if fields[key].type in ('int', int) and not isinstance(value, bool):
                value = int(value)
            kwargs[key] = value
        return cls(**kwargs)

    def markdown(self) -> str:
        """The README table of this node's parameters."""
        lines = ['| parameter | type | default | range / choices | description |',
                 '|---|---|---|---|---|']
        for p in self:
            rule = (', '.join(f'`{c}`' for c in p.choices) if p.choices else
                    _range_text(p.minimum, p.maximum))
            rule += ''.join(f'; `{_default_text(old)}` = `{choice}`'
                            for old, choice in p.aliases or ())
            flags = ' (read-only)' if p.read_only else ''
            description = p.description.replace('|', '\\|')
            lines.append(f'| `{p.name}` | {p.type_name} | `{_default_text(p.default)}` | '
                         f'{rule} | {description}{flags} |')
        return '\n'.join(lines)


def _field_name(name: str, prefix: str, field: str | None) -> str:
    """The config field parameter ``name`` maps to under ``prefix``: its ``field`` option, else
    its name without the prefix."""
    return field or name[len(prefix):]


def _parameter_value(field: dataclasses.Field) -> Any:
    """A config field's default as a ROS parameter value: a list for a tuple or an array, a
    float for an integral default of a ``float`` field (the parameter's type follows it)."""
    value = (field.default if field.default is not dataclasses.MISSING else
             field.default_factory())
    if hasattr(value, 'tolist'):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if float in kinds and kinds <= {int, float}:
            value = [float(v) for v in value]
    elif field.type in ('float', float) and type(value) is int:
        value = float(value)
    return value


def _range_text(lo, hi) -> str:
    if lo is None and hi is None:
        return ''
    return f'[{"-inf" if lo is None else f"{lo:g}"}, {"inf" if hi is None else f"{hi:g}"}]'


def _default_text(value) -> str:
    if isinstance(value, (list, tuple)):
        if len(value) > 4 and len(set(value)) == 1:
            return f'[{value[0]!r}] * {len(value)}'
        return '[' + ', '.join(repr(v) for v in value) + ']'
    if isinstance(value, bool):
        return str(value).lower()
    return repr(value) if not isinstance(value, str) else (f"'{value}'" if value else "''")
