"""Parameter specifications from frozen dataclasses, validated, one-line errors; no ROS.

The pure packages keep their parameter sets as frozen dataclasses with defaults and validation;
a node's ``*_params.py`` lists one :class:`ParamSpec` per parameter (``specs_for_dataclass``
takes the defaults from the dataclass, so the YAML, the descriptor and the code cannot disagree
on a default). :mod:`biped_common.params_ros` declares them on a node (descriptors, ranges,
unknown names) and builds the dataclass with :func:`build_dataclass`.

Any invalid value -- wrong type, out of range (arrays element by element), wrong array length,
unknown enum string, or a rule of the dataclass itself -- raises :class:`ParameterError`;
:func:`exit_on_parameter_error` prints the single line::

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
from typing import Any, Callable, Mapping, NoReturn, Sequence

from biped_common.cli import EXIT_BAD_PARAMETER  # noqa: F401  (re-exported for the nodes)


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


# ------------------------------------------------------------------ overrides without ROS
_TYPE_WORDS = {float: 'a double', int: 'an integer', str: 'a string', bool: 'a bool'}


def _typed(spec: ParamSpec, value: Any) -> Any:
    """``value`` as the spec's type (an int is taken for a double); ParameterError otherwise.

    The same types a ROS parameter file accepts, except that a whole number is a valid double
    here (a sweep axis ``[1, 2, 5]`` means doubles).
    """
    want = (spec.element or (type(spec.default[0]) if spec.default else float)
            if spec.is_array else type(spec.default))

    def one(v: Any) -> Any:
        if want is float and isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
        if type(v) is want:
            return v
        word = _TYPE_WORDS.get(want, want.__name__)
        what = f'elements of {word}' if spec.is_array else word
        raise ParameterError(spec.name, value, f'expected {what}')

    if spec.is_array:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ParameterError(spec.name, value, 'expected a list')
        return tuple(one(v) for v in value)
    return one(value)


def values_with_overrides(specs: Sequence[ParamSpec], overrides: Mapping[str, Any],
                          owner: str = 'node') -> dict[str, Any]:
    """Parameter name -> value: the specs' defaults with ``overrides`` applied and checked.

    What :func:`biped_common.params_ros.declare_parameters` gives a node for the same values
    in a parameter file, without ROS: each override must name a spec (ParameterError naming
    the closest names otherwise), have its type and satisfy its rules.
    """
    by_name = {s.name: s for s in specs}
    values = {s.name: s.default for s in specs}
    for name, value in overrides.items():
        spec = by_name.get(name)
        if spec is None:
            close = difflib.get_close_matches(name, list(by_name), n=3, cutoff=0.6)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ''
            raise ParameterError(name, value, f'unknown parameter of {owner}{hint}')
        value = _typed(spec, value)
        validate_value(spec, value)
        values[name] = value
    return values
