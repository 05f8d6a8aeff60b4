"""Declaring a node's :class:`~gimbal_ros.schema.Schema` with descriptors, and the shared
set-parameters callback that enforces it with a reason."""
from __future__ import annotations

from typing import Any, Callable

from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from .schema import ParameterValueError, Schema

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def _param_type(default: Any) -> int:
    if isinstance(default, (list, tuple)):
        if all(isinstance(v, bool) for v in default):
            return ParameterType.PARAMETER_BOOL_ARRAY
        if all(isinstance(v, int) and not isinstance(v, bool) for v in default):
            return ParameterType.PARAMETER_INTEGER_ARRAY
        if all(isinstance(v, (int, float)) for v in default):
            return ParameterType.PARAMETER_DOUBLE_ARRAY
        return ParameterType.PARAMETER_STRING_ARRAY
    return _TYPES[type(default)]


def descriptor(description: str, default: Any, *, read_only: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               choices: tuple[str, ...] | None = None,
               aliases: tuple | None = None) -> ParameterDescriptor:
    """A ParameterDescriptor whose description states units, and a numeric range if given;
    a parameter with ``aliases`` (values of another type it also accepts) is dynamically
    typed, the schema checks its values."""
    d = ParameterDescriptor(description=description, type=_param_type(default),
                            read_only=read_only, dynamic_typing=bool(aliases))
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices) + ''.join(
            f'; {str(old).lower() if isinstance(old, bool) else old} (= {choice})'
            for old, choice in aliases or ())
    if minimum is not None or maximum is not None:
        lo = -1e300 if minimum is None else minimum
        hi = 1e300 if maximum is None else maximum
        if d.type == ParameterType.PARAMETER_INTEGER:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif d.type == ParameterType.PARAMETER_DOUBLE:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        else:
            d.additional_constraints = (d.additional_constraints + '; ' if
                                        d.additional_constraints else '') + \
                f'each value in [{lo}, {hi}]'
    return d


def declare_all(node, schema: Schema, overrides: dict[str, Any] | None = None) -> dict:
    """Declare every parameter of ``schema`` (descriptors from it; ``overrides`` replace
    defaults) and return the values; a value the schema rejects (a choice, a range) stops the
    node with the reason, before anything runs."""
    values = {}
    for p in schema:
        default = overrides[p.name] if overrides and p.name in overrides else p.default
        try:
            node.declare_parameter(p.name, default, descriptor(
                p.description, default, read_only=p.read_only, minimum=p.minimum,
                maximum=p.maximum, choices=p.choices, aliases=p.aliases))
        except InvalidParameterTypeException as exc:
            raise SystemExit(f'{node.get_name()}: parameter {p.name!r} has the wrong type: {exc} '
                             f'(write 60.0, not 60, for a double)') from None
        except InvalidParameterValueException as exc:
            raise SystemExit(f'{node.get_name()}: parameter {p.name!r}: {exc}') from None
        values[p.name] = node.get_parameter(p.name).value
    try:
        schema.check(values)
    except ParameterValueError as exc:
        raise SystemExit(f'{node.get_name()}: invalid parameter: {exc}') from None
    return values


def result(ok: bool, reason: str = '') -> SetParametersResult:
    """A ``SetParametersResult``: ``ok``, and the reason a rejection gives."""
    return SetParametersResult(successful=ok, reason=reason)


def guarded(schema: Schema, apply: Callable[[dict], None] | None = None) -> Callable:
    """The shared on-set-parameters callback: every change is checked against ``schema``
    (choices, ranges: rejected with the rule, e.g. the list of choices), then handed to
    ``apply(changes)``, which may raise ValueError or TypeError with a reason to reject it.
    Nothing is applied unless all of it is valid."""
    def callback(params):
        changes = {p.name: p.value for p in params}
        try:
            schema.check(changes)
            if apply is not None:
                apply(changes)
        except (ValueError, TypeError) as exc:
            return result(False, str(exc))
        return result(True)
    return callback
