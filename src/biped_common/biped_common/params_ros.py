"""Declare ROS parameters from frozen dataclasses, read them back once, validate, fail cleanly.

The pure packages keep their parameter sets as frozen dataclasses with defaults and validation;
a node lists one :class:`ParamSpec` per parameter (``specs_for_dataclass`` takes the defaults
from the dataclass, so the YAML, the descriptor and the code cannot disagree on a default),
declares them all with :func:`declare_parameters` (ParameterDescriptor with description,
FloatingPointRange / IntegerRange on scalars, read-only since values are read once at start-up)
and builds the dataclass with :func:`build_dataclass`.

Any invalid value -- wrong type, out of range (arrays element by element, which rclpy does not
check), wrong array length, unknown enum string, or a rule of the dataclass itself -- and any
parameter the node does not declare (a misspelt name, which rclpy would ignore) raises
:class:`ParameterError`; :func:`exit_on_parameter_error` prints the single line::

    error: parameter '<name>' = <value>: <reason>

to stderr and exits with code 2 (no traceback).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterable, NoReturn, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from biped_common.cli import EXIT_BAD_PARAMETER  # noqa: F401  (re-exported for the nodes)

_BIG = 1.0e300


class ParameterError(Exception):
    """An invalid parameter value; ``str()`` is the one-line message of the contract."""

    def __init__(self, name: str, value: Any, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"error: parameter '{name}' = {format_value(value)}: {reason}")


def format_value(value: Any) -> str:
    """Render a parameter value the way a YAML file would show it."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return '[' + ', '.join(format_value(v) for v in value) + ']'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return repr(value)


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, default, documentation and the rules it must satisfy.

    Attributes
    ----------
    name : str
        ROS parameter name (dots allowed for grouping, e.g. ``pad.alpha``).
    default : bool | int | float | str | tuple
        Default value; its type is the parameter type (a tuple is an array).
    description : str
        Shown by ``ros2 param describe``; state the unit.
    low, high : float | None
        Inclusive bounds (scalars: also the descriptor range; arrays: every element).
    choices : tuple[str, ...]
        Allowed values of a string parameter (empty = any).
    length : int | None
        Exact length of an array parameter.
    element : type | None
        Element type of an array (needed when the default is empty): float, int or str.
    field : str | None
        Dataclass field this parameter feeds (default: the name after the last dot).
    check : callable | None
        Extra rule ``value -> reason or None``.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    length: int | None = None
    element: type | None = None
    field: str | None = None
    check: Callable[[Any], str | None] | None = None

    @property
    def is_array(self) -> bool:
        return isinstance(self.default, (tuple, list))

    @property
    def field_name(self) -> str:
        return self.field if self.field is not None else self.name.rsplit('.', 1)[-1]

    def ros_type(self) -> Parameter.Type:
        """The static parameter type implied by the default."""
        if self.is_array:
            element = self.element
            if element is None:
                if not self.default:
                    raise ValueError(f"ParamSpec '{self.name}': empty array default needs element")
                element = type(self.default[0])
            return {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                    str: Parameter.Type.STRING_ARRAY, bool: Parameter.Type.BOOL_ARRAY}[element]
        return Parameter.Type.from_parameter_value(self.default)

    def rule_text(self) -> str:
        """Human-readable constraints (descriptor ``additional_constraints``)."""
        parts = []
        if self.low is not None or self.high is not None:
            lo = '-inf' if self.low is None else repr(self.low)
            hi = 'inf' if self.high is None else repr(self.high)
            parts.append(f"{'each element ' if self.is_array else ''}in [{lo}, {hi}]")
        if self.choices:
            parts.append('one of ' + ', '.join(self.choices))
        if self.length is not None:
            parts.append(f'exactly {self.length} elements')
        return '; '.join(parts)

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=True,
                                additional_constraints=self.rule_text())
        ptype = self.ros_type()
        bounded = self.low is not None or self.high is not None
        if bounded and ptype == Parameter.Type.DOUBLE:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.low if self.low is not None else -_BIG),
                to_value=float(self.high if self.high is not None else _BIG), step=0.0)]
        elif bounded and ptype == Parameter.Type.INTEGER:
            d.integer_range = [IntegerRange(
                from_value=int(self.low if self.low is not None else -2 ** 62),
                to_value=int(self.high if self.high is not None else 2 ** 62), step=0)]
        return d


def specs_for_dataclass(cls: type, table: dict[str, dict[str, Any]], prefix: str = '',
                        instance: Any = None) -> list[ParamSpec]:
    """ParamSpecs for the fields of a dataclass, defaults taken from ``instance`` or ``cls()``.

    ``table`` maps every field to keyword arguments of :class:`ParamSpec` (at least
    ``description``); a field missing from the table, or a table key that is not a field, is a
    programming error (ValueError) so the parameter list follows the dataclass.
    """
    fields = [f.name for f in dataclasses.fields(cls)]
    missing = [f for f in fields if f not in table]
    extra = [k for k in table if k not in fields]
    if missing or extra:
        raise ValueError(f'{cls.__name__} parameter table: missing {missing}, unknown {extra}')
    base = instance if instance is not None else cls()
    specs = []
    for name in fields:
        default = getattr(base, name)
        if isinstance(default, list):
            default = tuple(default)
        specs.append(ParamSpec(name=prefix + name, default=default, field=name, **table[name]))
    return specs


def _override_value(node: Node, name: str) -> Any:
    # rclpy does not expose the rejected override; the private dict is the only place it lives.
    overrides = getattr(node, '_parameter_overrides', {})
    param = overrides.get(name)
    return None if param is None else param.value


