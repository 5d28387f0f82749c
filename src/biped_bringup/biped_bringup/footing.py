"""Footing metrics of one run: the strikes before the fall, their bounces, loads and acceptance.

The same definitions for a run of the pure closed loop (:func:`footing_metrics` of a
:class:`~biped_bringup.core_loop.CoreLog`) and for a recorded ROS run (``biped-analyze``, which
calls :func:`strike_metrics`, :func:`classify_strikes` and :func:`fall_time_on` here on the
series read from the bag), so a map cell made with the core backend and one made with the ros
backend agree. Everything is computed from a *series* (a dict of arrays, the bag's topics)::

    contacts_t (n,) [s], compression (n, 4) [m], force (n, 4) [N]   /foot_contacts
        (pads l_heel, l_toe, r_heel, r_toe; force is what the sensors report)
    phase_t (m,) [s], phase [(left, right) phase names] (m)           /gait_phase
    strikes [(leg, t_strike [s], load [N])]                          /heel_strike
    odom_t (k,) [s], pose (k, 3) base x, z, pitch [m, m, rad]         /ground_truth/odom

Definitions (SI units):

* **fallen / fall_time_s**: first time the hip axis is below ``FALL_HEIGHT_M`` above the ground
  under it or ``|pitch| > FALL_PITCH_RAD``.
* **strike**: a /heel_strike event (the detector's) before the fall, after at least
  ``MIN_AIRBORNE_S`` in the air (shorter airborne spells are *recontacts*, not steps). Strikes
  after the fall are never counted.
* per strike, over its weight acceptance (strike to the phase leaving weight acceptance,
  at most ``WINDOW_MAX_S``): **liftoffs** (contact losses from the raw pad compression: every
  bounce counts), **peak_force_n** (foot's vertical load), **impact_peak_force_n** (peak in the
  first ``IMPACT_WINDOW_S``), **max_compression_m**; and **accept_80_s**: the time from the
  strike until the foot's load reaches 80 % of the robot's weight and stays there to the end of
  ``ACCEPT_WINDOW_S`` or of the run (None if it never does: the impact spike alone does not
  count; None too if the run ends inside the weight acceptance).

Interface of the sweep engine's core backend (stable)::

    run_footing_cell(overrides: dict, scenario: str, controller: str, duration: float,
                     seed: int) -> dict

``overrides``: {node name: {dotted ROS parameter name: value}} for ``biped_sim``,
``biped_impedance_controller``, ``biped_gait_phase`` (as
:func:`biped_bringup.core_loop.run_core_loop` takes them), plus an optional pseudo-node
``footing`` with ``step_height_m`` (float, m) and ``step_strike`` (int, default 2): an
unexpected ground step of that height whose edge lies in the gap before footfall
``step_strike`` (:func:`biped_bringup.scenarios.ground_step_before`; the scenario needs a gap
between soles: ``step``). ``controller``: a key of :data:`CONTROLLERS` (the three modes and
``paper_literal``). ``seed``: the sensor noise seed (``sensor.seed``; an explicit
``biped_sim: sensor.seed`` override wins). Returns a JSON-ready dict with the keys of
:data:`METRIC_KEYS`::

    fallen (bool), fall_time_s (float | None), steps (int: strikes before the fall),
    bounces (int: strikes with a liftoff in weight acceptance), liftoffs (int: total),
    max_peak_force_n (float | None), max_impact_peak_force_n (float | None),
    accept_80_s (float | None: median over the strikes that reach it),
    accept_80_missing (int: strikes that never reach it), recontacts (int),
    strikes (list of per-strike dicts: leg, t, liftoffs, peak_force_n, impact_peak_force_n,
             max_compression_m, weight_acceptance_s, airborne_s, accept_80_s),
    controller_strikes (int: strikes the controller took, before its fall),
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

from biped_model.params import RobotParams
from biped_sim.ground import GroundProfile

FALL_HEIGHT_M = 0.35
FALL_PITCH_RAD = 0.7
WINDOW_MAX_S = 0.3
IMPACT_WINDOW_S = 0.03   #: the impact: the first 30 ms after the strike, before the weight comes
#: a heel strike ends a swing: a contact after a shorter time in the air is a re-contact (a
#: foot tapping down right after lift-off, or bouncing on after its weight acceptance)
MIN_AIRBORNE_S = 0.1
ACCEPT_FRACTION = 0.8    #: "accepted": the foot carries this fraction of the robot's weight
ACCEPT_WINDOW_S = 0.5    #: ... from then on until this long after the strike
LEGS = ('left', 'right')
#: the robot's weight [N] (the simulator's model, never changed by a run)
ROBOT_WEIGHT_N = RobotParams().total_mass * RobotParams().gravity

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


# ---------------------------------------------------------------------------- per strike
def wa_end(series: dict[str, Any], leg: str, t_strike: float) -> float:
    """End of the weight acceptance that starts at ``t_strike`` (phase leaves it) [s]."""
    k = LEGS.index(leg)
    times = series['phase_t']
    end = t_strike + WINDOW_MAX_S
    start = int(np.searchsorted(times, t_strike))
    entered = False  # the strike time precedes its confirmation by the hold time
    for i in range(start, len(times)):
        if times[i] > end:
            break
        in_wa = series['phase'][i][k] == 'weight_acceptance'
        if in_wa:
            entered = True
        elif entered:
            return float(times[i])
    return end


def airborne_before(series: dict[str, Any], leg: str, t_strike: float) -> float:
    """Time in the air before the contact that ``t_strike`` belongs to [s] (inf: first contact).

    The strike is dated when the load crosses the detector's threshold; the pad touched a few
    samples earlier. Walk back over that contact, then over the airborne spell before it.
    """
    k = LEGS.index(leg)
    t = series['contacts_t']
    touching = series['compression'][:, 2 * k:2 * k + 2].max(axis=1) > 0.0
    i = min(int(np.searchsorted(t, t_strike)), len(t) - 1)
    while i > 0 and touching[i - 1]:
        i -= 1
    start = i
    while i > 0 and not touching[i - 1]:
        i -= 1
    if i == 0 and not touching[0]:
        return float('inf')
    return float(t[start] - t[i])


def accept_time(series: dict[str, Any], leg: str, t_strike: float,
                weight_n: float = ROBOT_WEIGHT_N) -> float | None:
    """Time from ``t_strike`` until the foot's load reaches ``ACCEPT_FRACTION`` of ``weight_n``
    and stays at or above it until ``t_strike + ACCEPT_WINDOW_S`` (or the end of the series,
    if that comes first) [s]; None if it never does, or if the series ends before the weight
    acceptance does."""
    k = LEGS.index(leg)
    t = series['contacts_t']
    if not len(t) or t[-1] < wa_end(series, leg, t_strike):
        return None
    end = min(t_strike + ACCEPT_WINDOW_S, float(t[-1]))
    w = (t >= t_strike) & (t <= end)
    load = series['force'][w][:, 2 * k] + series['force'][w][:, 2 * k + 1]
    below = np.flatnonzero(load < ACCEPT_FRACTION * weight_n)
    if not len(load) or (len(below) and below[-1] == len(load) - 1):
        return None
    first = 0 if not len(below) else int(below[-1]) + 1
    return float(t[w][first] - t_strike)


def strike_metrics(series: dict[str, Any], leg: str, t_strike: float) -> dict[str, Any]:
    """Liftoffs, peak load, compression and acceptance of one strike's weight acceptance."""
    k = LEGS.index(leg)
    t = series['contacts_t']
    t_end = wa_end(series, leg, t_strike)
    w = (t >= t_strike) & (t < t_end)
    comp = series['compression'][w][:, 2 * k:2 * k + 2]
    load = series['force'][w][:, 2 * k] + series['force'][w][:, 2 * k + 1]
    impact = load[t[w] < t_strike + IMPACT_WINDOW_S]
    in_contact = comp.max(axis=1) > 0.0 if len(comp) else np.zeros(0, bool)
    liftoffs = int(np.sum(in_contact[:-1] & ~in_contact[1:])) if len(in_contact) > 1 else 0
    accept = accept_time(series, leg, t_strike)
    return {'leg': leg, 't': round(float(t_strike), 4), 'liftoffs': liftoffs,
            'peak_force_n': round(float(load.max()) if len(load) else 0.0, 2),
            'impact_peak_force_n': round(float(impact.max()) if len(impact) else 0.0, 2),
            'max_compression_m': round(float(comp.max()) if comp.size else 0.0, 5),
            'weight_acceptance_s': round(float(t_end - t_strike), 4),
            'airborne_s': round(min(airborne_before(series, leg, t_strike), 1e6), 4),
            'accept_80_s': None if accept is None else round(accept, 4)}


