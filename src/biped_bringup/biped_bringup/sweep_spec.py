"""A sweep's specification: axes (name -> values), scenario, duration, backend, seed; its grid of
cells and each cell's stable key. No rclpy import.

Spec file (YAML, ``biped-sweep --spec FILE``)::

    scenario: uneven          # optional, like each scalar below (command-line options win)
    duration: 2.0             # simulated s per cell
    backend: core             # core | ros
    seed: 0                   # sweep seed: each cell's random inputs are seeded from it
    step_x: 0.18              # x of the ground step of the ground_offset_m axis [m]
    axes:                     # axis -> a list, or a range
      controller: [impedance, computed_torque]
      ground_offset_m: {start: -0.04, stop: 0.04, step: 0.005}   # both ends included
      modulation_damping_ratio: {start: 1, stop: 100, num: 10, log: true}

A range is ``{start, stop, num}`` (evenly spaced, ends included; ``log: true`` log-spaced) or
``{start, stop, step}``. The axes are those of :data:`biped_bringup.sweep_axes.AXES`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from biped_bringup.sweep_axes import (
    AXES, AxisContext, cell_name, cell_overrides, check_axes,
)

SPEC_KEYS = ('scenario', 'duration', 'backend', 'seed', 'step_x', 'axes')
BACKENDS = ('core', 'ros')


class SpecError(ValueError):
    """A bad spec; the message is one line naming the bad key or value."""


def expand_values(name: str, values: Any) -> list[Any]:
    """An axis' values from a list, a scalar or a range mapping (SpecError when bad)."""
    if not isinstance(values, Mapping):
        return list(values) if isinstance(values, (list, tuple)) else [values]
    keys = set(values)
    allowed = {'start', 'stop', 'num', 'step', 'log'}
    if keys - allowed:
        raise SpecError(f'axis {name}: unknown range key(s) {sorted(keys - allowed)} '
                        f'(expected start, stop and num or step, log)')
    if not {'start', 'stop'} <= keys or ('num' in keys) == ('step' in keys):
        raise SpecError(f'axis {name}: a range needs start, stop and one of num, step')
    nums = {k: values[k] for k in ('start', 'stop', 'num', 'step') if k in values}
    for k, v in nums.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SpecError(f'axis {name}: range {k} {v!r} is not a finite number')
    start, stop = float(values['start']), float(values['stop'])
    log = bool(values.get('log', False))
    if log and (start <= 0 or stop <= 0):
        raise SpecError(f'axis {name}: a log range needs start and stop > 0')
    if 'num' in values:
        num = values['num']
        if int(num) != num or num < 1:
            raise SpecError(f'axis {name}: range num {num!r}: no values (an empty range)')
        if num == 1:
            out = [start]
        else:
            out = (np.geomspace if log else np.linspace)(start, stop, int(num)).tolist()
    else:
        if log:
            raise SpecError(f'axis {name}: log needs num, not step')
        step = float(values['step'])
        if step == 0 or (stop - start) / step < 0:
            raise SpecError(f'axis {name}: range from {start!r} to {stop!r} by {step!r}: no '
                            'values (an empty range)')
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        out = [start + i * step for i in range(n)]
    return [round(v, 12) for v in out]


@dataclass
class Spec:
    """A whole sweep: ``axes`` (name -> checked values, in order) and the cells' settings."""

    axes: dict[str, list[Any]]
    scenario: str = 'uneven'
    duration: float = 4.0
    backend: str = 'core'
    seed: int = 0
    step_x: float | None = None
    extra_sets: list[str] = field(default_factory=list)


def load_spec_file(path: Path) -> dict[str, Any]:
    """The raw mapping of a spec file (SpecError naming the file when unreadable or bad)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise SpecError(f'--spec {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise SpecError(f'--spec {path}: not YAML ({getattr(exc, "problem", None) or exc})'
                        ) from None
    if not isinstance(data, Mapping):
        raise SpecError(f'--spec {path}: expected a mapping with {", ".join(SPEC_KEYS)}')
    unknown = [k for k in data if k not in SPEC_KEYS]
    if unknown:
        raise SpecError(f'--spec {path}: unknown key {unknown[0]!r} (expected '
                        f'{", ".join(SPEC_KEYS)})')
    axes = data.get('axes', {})
    if not isinstance(axes, Mapping):
        raise SpecError(f'--spec {path}: axes must be a mapping axis -> values')
    return dict(data)


def build_axes(raw: Mapping[str, Any]) -> dict[str, list[Any]]:
    """Axis name -> checked values (SpecError for an unknown axis, an empty range, a NaN...)."""
    try:
        expanded = {}
        for name, values in raw.items():
            if name not in AXES:
                raise SpecError(f'unknown axis {name!r} (known: {", ".join(AXES)})')
            expanded[name] = expand_values(name, values)
        axes = check_axes(expanded)
    except SpecError:
        raise
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    if 'controller' not in axes:   # every cell needs a control mode
        axes = {'controller': ['impedance'], **axes}
    return axes


@dataclass(frozen=True)
class CellSpec:
    """One cell: axis values, its node-parameter overrides, its name and key, and what its
    random inputs are drawn from (:func:`draw_key`)."""

    values: dict[str, Any]
    overrides: dict[str, dict[str, Any]]
    name: str
    key: str
    draw: str


def cell_key(overrides: Mapping[str, Any], spec: Spec, code_version: str) -> str:
    """Stable id of a cell's result: a hash of what decides it (the node parameters it sets,
    scenario, duration, backend, extra ``--set`` items, sweep seed, code version). Any change
    of one makes it another cell, which ``--resume`` computes again."""
    what = {'overrides': overrides, 'scenario': spec.scenario,
            'duration_s': float(spec.duration), 'backend': spec.backend,
            'extra_sets': list(spec.extra_sets), 'seed': int(spec.seed),
            'code_version': code_version}
    text = json.dumps(what, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def draw_key(overrides: Mapping[str, Any], spec: Spec) -> str:
    """What a cell's random inputs (sensor noise) are drawn from, with the sweep seed: the cell
    itself (the node parameters it sets, scenario, duration, extra ``--set`` items), not the
    code version or the backend. A cell draws the same noise after an edit of the code and on
    either backend, so that two versions or backends are compared on the same draw."""
    what = {'overrides': overrides, 'scenario': spec.scenario,
            'duration_s': float(spec.duration), 'extra_sets': list(spec.extra_sets)}
    text = json.dumps(what, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def grid(spec: Spec, step_x: float, code_version: str) -> list[CellSpec]:
    """Every combination of the axes' values, the first axis slowest; SpecError when two
    cells would share a directory name (values closer than the name's rounding)."""
    names = list(spec.axes)
    ctx = AxisContext(step_x=step_x)
    cells: list[CellSpec] = []
    seen: dict[str, dict[str, Any]] = {}
    for combo in itertools.product(*(spec.axes[n] for n in names)):
        values = dict(zip(names, combo))
        name = cell_name(values)
        other = seen.setdefault(name, values)
        if other is not values:
            clash = ', '.join(f'{k} {other[k]!r} and {values[k]!r}' for k in names
                              if other[k] != values[k])
            raise SpecError(f'{clash} both name the cell directory cells/{name}; make them '
                            'differ more')
        overrides = cell_overrides(values, ctx)
        cells.append(CellSpec(values, overrides, name, cell_key(overrides, spec, code_version),
                              draw_key(overrides, spec)))
    return cells