def _type_word(ptype: Parameter.Type) -> str:
    return {Parameter.Type.DOUBLE: 'a double', Parameter.Type.INTEGER: 'an integer',
            Parameter.Type.STRING: 'a string', Parameter.Type.BOOL: 'a bool',
            Parameter.Type.DOUBLE_ARRAY: 'a list of doubles',
            Parameter.Type.INTEGER_ARRAY: 'a list of integers',
            Parameter.Type.STRING_ARRAY: 'a list of strings',
            Parameter.Type.BOOL_ARRAY: 'a list of bools'}.get(ptype, ptype.name)


def validate_value(spec: ParamSpec, value: Any) -> None:
    """Raise :class:`ParameterError` unless ``value`` satisfies ``spec``."""
    items = list(value) if spec.is_array else [value]
    if spec.length is not None and len(items) != spec.length:
        raise ParameterError(spec.name, value,
                             f'expected exactly {spec.length} elements, got {len(items)}')
    for v in items:
        if isinstance(v, float) and not math.isfinite(v):
            raise ParameterError(spec.name, value, 'must be finite')
        if spec.low is not None and v < spec.low or spec.high is not None and v > spec.high:
            raise ParameterError(spec.name, value, f'out of range: {spec.rule_text()}')
        if spec.choices and v not in spec.choices:
            raise ParameterError(spec.name, value,
                                 'unknown value, expected one of ' + ', '.join(spec.choices))
    if spec.check is not None:
        reason = spec.check(value)
        if reason:
            raise ParameterError(spec.name, value, reason)


def declare_parameters(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare every spec on ``node``, read the effective values and validate them.

    Returns
    -------
    dict[str, Any]
        Parameter name -> value (arrays as tuples; an array left empty in YAML, which rcl reads
        as "not set", takes its default).

    Raises
    ------
    ParameterError
        For the first invalid value, with the reason.
    """
    values: dict[str, Any] = {}
    for spec in specs:
        ptype = spec.ros_type()
        empty_array = spec.is_array and len(spec.default) == 0
        initial = ptype if empty_array else (list(spec.default) if spec.is_array
                                             else spec.default)
        try:
            param = node.declare_parameter(spec.name, initial, spec.descriptor())
        except InvalidParameterTypeException:
            got = _override_value(node, spec.name)
            reason = f'expected {_type_word(ptype)}'
            if ptype in (Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY):
                reason += ' (write a decimal point, e.g. 100.0)'
            raise ParameterError(spec.name, got, reason) from None
        except InvalidParameterValueException:
            got = _override_value(node, spec.name)
            if isinstance(got, float) and not math.isfinite(got):
                raise ParameterError(spec.name, got, 'must be finite') from None
            raise ParameterError(spec.name, got, f'out of range: {spec.rule_text()}') from None
        value = param.value
        if value is None:
            value = spec.default
        if spec.is_array:
            value = tuple(value)
        validate_value(spec, value)
        values[spec.name] = value
    reject_unknown_parameters(node)
    return values


#: parameters rclpy itself declares or declares later (QoS overrides, at publisher creation)
_RCLPY_PARAMETER_PREFIXES = ('qos_overrides.',)


def reject_unknown_parameters(node: Node) -> None:
    """A parameter given to the node (``-p``, a params file) that it does not declare is a
    misspelling: rclpy would ignore it silently and the default would stand.

    Raises
    ------
    ParameterError
        Naming the first unknown parameter, with the closest declared names.
    """
    overrides = getattr(node, '_parameter_overrides', {})
    for name in sorted(overrides):
        if node.has_parameter(name) or name.startswith(_RCLPY_PARAMETER_PREFIXES):
            continue
        known = sorted(node._parameters)   # (rclpy has no public list of the declared names)
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ''
        raise ParameterError(name, overrides[name].value,
                             f'unknown parameter of node {node.get_name()!r}{hint}')


def build_dataclass(cls: type, specs: Sequence[ParamSpec], values: dict[str, Any],
                    **extra: Any) -> Any:
    """Construct ``cls`` from the values of ``specs`` (plus ``extra`` keyword arguments).

    A ValueError from the dataclass' own validation becomes a :class:`ParameterError` naming the
    parameter whose field the message mentions (the first one found), or the first spec.
    """
    kwargs = {s.field_name: values[s.name] for s in specs}
    kwargs.update(extra)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        message = str(exc)
        culprit = specs[0] if specs else None
        for s in specs:
            if re.search(r'\b' + re.escape(s.field_name) + r'\b', message):
                culprit = s
                break
        if culprit is None:
            raise ParameterError(cls.__name__, kwargs, message) from None
        raise ParameterError(culprit.name, values[culprit.name], message) from None


def exit_on_parameter_error(error: ParameterError) -> NoReturn:
    """Print the one-line message to stderr and exit with :data:`EXIT_BAD_PARAMETER`."""
    print(str(error), file=sys.stderr, flush=True)
    raise SystemExit(EXIT_BAD_PARAMETER)


def default_use_sim_time(node: Node, value: bool = True) -> None:
    """Make ``use_sim_time`` default to ``value`` unless the command line or YAML set it.

    Node(parameter_overrides=...) would beat the command line, so the default is applied after
    construction, only when no override exists.
    """
    if 'use_sim_time' not in getattr(node, '_parameter_overrides', {}):
        node.set_parameters([Parameter('use_sim_time', value=value)])