# ---------------------------------------------------------------------------- per run
def fall_time_on(t: np.ndarray, pose: np.ndarray,
                 ground_steps: Sequence[tuple[float, float]] = ()) -> float | None:
    """First time [s] the robot is down: hip axis below ``FALL_HEIGHT_M`` above the ground
    (steps ``((x_start, height), ...)``, GroundProfile's rule) or ``|pitch| > FALL_PITCH_RAD``;
    None if never. ``t`` (n,) [s], ``pose`` (n, 3) base x, z, pitch [m, m, rad]."""
    if not len(pose):
        return None
    ground = GroundProfile(tuple(ground_steps))
    floor = np.array([ground.height(float(x)) for x in pose[:, 0]])
    down = (pose[:, 1] - floor < FALL_HEIGHT_M) | (np.abs(pose[:, 2]) > FALL_PITCH_RAD)
    return float(t[int(np.argmax(down))]) if down.any() else None


def classify_strikes(series: dict[str, Any], fall_t: float | None
                     ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(strikes, recontacts): :func:`strike_metrics` of each /heel_strike event before the
    fall (``fall_t`` None: all), split by ``MIN_AIRBORNE_S`` in the air before it."""
    events = [strike_metrics(series, leg, t) for leg, t, _load in series['strikes']
              if fall_t is None or t < fall_t]
    strikes = [e for e in events if e['airborne_s'] >= MIN_AIRBORNE_S]
    recontacts = [e for e in events if e['airborne_s'] < MIN_AIRBORNE_S]
    return strikes, recontacts


def summary(strikes: list[dict[str, Any]]) -> dict[str, Any]:
    """The map keys of a run's strikes (see the module docstring)."""
    accepted = [s['accept_80_s'] for s in strikes if s.get('accept_80_s') is not None]
    return {
        'steps': len(strikes),
        'bounces': sum(1 for s in strikes if s['liftoffs'] > 0),
        'liftoffs': sum(s['liftoffs'] for s in strikes),
        'max_peak_force_n': max((s['peak_force_n'] for s in strikes), default=None),
        'max_impact_peak_force_n': max((s['impact_peak_force_n'] for s in strikes),
                                       default=None),
        'accept_80_s': round(float(np.median(accepted)), 4) if accepted else None,
        'accept_80_missing': len(strikes) - len(accepted),
    }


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
        steps = [(sx, sh) for sx, sh in scenario.ground.steps if sx < x] + [(x, h)]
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


def run_footing_cell(overrides: dict, scenario: str, controller: str, duration: float,
                     seed: int) -> dict[str, Any]:
    """One map cell on the pure closed loop: its footing metrics (module docstring)."""
    from biped_bringup.core_loop import run_core_loop
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration {duration!r} s must be positive and finite')
    sc, mode, nodes = cell_parameters(overrides, scenario, controller, seed)
    log, ctrl = run_core_loop(sc, mode, duration, overrides=nodes)
    return footing_metrics(log, ctrl)
