"""Declare ROS parameters from their specs (:mod:`biped_common.params`), read back, validated.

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

to stderr and exits with code 2 (no traceback). So does a ``--params-file`` of the process that
sets nothing for the node (:mod:`biped_common.params_files`), checked first when the process
asked for it (:func:`check_params_files_of`).
"""

from __future__ import annotations

import difflib
import math
from typing import Any, Iterable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

# re-exported: the nodes and tools import them from here as well
from biped_common.params import (  # noqa: F401
    EXIT_BAD_PARAMETER, ParameterError, ParamSpec, build_dataclass, exit_on_parameter_error,
    format_value, specs_for_dataclass, validate_value,
)
from biped_common.params_files import check_params_files

_BIG = 1.0e300


def ros_type(spec: ParamSpec) -> Parameter.Type:
    """The static parameter type implied by the default."""
    if spec.is_array:
        element = spec.element
        if element is None:
            if not spec.default:
                raise ValueError(f"ParamSpec '{spec.name}': empty array default needs element")
            element = type(spec.default[0])
        return {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                str: Parameter.Type.STRING_ARRAY, bool: Parameter.Type.BOOL_ARRAY}[element]
    return Parameter.Type.from_parameter_value(spec.default)


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The read-only descriptor of ``spec``: description, rules, range of a scalar."""
    d = ParameterDescriptor(description=spec.description, read_only=True,
                            additional_constraints=spec.rule_text())
    ptype = ros_type(spec)
    bounded = spec.low is not None or spec.high is not None
    if bounded and ptype == Parameter.Type.DOUBLE:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low if spec.low is not None else -_BIG),
            to_value=float(spec.high if spec.high is not None else _BIG), step=0.0)]
    elif bounded and ptype == Parameter.Type.INTEGER:
        d.integer_range = [IntegerRange(
            from_value=int(spec.low if spec.low is not None else -2 ** 62),
            to_value=int(spec.high if spec.high is not None else 2 ** 62), step=0)]
    return d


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


#: the process's arguments, whose ``--params-file`` files every node checks as it declares its
#: parameters (:func:`check_params_files_of`; empty: no check, e.g. nodes a test creates)
_process_argv: list[str] = []


def check_params_files_of(argv: Sequence[str]) -> None:
    """Make every node of this process check, in :func:`declare_parameters`, that each
    ``--params-file`` of ``argv`` sets one of its parameters (the one-node processes:
    :func:`biped_common.main_ros.run_node`)."""
    _process_argv[:] = list(argv)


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
    ParamsFileError
        For a ``--params-file`` that sets nothing for the node (see :func:`check_params_files_of`).
    """
    if _process_argv:
        check_params_files(_process_argv, [node.get_fully_qualified_name()])
    values: dict[str, Any] = {}
    for spec in specs:
        ptype = ros_type(spec)
        empty_array = spec.is_array and len(spec.default) == 0
        initial = ptype if empty_array else (list(spec.default) if spec.is_array
                                             else spec.default)
        try:
            param = node.declare_parameter(spec.name, initial, descriptor(spec))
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


def default_use_sim_time(node: Node, value: bool = True) -> None:
    """Make ``use_sim_time`` default to ``value`` unless the command line or YAML set it.

    Node(parameter_overrides=...) would beat the command line, so the default is applied after
    construction, only when no override exists.
    """
    if 'use_sim_time' not in getattr(node, '_parameter_overrides', {}):
        node.set_parameters([Parameter('use_sim_time', value=value)])
