"""Sweep axes: what each axis of a ``biped-sweep`` grid sets, in the nodes' parameter names.

Every axis maps one value to node-parameter overrides
``{'biped_sim': {...}, 'biped_impedance_controller': {...}, 'biped_gait_phase': {...}}``
with the parameter names of the ROS nodes (groups dotted, e.g. ``pad.k_v``). The ros backend
passes them to ``biped-walk`` as ``--set node:name:=value``; the core backend hands the same
mapping to the pure loop, so one grid means the same on both. No rclpy import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from biped_bringup.footing import CONTROLLERS
from biped_impedance_controller.controller import ControllerParams

#: node name -> ``biped-walk --set`` prefix (biped_bringup.walk.LOOP_NODES inverted)
NODE_PREFIX = {'biped_sim': 'sim', 'biped_impedance_controller': 'controller',
               'biped_gait_phase': 'gait_phase'}

Overrides = dict[str, dict[str, Any]]


@dataclass(frozen=True)
class AxisContext:
    """What an axis may need besides its value: the ground step's x [m]."""

    step_x: float


@dataclass(frozen=True)
class Axis:
    """One sweep axis.

    ``kind`` is ``float``, ``int`` or ``str``; ``low`` / ``high`` bound a number axis
    (inclusive, ``low_open``: the low bound excluded); ``choices`` are a string axis' values;
    ``label`` gives the part of a cell's directory name; ``overrides`` maps a value to node
    parameters (the pseudo-node ``footing``: :func:`biped_bringup.footing.cell_overrides`).
    """

    name: str
    description: str
    kind: type
    overrides: Callable[[Any, AxisContext], Overrides]
    label: Callable[[Any], str]
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value: Any) -> Any:
        """``value`` as this axis' type; ValueError naming the axis and the value otherwise."""
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ValueError(f'axis {self.name}: {value!r}: expected one of '
                                 f"{', '.join(self.choices)}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'axis {self.name}: {value!r} is not a number')
        v = float(value)
        if self.kind is int:
            if not (math.isfinite(v) and v == int(v)):
                raise ValueError(f'axis {self.name}: {value!r} is not a whole number')
            v = int(v)
        if not math.isfinite(v):
            raise ValueError(f'axis {self.name}: {value!r} is not a finite number')
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            raise ValueError(f"axis {self.name}: {v!r} below its range "
                             f"({'>' if self.low_open else '>='} {self.low!r})")
        if self.high is not None and v > self.high:
            raise ValueError(f'axis {self.name}: {v!r} above its range (<= {self.high!r})')
        return v


def _param(node: str, name: str) -> Callable[[Any, AxisContext], Overrides]:
    return lambda value, _ctx: {node: {name: value}}


def _ground_step(value: float, ctx: AxisContext) -> Overrides:
    # one step of the ground under the second gait, replacing the scenario's steps
    return {'biped_sim': {'ground_step_x': [float(ctx.step_x)],
                          'ground_step_height': [float(value)]}}


def _g(prefix: str) -> Callable[[Any], str]:
    return lambda v: f'{prefix}{v:g}'


def _controller(value: str, _ctx: AxisContext) -> Overrides:
    # a variant of biped_bringup.footing.CONTROLLERS: the mode and its controller parameters
    mode, params = CONTROLLERS[value]
    return {_CTL: {'mode': mode, **params}}


def _hip_knee(name: str) -> Callable[[Any, AxisContext], Overrides]:
    """Hip and knee natural frequency of a gain triple (hip, knee, ankle); ankle as default."""
    def apply(value: float, _ctx: AxisContext) -> Overrides:
        ankle = float(getattr(ControllerParams(), name)[2])
        return {_CTL: {name: [float(value), float(value), ankle]}}
    return apply


_SIM, _CTL = 'biped_sim', 'biped_impedance_controller'

#: every axis a sweep knows, by name (the spec file's keys)
AXES: dict[str, Axis] = {a.name: a for a in (
    Axis('controller', 'controller variant (biped_bringup.footing.CONTROLLERS): its mode and '
         'parameters, e.g. paper_literal = impedance with modulation paper_literal', str,
         _controller, str, choices=tuple(CONTROLLERS)),
    Axis('ground_offset_m', 'height of one ground step under the second gait (at the sweep\'s '
         'step x) [m]; replaces the scenario\'s ground', float, _ground_step,
         lambda v: f'off{v:+.3f}', low=-0.1, high=0.1),
    Axis('pad_k_v', 'pad vertical stiffness k_v [N/m] (Table 2)', float,
         _param(_SIM, 'pad.k_v'), _g('kv'), low=0.0, low_open=True),
    Axis('pad_alpha', 'pad nonlinear damping alpha [s/m] (Eq. 1)', float,
         _param(_SIM, 'pad.alpha'), _g('a'), low=0.0, low_open=True),
    Axis('pad_k_h', 'pad horizontal stiffness k_h at the toe [N/m]', float,
         _param(_SIM, 'pad.k_h'), _g('kh'), low=0.0, low_open=True),
    Axis('pad_b_h', 'pad horizontal damping b_h at the toe [N s/m]', float,
         _param(_SIM, 'pad.b_h'), _g('bh'), low=0.0),
    Axis('modulation_damping_ratio', 'damping ratio zeta set at the heel strike (Section 3.4)',
         float, _param(_CTL, 'modulation_damping_ratio'), _g('zeta'), low=0.0,
         low_open=True),
    Axis('touchdown_speed_m_s', 'planned touchdown speed of the swing foot [m/s]', float,
         _param(_CTL, 'gait.touchdown_speed_m_s'), _g('vtd'), low=0.0, low_open=True),
    Axis('step_height_m', 'unexpected ground step [m] in the gap before footfall step_strike '
         '(default 2); the scenario needs gaps between soles (spaced, uneven)', float,
         _param('footing', 'step_height_m'), lambda v: f'step{v:+.3f}', low=-0.1, high=0.1),
    Axis('step_strike', 'footfall whose gap gets the step of step_height_m', int,
         _param('footing', 'step_strike'), _g('strike'), low=1, high=20),
    Axis('sensor_noise_n', 'foot force sensor noise sigma [N] (what detector and controller '
         'read, never the physics)', float, _param(_SIM, 'sensor.noise_n'), _g('noise'),
         low=0.0, high=1.0e4),
    Axis('sensor_delay_ms', 'foot force sensor delay [ms] (whole control periods)', float,
         _param(_SIM, 'sensor.delay_ms'), _g('delay'), low=0.0, high=1000.0),
    Axis('base_mass_error_pct', "controller model's base mass off by this much [%]", float,
         _param(_CTL, 'model_base_mass_error_pct'), _g('mass'), low=-90.0, high=1000.0),
    Axis('ct_stance_wn', 'computed torque: stance hip and knee natural frequency [rad/s] '
         '(ct_natural_frequency; ankle as default)', float, _hip_knee('ct_natural_frequency'),
         _g('ctst'), low=0.0, low_open=True),
    Axis('ct_swing_wn', 'computed torque: swing hip and knee natural frequency [rad/s] '
         '(ct_swing_natural_frequency; ankle as default)', float,
         _hip_knee('ct_swing_natural_frequency'), _g('ctsw'), low=0.0, low_open=True),
)}

#: the axes of the options --controllers, --ground-offsets, --pad-k-v, --pad-alpha, in the
#: order that made the cell names of earlier sweeps
LEGACY_AXES = ('controller', 'ground_offset_m', 'pad_k_v', 'pad_alpha')


def merge_overrides(*parts: Overrides) -> Overrides:
    """Node -> parameter mappings laid one on the other (later wins per parameter)."""
    out: Overrides = {}
    for part in parts:
        for node, params in part.items():
            out.setdefault(node, {}).update(params)
    return out


def cell_overrides(values: Mapping[str, Any], ctx: AxisContext) -> Overrides:
    """The node parameters of one cell (``values``: axis name -> value)."""
    return merge_overrides(*(AXES[name].overrides(v, ctx) for name, v in values.items()))


def cell_name(values: Mapping[str, Any]) -> str:
    """Directory-safe id of a cell, the axes' labels in their order, e.g.
    ``impedance_off-0.010_kv20000_a0.5``."""
    return '_'.join(AXES[name].label(v) for name, v in values.items())


def check_axes(axes: Mapping[str, Sequence[Any]]) -> dict[str, list[Any]]:
    """Each axis' values checked and typed; ValueError (one line) for an unknown axis, an empty
    list, a bad or repeated value."""
    out: dict[str, list[Any]] = {}
    for name, values in axes.items():
        if name not in AXES:
            raise ValueError(f'unknown axis {name!r} (known: {", ".join(AXES)})')
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
            values = [values]
        if not values:
            raise ValueError(f'axis {name}: no values (an empty range)')
        checked: list[Any] = []
        for v in values:
            c = AXES[name].check(v)
            if c in checked:   # == also equates 0.0 and -0.0
                raise ValueError(f'axis {name}: {v!r} given twice')
            checked.append(c)
        out[name] = checked
    return out


def overrides_as_sets(overrides: Overrides) -> list[str]:
    """``biped-walk --set`` items of node-parameter overrides (real nodes only: resolve the
    ``footing`` pseudo-node first, :func:`biped_bringup.footing.cell_parameters`)."""
    sets = []
    for node, params in overrides.items():
        for name, value in params.items():
            sets.append(f'{NODE_PREFIX[node]}:{name}:={_yaml_value(value)}')
    return sets


def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_value(v) for v in value) + ']'
    return str(value)
