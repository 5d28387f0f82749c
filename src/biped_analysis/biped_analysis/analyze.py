"""biped-analyze: walking metrics from a recorded run (an MCAP bag of biped-walk/biped-record).

Metrics (SI units)::

    steps               heel strikes before the robot fell (or in the whole run); a strike
                        ends a swing of at least 0.1 s, shorter airborne spells are listed as
                        recontacts (a foot tapping down after lift-off or bouncing on)
    fallen              hip below fall_height_m (0.35 m) above the ground or |pitch| > 0.7 rad
    base_tracking_rms_m RMS distance of the hip from the planned hip trajectory
    torque_at_limit_fraction  share of the /joint_commands before the fall with a joint at the
                        controller's torque_limit (clipped): a law that is unstable in discrete
                        time shows here (None without /joint_commands in the bag)
    strikes[]           per heel strike: leg, t, liftoffs (contact losses during its weight
                        acceptance, from the raw pad compression: every bounce counts),
                        peak_force_n (vertical pad load) and max_compression_m in that window,
                        impact_peak_force_n: the peak load in the first 30 ms (the impact),
                        accept_80_s: time to carry 80 % of the robot's weight for good
                        (None if it never does; biped_analysis.strikes)

The weight-acceptance window of a strike (``weight_acceptance_s`` long) runs from the strike to
the moment the gait-phase node reports the leg out of weight acceptance, the other leg's
lift-off, unless that lift-off is a bounce of the supporting foot (back on the ground within
0.1 s while the striking foot carries < 80 % of the weight): then to the other foot's real
lift-off (``biped_analysis.strikes.wa_end_seen``); at most ``WINDOW_MAX_S`` (0.3 s).
Everything comes from the bag; the planned trajectory is rebuilt from the gait parameters
recorded in ``run.yaml``.

No number is made up for what the bag does not hold (docs/recording.md, "Analysing an
incomplete bag"): each metric needs the topics of :data:`METRIC_TOPICS`, and a bag may lack a
topic, have gaps
(a loop topic without its message every control period) or end before the run's planned
duration. Phases and strikes missing from the bag are recomputed from /foot_contacts by the
gait-phase node's own detector. Otherwise a metric that cannot be known is null, a strike whose
window overlaps a gap or the bag's end has ``complete: false`` and null window metrics, and a
line per problem is printed (``warnings`` in --json, ``complete: false``). Exit status: 0 for a
complete bag, 3 (analysed, but incomplete) otherwise, 1 for a bag that cannot be analysed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from biped_analysis.coverage import (
    Gap, RunSpan, find_gaps, first_overlap, merged, recorded_period, run_span,
)
from biped_analysis.figures import ground_height
from biped_analysis.recompute import detector_params_of_run, recompute_phases
# the metric definitions, shared with the pure loop's footing maps (one definition, two sources)
from biped_analysis.strikes import (  # noqa: F401 -- names of this module's interface
    FALL_HEIGHT_M, FALL_PITCH_RAD, IMPACT_WINDOW_S, LEGS, MIN_AIRBORNE_S, WINDOW_KEYS,
    WINDOW_MAX_S, accept_time, airborne_before, classify_strikes, fall_time_on, gap_text,
    strike_metrics, wa_end as _wa_end,
)
from biped_bag.bagio import BagError, BagInfo, open_bag, read_messages
from biped_common.cli import EXIT_BROKEN_PIPE, EXIT_INCOMPLETE, description, print_stdout
from biped_common import topics, yaml_load
from biped_common.conversions import (
    foot_contact_arrays, gait_phase_from_msg, heel_strikes_from_msg, MessageError, odom_planar,
    stamp_to_ns,
)

#: message type of each topic the offline tools read (as biped-walk records them)
TOPIC_TYPES = {
    topics.JOINT_STATES: 'sensor_msgs/msg/JointState',
    topics.FOOT_CONTACTS: 'sensor_msgs/msg/JointState',
    topics.GROUND_TRUTH_ODOM: 'nav_msgs/msg/Odometry',
    topics.GAIT_PHASE: 'diagnostic_msgs/msg/DiagnosticArray',
    topics.HEEL_STRIKE: 'diagnostic_msgs/msg/DiagnosticArray',
    topics.JOINT_COMMANDS: 'sensor_msgs/msg/JointState',
}
#: what reading a message of unexpected content raises (MessageError is a ValueError)
CONTENT_ERRORS = (KeyError, IndexError, ValueError, AttributeError, TypeError)


def check_topic_types(info: BagInfo, wanted: tuple[str, ...] | list[str]) -> None:
    """BagError naming the first topic of ``wanted`` whose type in the bag is not the one of
    :data:`TOPIC_TYPES` (its messages would fail field by field, far from the cause)."""
    for topic in wanted:
        have = info.topics.get(topic)
        want = TOPIC_TYPES.get(topic)
        if have is not None and want is not None and have.msgtype != want:
            raise BagError(f'{info.path}: {topic} holds {have.msgtype} messages, expected '
                           f'{want}')


def content_error(bag: Path, topic: str, err: BaseException) -> BagError:
    """The one-line BagError of a message on ``topic`` that could not be read."""
    text = ' '.join(str(err).split()) or type(err).__name__
    return BagError(f'{bag}: {topic}: unexpected message content ({text[:200]})')


def checked_strikes(msg: Any) -> list[tuple[str, float, float]]:
    """The ``(leg, t_strike_s, load_n)`` of a /heel_strike message, each a known leg with
    finite numbers (MessageError otherwise: a NaN time would pass every window test unseen and
    an unknown leg has no column in the contact arrays)."""
    events = heel_strikes_from_msg(msg)
    for leg, t_s, load in events:
        if leg not in LEGS:
            raise MessageError(f'status {leg!r} is not a leg (expected '
                               f"{', '.join(topics.LEG_STATUS_NAME.values())})")
        if not (math.isfinite(t_s) and math.isfinite(load)):
            raise MessageError(f'{leg} strike: t_strike_s = {t_s!r}, load_n = {load!r} '
                               'must be finite')
    return events


SERIES_TOPICS = (topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM, topics.GAIT_PHASE,
                 topics.HEEL_STRIKE, topics.JOINT_COMMANDS)
#: the topics each metric needs (besides /foot_contacts, without which nothing is analysed);
#: /gait_phase and /heel_strike can be recomputed from /foot_contacts
METRIC_TOPICS = {
    'steps': (topics.HEEL_STRIKE,),
    'fallen': (topics.GROUND_TRUTH_ODOM,),
    'fall_time_s': (topics.GROUND_TRUTH_ODOM,),
    'base_tracking_rms_m': (topics.GROUND_TRUTH_ODOM,),   # and the gait in run.yaml
    'torque_at_limit_fraction': (topics.JOINT_COMMANDS,),
    'strikes': (topics.HEEL_STRIKE, topics.GAIT_PHASE, topics.FOOT_CONTACTS),
}


def _load_series(bag: Path | BagInfo) -> dict[str, Any]:
    wanted = list(SERIES_TOPICS)
    contacts_ns, comp, force = [], [], []
    odom_t, pose = [], []
    phase_t, phase = [], []
    strikes: list[tuple[str, float, float]] = []
    command_t, command_peak = [], []
    for topic, _t_ns, msg in read_messages(bag, wanted):
        try:
            ns = stamp_to_ns(msg.header.stamp)
            stamp = ns * 1e-9
            if topic == topics.FOOT_CONTACTS:
                c, _rate, f = foot_contact_arrays(msg)
                contacts_ns.append(ns)
                comp.append(c)
                force.append(f)
            elif topic == topics.GROUND_TRUTH_ODOM:
                p, _v = odom_planar(msg)
                odom_t.append(stamp)
                pose.append(p)
            elif topic == topics.GAIT_PHASE:
                legs = gait_phase_from_msg(msg)
                phase_t.append(stamp)
                phase.append(tuple(str(legs.get(leg, {}).get('phase', '')) for leg in LEGS))
            elif topic == topics.HEEL_STRIKE:
                strikes.extend(checked_strikes(msg))
            elif topic == topics.JOINT_COMMANDS:
                effort = np.asarray(msg.effort, dtype=float)
                command_t.append(stamp)
                command_peak.append(float(np.abs(effort).max()) if effort.size else 0.0)
        except CONTENT_ERRORS as err:
            raise content_error(bag, topic, err) from None
    if not contacts_ns:
        raise BagError(f'{bag}: no {topics.FOOT_CONTACTS} messages to analyse')
    contacts_ns_a = np.array(contacts_ns, dtype=np.int64)
    return {'contacts_ns': contacts_ns_a, 'contacts_t': contacts_ns_a * 1e-9,
            'compression': np.array(comp),
            'force': np.array(force), 'odom_t': np.array(odom_t),
            'pose': np.array(pose).reshape(-1, 3), 'phase_t': np.array(phase_t),
            'phase': phase, 'strikes': strikes, 'command_t': np.array(command_t),
            'command_peak': np.array(command_peak)}


def _names(names: Any) -> str:
    return ', '.join(names)


def recomputed_line(recomputed: Any) -> str:
    """The warning that the topics ``recomputed`` (``/gait_phase``, ``/heel_strike``) were
    missing and their phases or strikes were recomputed from ``/foot_contacts``."""
    kinds = ((topics.GAIT_PHASE, 'phases'), (topics.HEEL_STRIKE, 'strikes'))
    what = ' and '.join(w for t, w in kinds if t in recomputed)
    return (f'no {_names(recomputed)} in the bag: {what} recomputed from '
            f"{topics.FOOT_CONTACTS} (the gait-phase detector, the run's parameters)")


def gap_lines(gaps: list[Gap], span: RunSpan) -> list[str]:
    """One line per time range without messages (the topics sharing it named together)."""
    lines = []
    for a, b, kind, names in merged(gaps):
        if kind == 'end':
            planned = (f'the run was planned to last {span.end_s:.3f} s' if span.planned
                       else f'other topics go on to {span.end_s:.3f} s')
            lines.append(f'the bag has no messages on {_names(names)} after t = {a:.3f} s '
                         f'({planned}): cut off')
        elif kind == 'start':
            lines.append(f'the bag has no messages on {_names(names)} before t = {b:.3f} s')
        else:
            lines.append(f'the bag has no messages on {_names(names)} for t = {a:.3f}..'
                         f'{b:.3f} s (a gap of {b - a:.3f} s)')
    return lines


def fill_phases(series: dict[str, Any], info: dict[str, Any], bag: Path,
                have: set[str]) -> list[str]:
    """Phases and strikes the bag lacks, recomputed from /foot_contacts by the detector the
    gait-phase node runs (its parameters from ``run.yaml``); returns the topics recomputed."""
    missing = [t for t in (topics.GAIT_PHASE, topics.HEEL_STRIKE) if t not in have]
    if not missing:
        return []
    params = detector_params_of_run(info, bag / 'run.yaml')
    phase_t, phase, strikes = recompute_phases(series['contacts_ns'], series['force'], params)
    if topics.GAIT_PHASE in missing:
        series['phase_t'], series['phase'] = phase_t, phase
    if topics.HEEL_STRIKE in missing:
        series['strikes'] = strikes
        if not strikes and topics.GAIT_PHASE not in missing:
            # no strike, no message: a bag may list only the topics that have messages
            missing.remove(topics.HEEL_STRIKE)
    return missing


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + '...'


def _mapping(path: Path, value: Any, where: str) -> dict[str, Any]:
    """``value`` if it is a mapping, {} if absent (null); BagError naming ``where`` else."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise BagError(f'{path}: {where} is {_show(value)}, not a mapping')
    return value


