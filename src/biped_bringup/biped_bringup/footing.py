"""Footing metrics of one map cell: a core-loop run, measured as ``biped-analyze`` measures a bag.

The metric definitions (strikes before the fall only, liftoffs in weight acceptance, peak and
impact load, time to accept 80 % of the weight, fall) are :mod:`biped_analysis.strikes`, the
very functions ``biped-analyze`` applies to a recorded ROS run; :func:`footing_metrics` applies
them to the same series taken from a :class:`~biped_bringup.core_loop.CoreLog`, so a map cell
made with the core backend and one made with the ros backend agree.

Interface of the sweep engine's core backend (stable)::

    run_footing_cell(overrides: dict, scenario: str, controller: str, duration: float,
                     seed: int) -> dict

``overrides``: {node name: {dotted ROS parameter name: value}} for ``biped_sim``,
``biped_impedance_controller``, ``biped_gait_phase`` (as
:func:`biped_bringup.core_loop.run_core_loop` takes them), plus an optional pseudo-node
``footing`` with ``step_height_m`` (float, m) and ``step_strike`` (int, default 2): an
unexpected ground step of that height (relative to the ground before it; the scenario's
later steps give way) whose edge lies in the gap before footfall
``step_strike`` (:func:`biped_bringup.scenarios.ground_step_before`; the scenario needs a gap
between soles: ``spaced``). ``controller``: a key of :data:`CONTROLLERS` (the three modes and
``paper_literal``). ``seed``: the sensor noise seed (``sensor.seed``; an explicit
``biped_sim: sensor.seed`` override wins). Returns a JSON-ready dict with the keys of
:data:`METRIC_KEYS`::

    fallen (bool), fall_time_s (float | None), steps (int: strikes before the fall),
    bounces (int: strikes with a liftoff in weight acceptance), liftoffs (int: total),
    max_peak_force_n (float | None), max_impact_peak_force_n (float | None),
    accept_80_s (float | None: median over the strikes that reach it),
    accept_80_missing (int: strikes without it), recontacts (int: contacts after
             less than MIN_AIRBORNE_S in the air, before the fall),
    strikes (list of per-strike dicts: leg, t, liftoffs, peak_force_n, impact_peak_force_n,
             max_compression_m, weight_acceptance_s, airborne_s, accept_80_s),
    controller_strikes (int: strikes the controller took before the fall; None from
             a bag),
    torque_at_limit_fraction (float: share of the ticks before the fall with a joint at the
             torque limit)

A bad parameter raises :class:`biped_common.params.ParameterError` (one line naming it); an
unknown scenario or controller ValueError. The ros backend runs the same cell from
:func:`cell_parameters` (scenario, mode, per-node parameters for ``biped-walk --set``) and turns
its ``biped-analyze --json`` into the same keys with :func:`metrics_from_analysis`. No rclpy
import.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from biped_analysis.strikes import (  # noqa: F401 -- the definitions, re-exported
    ACCEPT_FRACTION, ACCEPT_WINDOW_S, FALL_HEIGHT_M, FALL_PITCH_RAD, IMPACT_WINDOW_S,
    MIN_AIRBORNE_S, ROBOT_WEIGHT_N, WINDOW_MAX_S, accept_time, airborne_before,
    classify_strikes, fall_time_on, strike_metrics, summary, wa_end,
)

#: controller variants of the maps: name -> (mode, controller parameter overrides)
CONTROLLERS: dict[str, tuple[str, dict[str, Any]]] = {
    'impedance': ('impedance', {}),
    'paper_literal': ('impedance', {'modulation': 'paper_literal'}),
    'impedance_no_modulation': ('impedance_no_modulation', {}),
    'computed_torque': ('computed_torque', {}),
}
METRIC_KEYS = ('fallen', 'fall_time_s', 'steps', 'bounces', 'liftoffs', 'max_peak_force_n',
               'max_impact_peak_force_n', 'accept_80_s', 'accept_80_missing', 'recontacts',
               'strikes', 'controller_strikes', 'torque_at_limit_fraction')


# ---------------------------------------------------------------------------- core loop runs
def series_from_core_log(log: Any) -> dict[str, Any]:
    """The series of a :class:`~biped_bringup.core_loop.CoreLog` (recorded with ``record``):
    what a bag of the same run holds on the same topics, at the same stamps."""
    a = log.arrays()
    if not len(a['t']):
        raise ValueError('footing metrics need a core-loop run recorded with record=True')
    q = a['q']
    return {'contacts_t': a['t'], 'compression': a['compression'],
            'force': a['vertical_force'], 'phase_t': a['t'],
            'phase': [tuple(p) for p in log.phase], 'strikes': list(log.heel_strikes),
            'odom_t': a['t'], 'pose': q[:, :3]}


def footing_metrics(log: Any, controller: Any = None,
                    ground_steps: Sequence[tuple[float, float]] | None = None) -> dict[str, Any]:
    """Footing metrics (keys :data:`METRIC_KEYS`) of a core-loop run.

    Parameters
    ----------
    log : CoreLog
        Recorded run (``record=True``).
    controller : WalkingController, optional
        Its strikes before its own fall give ``controller_strikes``, its torque limit the
        ``torque_at_limit_fraction`` (None without it).
    ground_steps : sequence of (x_start, height), optional
        The ground the run was on; default: the one in ``log.setup``.
    """
    series = series_from_core_log(log)
    if ground_steps is None:
        ground_steps = log.setup.ground.steps if log.setup is not None else ()
    fall_t = fall_time_on(series['odom_t'], series['pose'], ground_steps)
    strikes, recontacts = classify_strikes(series, fall_t)
    out: dict[str, Any] = {'fallen': fall_t is not None,
                           'fall_time_s': None if fall_t is None else round(fall_t, 3)}
    out.update(summary(strikes))
    out['recontacts'] = len(recontacts)
    out['strikes'] = strikes
    out['controller_strikes'] = None
    out['torque_at_limit_fraction'] = None
    if controller is not None:
        until = math.inf if fall_t is None else fall_t
        out['controller_strikes'] = sum(1 for s in controller.strikes if s.t < until)
        tau = np.abs(np.asarray(log.tau))[series['contacts_t'] <= until]
        limit = controller.params.torque_limit
        out['torque_at_limit_fraction'] = (round(float(np.mean(tau.max(axis=1) >= 0.999 * limit)),
                                                 4) if len(tau) else None)
    return {k: out[k] for k in METRIC_KEYS}


def cell_overrides(overrides: dict | None, scenario: Any, seed: int) -> dict[str, dict]:
    """The per-node overrides of a cell: the ``footing`` pseudo-node turned into the ground
    step it means, the seed into ``sensor.seed`` (unless the overrides set it)."""
    from biped_bringup.scenarios import ground_step_before
    from biped_common.params import ParameterError
    nodes = {k: dict(v or {}) for k, v in (overrides or {}).items()}
    footing = nodes.pop('footing', {})
    unknown = sorted(set(footing) - {'step_height_m', 'step_strike'})
    if unknown:
        raise ParameterError(f'footing.{unknown[0]}', footing[unknown[0]],
                             'unknown footing axis (expected step_height_m, step_strike)')
    sim = nodes.setdefault('biped_sim', {})
    sim.setdefault('sensor.seed', int(seed))
    if 'step_height_m' in footing:
        height, strike = footing['step_height_m'], footing.get('step_strike', 2)
        if 'ground_step_x' in sim or 'ground_step_height' in sim:
            raise ParameterError('footing.step_height_m', height,
                                 'set either the footing step or ground_step_x/_height')
        try:
            x, h = ground_step_before(scenario.gait, int(strike), float(height))
        except (TypeError, ValueError) as exc:
            raise ParameterError('footing.step_height_m', height, str(exc)) from None
        # relative to the ground before the edge: the scenario's steps before it stay
        kept = [(sx, sh) for sx, sh in scenario.ground.steps if sx < x]
        steps = kept + [(x, (kept[-1][1] if kept else 0.0) + h)]
        sim['ground_step_x'] = [float(s[0]) for s in steps]
        sim['ground_step_height'] = [float(s[1]) for s in steps]
    return nodes


def cell_parameters(overrides: dict | None, scenario: str, controller: str,
                    seed: int) -> tuple[Any, str, dict[str, dict]]:
    """``(scenario, mode, per-node overrides)`` of a cell: what both backends run.

    The core backend passes them to :func:`~biped_bringup.core_loop.run_core_loop`; the ros
    backend gives the same per-node parameters to ``biped-walk`` (``--set NODE:NAME:=VALUE``),
    so a cell means the same run on both.
    """
    from biped_bringup.scenarios import get_scenario
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller '{controller}' (expected one of "
                         f"{', '.join(CONTROLLERS)})")
    sc = get_scenario(scenario)
    mode, variant = CONTROLLERS[controller]
    nodes = cell_overrides(overrides, sc, seed)
    ctl = nodes.setdefault('biped_impedance_controller', {})
    for key, value in variant.items():
        ctl.setdefault(key, value)
    return sc, mode, nodes


def metrics_from_analysis(analysis: dict[str, Any]) -> dict[str, Any]:
    """The :data:`METRIC_KEYS` of a ``biped-analyze --json`` result (the ros backend's cell):
    the same definitions, from the bag (``controller_strikes`` is None: the controller's own
    strike list is not recorded)."""
    out = {'fallen': analysis['fallen'], 'fall_time_s': analysis['fall_time_s']}
    out.update(summary(analysis['strikes']))
    out['recontacts'] = len(analysis.get('recontacts') or [])
    out['strikes'] = analysis['strikes']
    out['controller_strikes'] = None
    out['torque_at_limit_fraction'] = analysis.get('torque_at_limit_fraction')
    return {k: out[k] for k in METRIC_KEYS}


#: a fallen cell's run goes on this long after the fall [s]: every window of a strike before
#: the fall (weight acceptance, the 80 % acceptance) ends by then, so its metrics are those of
#: the whole run
AFTER_FALL_S = ACCEPT_WINDOW_S + 0.1


def stop_after_fall(ground: Any, after_s: float = AFTER_FALL_S):
    """``stop(t, q)`` for :func:`~biped_bringup.core_loop.run_core_loop`: True from
    ``after_s`` after the first tick that :func:`fall_time_on` would call down (hip axis below
    ``FALL_HEIGHT_M`` above ``ground``, or ``|pitch| > FALL_PITCH_RAD``)."""
    fell: list[float] = []

    def stop(t: float, q: np.ndarray) -> bool:
        if not fell and (q[1] - ground.height(float(q[0])) < FALL_HEIGHT_M
                         or abs(q[2]) > FALL_PITCH_RAD):
            fell.append(t)
        return bool(fell) and t >= fell[0] + after_s
    return stop


def run_footing_cell(overrides: dict, scenario: str, controller: str, duration: float,
                     seed: int) -> dict[str, Any]:
    """One map cell on the pure closed loop: its footing metrics (module docstring). A run
    that falls ends :data:`AFTER_FALL_S` after its fall (the same metrics, less time)."""
    from biped_bringup.core_loop import core_setup, run_core_loop
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration {duration!r} s must be positive and finite')
    sc, mode, nodes = cell_parameters(overrides, scenario, controller, seed)
    ground = core_setup(sc, mode, nodes).ground
    log, ctrl = run_core_loop(sc, mode, duration, overrides=nodes,
                              stop=stop_after_fall(ground))
    return footing_metrics(log, ctrl)
