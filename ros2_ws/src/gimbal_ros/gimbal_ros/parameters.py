"""Declaring parameters with descriptors, and validating changes with a reason."""
from __future__ import annotations

from typing import Any, Callable

from rclpy.exceptions import InvalidParameterTypeException
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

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
               choices: tuple[str, ...] | None = None) -> ParameterDescriptor:
    """A ParameterDescriptor whose description states units, and a numeric range if given."""
    d = ParameterDescriptor(description=description, type=_param_type(default),
                            read_only=read_only)
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices)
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


def declare_all(node, spec: dict[str, tuple], overrides: dict[str, Any] | None = None) -> dict:
    """Declare ``spec = {name: (description, default, {descriptor kwargs})}``; return values."""
    values = {}
    for name, entry in spec.items():
        description, default = entry[0], entry[1]
        kwargs = entry[2] if len(entry) > 2 else {}
        if overrides and name in overrides:
            default = overrides[name]
        try:
            node.declare_parameter(name, default, descriptor(description, default, **kwargs))
        except InvalidParameterTypeException as exc:
            raise SystemExit(f'{node.get_name()}: parameter {name!r} has the wrong type: {exc} '
                             f'(write 60.0, not 60, for a double)') from None
        values[name] = node.get_parameter(name).value
    return values


def result(ok: bool, reason: str = '') -> SetParametersResult:
    return SetParametersResult(successful=ok, reason=reason)


def guarded(validate: Callable[[dict], None]) -> Callable:
    """Wrap ``validate(changes)`` (raises ValueError with a reason) as an on-set callback."""
    def callback(params):
        changes = {p.name: p.value for p in params}
        try:
            validate(changes)
        except (ValueError, TypeError) as exc:
            return result(False, str(exc))
        return result(True)
    return callback