def _number(value: Any) -> bool:
    # YAML gives ints for "1", bools for "true"; a bool is no number here
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def run_params(info: dict[str, Any], node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in a run.yaml checked by :func:`load_run_info`."""
    block = (info.get('parameters') or {}).get(node) or {}
    return block.get('ros__parameters') or {}


def ground_steps_of_run(info: dict[str, Any]) -> tuple[tuple[float, float], ...]:
    """Ground steps ``((x_start, height), ...)`` [m] the simulator of the run used.

    They are the simulator's own parameters in ``run.yaml`` (what it simulated); without them
    the ground is flat.
    """
    sim = run_params(info, 'biped_sim')
    xs, zs = sim.get('ground_step_x'), sim.get('ground_step_height')
    if xs and zs and len(xs) == len(zs):
        return tuple((float(x), float(z)) for x, z in zip(xs, zs))
    return ()


def fall_time(t: np.ndarray, pose: np.ndarray, info: dict[str, Any]) -> float | None:
    """First time [s] the robot is down: hip axis below ``FALL_HEIGHT_M`` above the run's
    ground (:func:`ground_steps_of_run`) or ``|pitch| > FALL_PITCH_RAD``; None if never.

    ``t`` (n,) [s], ``pose`` (n, 3) base x, z, pitch [m, m, rad]; biped-plot uses it too.
    """
    return fall_time_on(t, pose, ground_steps_of_run(info))


def _check_gait(path: Path, gait: dict[str, Any], where: str) -> None:
    from biped_impedance_controller.gait import GaitParams
    defaults = {f.name: f.default for f in dataclasses.fields(GaitParams)}
    for key, value in gait.items():
        if key not in defaults:
            raise BagError(f'{path}: {where}.{key}: unknown gait parameter')
        want = type(defaults[key])
        if want is str:
            ok, kind = isinstance(value, str), 'a string'
        elif want is int:
            ok, kind = _number(value) and isinstance(value, int), 'an integer'
        else:
            ok, kind = _number(value), 'a number'
        if not ok:   # GaitParams compares without checking types: TypeError deep inside
            raise BagError(f'{path}: {where}.{key} = {_show(value)} is not {kind}')
    try:
        GaitParams(**gait)
    except ValueError as err:   # a value out of range: GaitParams names it
        raise BagError(f'{path}: {where}: {err}') from None


def load_run_info(bag: Path) -> dict[str, Any]:
    """The ``run.yaml`` biped-walk wrote beside the bag ({} if there is none), checked.

    Everything the offline tools read from it is checked here, so a damaged file is one line
    naming the file and the bad key, not a traceback deep inside the analysis: the top level
    is a mapping, ``scenario``/``controller`` are strings, the parameter blocks are mappings,
    the controller's ``gait`` makes a valid GaitParams, the simulator's ``ground_step_x`` /
    ``ground_step_height`` are lists of finite numbers. Other keys are left alone.

    Raises
    ------
    BagError
        Unreadable, not UTF-8, not YAML, or a bad value (named).
    """
    path = bag / 'run.yaml'
    if not path.is_file():
        return {}
    try:
        info = yaml_load.safe_load(path.read_bytes().decode('utf-8'))
    except OSError as err:
        raise BagError(f'{path}: cannot read it: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise BagError(f'{path}: not UTF-8 text (bad byte at offset {err.start})') from None
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f'line {mark.line + 1}: ' if mark is not None else ''
        problem = getattr(err, 'problem', None) or 'not YAML'
        raise BagError(f'{path}: not valid YAML ({where}{problem})') from None
    info = _mapping(path, info, 'the top level')
    for key in ('scenario', 'controller'):
        if info.get(key) is not None and not isinstance(info[key], str):
            raise BagError(f'{path}: {key} = {_show(info[key])} is not a name')
    parameters = _mapping(path, info.get('parameters'), 'parameters')
    for node in ('biped_impedance_controller', 'biped_sim'):
        block = _mapping(path, parameters.get(node), f'parameters.{node}')
        _mapping(path, block.get('ros__parameters'), f'parameters.{node}.ros__parameters')
    where = 'parameters.biped_impedance_controller.ros__parameters'
    gait = _mapping(path, run_params(info, 'biped_impedance_controller').get('gait'),
                    f'{where}.gait')
    _check_gait(path, gait, f'{where}.gait')
    sim = run_params(info, 'biped_sim')
    for key in ('ground_step_x', 'ground_step_height'):
        values = sim.get(key)
        if values is None:
            continue
        name = f'parameters.biped_sim.ros__parameters.{key}'
        if not isinstance(values, list):
            raise BagError(f'{path}: {name} = {_show(values)} is not a list')
        for v in values:
            if not (_number(v) and math.isfinite(v)):
                raise BagError(f'{path}: {name} holds {_show(v)}, not a finite number')
    _mapping(path, sim.get('pad'), 'parameters.biped_sim.ros__parameters.pad')
    return info


def _tracking_rms(series: dict[str, Any], info: dict[str, Any],
                  until: float | None) -> float | None:
    """RMS hip distance from the planned hip trajectory (x from the plan, z the hip height),
    up to the fall if there is one."""
    gait_values = run_params(info, 'biped_impedance_controller').get('gait')
    if not len(series['odom_t']) or not gait_values:   # no plan to compare with
        return None
    from biped_impedance_controller.gait import GaitParams, gait_plan
    from biped_model.dynamics import BipedModel
    gait = GaitParams(**gait_values)  # checked on loading
    plan = gait_plan(gait, BipedModel())
    keep = series['odom_t'] <= (until if until is not None else np.inf)
    t = series['odom_t'][keep]
    if not len(t):
        return None
    x_ref = np.interp(t, plan.times, plan.base_x)
    pose = series['pose'][keep]
    z_ref = gait.hip_height_m + ground_height(ground_steps_of_run(info), pose[:, 0])
    err = np.hypot(pose[:, 0] - x_ref, pose[:, 1] - z_ref)
    return round(float(np.sqrt(np.mean(err ** 2))), 5)


def _torque_at_limit(series: dict[str, Any], info: dict[str, Any],
                     until: float | None) -> float | None:
    """Share of the commands (up to the fall) with a joint at the controller's torque limit."""
    t, peak = series['command_t'], series['command_peak']
    if until is not None:
        peak = peak[t <= until]
    if not len(peak):
        return None
    limit = run_params(info, 'biped_impedance_controller').get('torque_limit')
    if not (_number(limit) and math.isfinite(limit) and limit > 0):
        from biped_impedance_controller.controller import ControllerParams
        limit = ControllerParams.torque_limit   # the default: a run.yaml without one
    return round(float(np.mean(peak >= 0.999 * limit)), 4)


#: a recomputed strike within this of a recorded one of the same leg is that one [s]
SAME_STRIKE_S = 0.01


def strikes_lost_in_gaps(series: dict[str, Any], info: dict[str, Any], bag: Path) -> list[str]:
    """Strikes whose /heel_strike message a gap swallowed (it is logged when the strike is
    confirmed, ``min_hold_s`` after it): the detector over /foot_contacts finds them. One whose
    time and the 0.1 s before it are recorded in /foot_contacts is added to
    ``series['strikes']`` (its time is then the node's); one dated just after a contacts gap
    may be later than the true strike and is only reported (steps may then be short).
    Returns the warning lines."""
    every = merged([g for gs in series['gaps'].values() for g in gs])
    if not every:
        return []
    params = detector_params_of_run(info, bag / 'run.yaml')
    _t, _p, found = recompute_phases(series['contacts_ns'], series['force'], params)
    contact_gaps = series['gaps'].get(topics.FOOT_CONTACTS, [])
    lines = []
    for leg, t, load in found:
        if any(rl == leg and abs(rt - t) < SAME_STRIKE_S for rl, rt, _l in series['strikes']):
            continue
        span = next(((a, b) for a, b, _k, _n in every if a < t + SAME_STRIKE_S and b > t), None)
        if span is None:   # not explained by a gap: the recorded detector's word stands
            continue
        where = f'the gap at t = {span[0]:.3f}..{span[1]:.3f} s'
        if first_overlap(contact_gaps, t - MIN_AIRBORNE_S - 0.01, t) is None:
            series['strikes'] = sorted([*series['strikes'], (leg, t, load)],
                                       key=lambda e: e[1])
            lines.append(f'the /heel_strike message of a {leg} strike at t = {t:.3f} s was lost '
                         f'in {where}: recomputed from {topics.FOOT_CONTACTS}')
        else:
            lines.append(f'a {leg} strike near t = {t:.3f} s may have been lost in {where}: '
                         'not counted in steps')
    return lines


def strike_warning(number: int, e: dict[str, Any]) -> str | None:
    """The warning line of strike ``number`` (1-based) whose values :func:`strike_metrics`
    gave as ``e``, None if no data of it are missing (a run that ended during the weight
    acceptance lacks only the end of it, which no bag could hold)."""
    reasons = [r for r in (e['incomplete'] or '').split('; ')
               if r and not r.startswith('the run ended')]
    if not reasons:
        return None
    missing = [k for k in (*WINDOW_KEYS, 'impact_peak_force_n', 'airborne_s', 'accept_80_s')
               if e.get(k, 0) is None]
    return (f"strike {number} ({e['leg']}, t = {e['t']:.3f} s) incomplete: "
            f"{reasons[0]}; {', '.join(missing)} null")


def _coverage(series: dict[str, Any], info: dict[str, Any], have: set[str],
              recomputed: list[str]) -> None:
    """Put the run's span and each loop topic's gaps into ``series`` (``span``, ``gaps``)."""
    stamps = {topics.FOOT_CONTACTS: series['contacts_t']}
    for topic, key in ((topics.GAIT_PHASE, 'phase_t'), (topics.GROUND_TRUTH_ODOM, 'odom_t'),
                       (topics.JOINT_COMMANDS, 'command_t')):
        if topic in have:
            stamps[topic] = series[key]
    span = run_span(info, stamps)
    series['span'] = span
    series['gaps'] = find_gaps(stamps, span, recorded_period(info))
    # recomputed phases have the gaps of the contacts they come from
    series['phase_topic'] = (topics.FOOT_CONTACTS if topics.GAIT_PHASE in recomputed
                             else topics.GAIT_PHASE)


def _before(gaps: list[Gap], until: float | None) -> list[Gap]:
    return [g for g in gaps if until is None or g.after_s < until]


def _lacks(topic: str, gaps: list[Gap]) -> str:
    """What ``gaps`` of ``topic`` are, in words: cut off, or gaps."""
    if all(g.kind == 'end' for g in gaps):
        return f'{topic} ends at t = {gaps[0].after_s:.3f} s'
    return f'{topic} has gaps'


def analyze_bag(bag_dir: Path | str) -> dict[str, Any]:
    """Metrics of the run recorded in ``bag_dir`` (see the module docstring).

    ``complete`` is False and ``warnings`` holds one line per problem when the bag lacks a
    topic a metric needs, has gaps or is cut off (values that cannot be known are None).

    Raises
    ------
    BagError
        Missing, empty, truncated or corrupt bag, one without the contact topic, a topic of
        the wrong type or a message that cannot be read (named), or a bad ``run.yaml``.
    """
    info_bag = open_bag(bag_dir)
    bag = Path(info_bag.path) if hasattr(info_bag, 'path') else Path(bag_dir)
    check_topic_types(info_bag, SERIES_TOPICS)
    info = load_run_info(bag)   # before the long read: a bad run.yaml fails at once
    series = _load_series(info_bag)
    have = {t for t, ti in info_bag.topics.items() if ti.count > 0 or t == topics.HEEL_STRIKE}
    warnings: list[str] = []
    recomputed = fill_phases(series, info, bag, have)
    if recomputed:
        warnings.append(recomputed_line(recomputed))
    _coverage(series, info, have, recomputed)
    gaps, span = series['gaps'], series['span']
    warnings += gap_lines([g for gs in gaps.values() for g in gs], span)
    if topics.HEEL_STRIKE not in recomputed:
        warnings += strikes_lost_in_gaps(series, info, bag)

    odom_gaps = gaps.get(topics.GROUND_TRUTH_ODOM, [])
    fallen: bool | None
    fall_t: float | None = None
    fall_time_s: float | None = None
    if topics.GROUND_TRUTH_ODOM not in have:
        fallen = None
        warnings.append(f'no {topics.GROUND_TRUTH_ODOM} in the bag: fallen, fall_time_s and '
                        'base_tracking_rms_m unknown (null)')
    else:
        fall_t = fall_time(series['odom_t'], series['pose'], info)
        fallen = fall_t is not None
        if fall_t is not None:
            hidden = next((g for g in odom_gaps if g.before_s == fall_t), None)
            if hidden is None:
                fall_time_s = round(fall_t, 3)
            else:
                warnings.append(f'the robot fell during {gap_text(hidden)}: fall_time_s '
                                'unknown (null)')
        else:
            cut = next((g for g in odom_gaps if g.kind == 'end'), None)
            if cut is not None:
                fallen = None
                warnings.append(f'fallen unknown (null): upright up to t = {cut.after_s:.3f} s,'
                                f' where {topics.GROUND_TRUTH_ODOM} ends')
    strikes, recontacts = classify_strikes(series, fall_t)
    warnings += [w for w in (strike_warning(i, e) for i, e in enumerate(strikes, 1)) if w]

    rms = _tracking_rms(series, info, fall_t)
    if topics.GROUND_TRUTH_ODOM in have:
        if _before(odom_gaps, fall_t):
            rms = None
            warnings.append('base_tracking_rms_m unknown (null): '
                            + _lacks(topics.GROUND_TRUTH_ODOM, _before(odom_gaps, fall_t)))
        elif rms is None:
            warnings.append('base_tracking_rms_m unknown (null): no gait parameters in '
                            'run.yaml (the planned trajectory)')
    clipped = _torque_at_limit(series, info, fall_t)
    if topics.JOINT_COMMANDS not in have:
        warnings.append(f'no {topics.JOINT_COMMANDS} in the bag: torque_at_limit_fraction '
                        'unknown (null)')
    elif _before(gaps.get(topics.JOINT_COMMANDS, []), fall_t):
        clipped = None
        warnings.append('torque_at_limit_fraction unknown (null): ' + _lacks(
            topics.JOINT_COMMANDS, _before(gaps[topics.JOINT_COMMANDS], fall_t)))
    metrics: dict[str, Any] = {
        'bag': str(bag),
        'scenario': info.get('scenario'),
        'controller': info.get('controller'),
        'duration_s': round(float(series['contacts_t'][-1] - series['contacts_t'][0]), 3),
        'steps': len(strikes),
        'fallen': fallen,
        'fall_time_s': fall_time_s,
        'base_tracking_rms_m': rms,
        'torque_at_limit_fraction': clipped,
        'strikes': strikes,
        'recontacts': recontacts,
        'complete': not warnings,
        'warnings': warnings,
        'recomputed': recomputed,
        'gaps': [{'topics': list(names), 'from_s': round(a, 4), 'to_s': round(b, 4),
                  'kind': kind}
                 for a, b, kind, names in merged([g for gs in gaps.values() for g in gs])],
    }
    return metrics


def _num(value: float | None, fmt: str, width: int, scale: float = 1.0) -> str:
    return 'n/a'.rjust(width) if value is None else format(scale * value, f'{width}{fmt}')


def format_table(m: dict[str, Any]) -> str:
    """The metrics as a readable text table (the warnings are printed apart, on stderr)."""
    rms = m['base_tracking_rms_m']
    if m['fallen'] is None:
        fallen = 'unknown'
    elif m['fallen']:
        fallen = ('yes at t = %.2f s' % m['fall_time_s'] if m['fall_time_s'] is not None
                  else 'yes (time unknown)')
    else:
        fallen = 'no'
    lines = [
        f"run        {m.get('scenario') or '?'} / {m.get('controller') or '?'}   "
        f"({m['duration_s']:.2f} s simulated)",
        f"steps      {m['steps']}",
        f"fallen     {fallen}",
        f"tracking   {'n/a' if rms is None else '%.4f m RMS' % rms}",
    ]
    clipped = m.get('torque_at_limit_fraction')
    if clipped is not None:
        lines.append(f'clipped    {100 * clipped:.1f} % of the commands at the torque limit'
                     + (' (before the fall)' if m['fallen'] else ''))
    lines += [
        '',
        '  #  leg    t [s]  liftoffs  impact peak [N]  peak force [N]  max compression [mm]',
    ]
    for i, s in enumerate(m['strikes'], 1):
        mark = '' if s.get('complete', True) else '  incomplete'
        lifts = 'n/a'.rjust(8) if s['liftoffs'] is None else f"{s['liftoffs']:8d}"
        lines.append(f"{i:3d}  {s['leg']:<5s} {s['t']:7.3f}  {lifts}  "
                     f"{_num(s['impact_peak_force_n'], '.1f', 15)}  "
                     f"{_num(s['peak_force_n'], '.1f', 14)}  "
                     f"{_num(s['max_compression_m'], '.2f', 20, 1000.0)}{mark}")
    whole = [s for s in m['strikes'] if s.get('complete', True)]
    if whole:
        bounced = sum(1 for s in whole if s['liftoffs'] > 0)
        lines.append(f'strikes with a bounce: {bounced} of {len(whole)}'
                     + (' complete' if len(whole) < len(m['strikes']) else ''))
    for i, s in enumerate(m['strikes'], 1):
        if not s.get('complete', True) and all(s[k] is not None for k in WINDOW_KEYS[:3]):
            lines.append(f"strike {i} incomplete: {s['incomplete']}")
    if m.get('recontacts'):
        lines.append(f"re-contacts (< {MIN_AIRBORNE_S:.1f} s in the air, not steps): "
                     + ', '.join(f"{r['leg']} {r['t']:.3f} s" for r in m['recontacts']))
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-analyze``."""
    p = argparse.ArgumentParser(
        prog='biped-analyze', description=description(__doc__),
        epilog=f'Exit status: 0 a complete bag, {EXIT_INCOMPLETE} analysed but incomplete (a '
               'topic missing, gaps, a cut-off end: one warning line each on stderr; --json: '
               '"complete": false, "warnings"), 1 the bag cannot be analysed, 2 bad arguments.')
    p.add_argument('run', type=Path, help='bag directory of the run')
    p.add_argument('--json', action='store_true', help='print the metrics as JSON')
    args = p.parse_args(argv)
    try:
        metrics = analyze_bag(args.run)
    except BagError as exc:
        print(f'biped-analyze: error: {exc}', file=sys.stderr)
        return 1
    for line in metrics['warnings']:
        print(f'biped-analyze: warning: {line}', file=sys.stderr)
    text = json.dumps(metrics, indent=2) if args.json else format_table(metrics)
    if not print_stdout(text):
        return EXIT_BROKEN_PIPE
    return 0 if metrics['complete'] else EXIT_INCOMPLETE


if __name__ == '__main__':
    raise SystemExit(main())
