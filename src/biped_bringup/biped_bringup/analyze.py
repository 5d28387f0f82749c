"""biped-analyze: walking metrics from a recorded run (an MCAP bag of biped-walk/biped-record).

Metrics (SI units)::

    steps               heel strikes before the robot fell (or in the whole run); a strike
                        ends a swing of at least 0.1 s, shorter airborne spells are listed as
                        recontacts (a foot tapping down after lift-off or bouncing on)
    fallen              hip below fall_height_m (0.35 m) above the ground or |pitch| > 0.7 rad
    base_tracking_rms_m RMS distance of the hip from the planned hip trajectory
    strikes[]           per heel strike: leg, t, liftoffs (contact losses during its weight
                        acceptance, from the raw pad compression: every bounce counts),
                        peak_force_n (vertical pad load) and max_compression_m in that window,
                        impact_peak_force_n: the peak load in the first 30 ms (the impact)

The weight-acceptance window of a strike runs from the strike to the moment the gait-phase node
reports the leg out of weight acceptance (bounded by ``window_max_s``). Everything comes from the
bag; the planned trajectory is rebuilt from the scenario recorded in ``run.yaml``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from biped_bringup.bagio import BagError, open_bag, read_messages
from biped_common import topics
from biped_common.conversions import (
    foot_contact_arrays, gait_phase_from_msg, heel_strikes_from_msg, odom_planar, stamp_to_ns,
)

FALL_HEIGHT_M = 0.35
FALL_PITCH_RAD = 0.7
WINDOW_MAX_S = 0.3
IMPACT_WINDOW_S = 0.03   #: the impact: the first 30 ms after the strike, before the weight comes
#: a heel strike ends a swing: a contact after a shorter time in the air is a re-contact (a
#: foot tapping down right after lift-off, or bouncing on after its weight acceptance)
MIN_AIRBORNE_S = 0.1
LEGS = ('left', 'right')


def _load_series(bag: Path) -> dict[str, Any]:
    wanted = [topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM, topics.GAIT_PHASE,
              topics.HEEL_STRIKE]
    contacts_t, comp, force = [], [], []
    odom_t, pose = [], []
    phase_t, phase = [], []
    strikes: list[tuple[str, float, float]] = []
    for topic, _t_ns, msg in read_messages(bag, wanted):
        stamp = stamp_to_ns(msg.header.stamp) * 1e-9
        if topic == topics.FOOT_CONTACTS:
            c, _rate, f = foot_contact_arrays(msg)
            contacts_t.append(stamp)
            comp.append(c)
            force.append(f)
        elif topic == topics.GROUND_TRUTH_ODOM:
            p, _v = odom_planar(msg)
            odom_t.append(stamp)
            pose.append(p)
        elif topic == topics.GAIT_PHASE:
            legs = gait_phase_from_msg(msg)
            phase_t.append(stamp)
            phase.append(tuple(legs.get(leg, {}).get('phase', '') for leg in LEGS))
        elif topic == topics.HEEL_STRIKE:
            strikes.extend(heel_strikes_from_msg(msg))
    if not contacts_t:
        raise BagError(f'{bag}: no {topics.FOOT_CONTACTS} messages to analyse')
    return {'contacts_t': np.array(contacts_t), 'compression': np.array(comp),
            'force': np.array(force), 'odom_t': np.array(odom_t),
            'pose': np.array(pose).reshape(-1, 3), 'phase_t': np.array(phase_t),
            'phase': phase, 'strikes': strikes}


def _run_info(bag: Path) -> dict[str, Any]:
    path = bag / 'run.yaml'
    if not path.is_file():
        return {}
    try:
        return yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError:
        return {}


def _wa_end(series: dict[str, Any], leg: str, t_strike: float) -> float:
    """End of the weight acceptance that starts at ``t_strike`` (phase leaves it)."""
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


def strike_metrics(series: dict[str, Any], leg: str, t_strike: float) -> dict[str, Any]:
    """Liftoffs, peak load and compression of one strike's weight acceptance."""
    k = LEGS.index(leg)
    t = series['contacts_t']
    t_end = _wa_end(series, leg, t_strike)
    w = (t >= t_strike) & (t < t_end)
    comp = series['compression'][w][:, 2 * k:2 * k + 2]
    load = series['force'][w][:, 2 * k] + series['force'][w][:, 2 * k + 1]
    impact = load[t[w] < t_strike + IMPACT_WINDOW_S]
    in_contact = comp.max(axis=1) > 0.0 if len(comp) else np.zeros(0, bool)
    liftoffs = int(np.sum(in_contact[:-1] & ~in_contact[1:])) if len(in_contact) > 1 else 0
    return {'leg': leg, 't': round(float(t_strike), 4), 'liftoffs': liftoffs,
            'peak_force_n': round(float(load.max()) if len(load) else 0.0, 2),
            'impact_peak_force_n': round(float(impact.max()) if len(impact) else 0.0, 2),
            'max_compression_m': round(float(comp.max()) if comp.size else 0.0, 5),
            'weight_acceptance_s': round(float(t_end - t_strike), 4),
            'airborne_s': round(min(airborne_before(series, leg, t_strike), 1e6), 4)}


def _tracking_rms(series: dict[str, Any], info: dict[str, Any],
                  until: float | None) -> float | None:
    """RMS hip distance from the planned hip trajectory (x from the plan, z the hip height),
    up to the fall if there is one."""
    if not len(series['odom_t']) or not info.get('scenario'):
        return None
    from biped_bringup.scenarios import get_scenario
    from biped_impedance_controller.gait import GaitParams, GaitPlan
    from biped_model.dynamics import BipedModel
    try:
        scenario = get_scenario(info['scenario'])
    except ValueError:
        return None
    gait_values = (info.get('parameters', {}).get('biped_impedance_controller', {})
                   .get('ros__parameters', {}).get('gait'))
    gait = GaitParams(**gait_values) if gait_values else scenario.gait
    plan = GaitPlan(gait, BipedModel())
    keep = series['odom_t'] <= (until if until is not None else np.inf)
    t = series['odom_t'][keep]
    if not len(t):
        return None
    x_ref = np.interp(t, plan.times, plan.base_x)
    pose = series['pose'][keep]
    ground = np.array([scenario.ground.height(float(x)) for x in pose[:, 0]])
    z_ref = gait.hip_height_m + ground
    err = np.hypot(pose[:, 0] - x_ref, pose[:, 1] - z_ref)
    return round(float(np.sqrt(np.mean(err ** 2))), 5)


def analyze_bag(bag_dir: Path | str) -> dict[str, Any]:
    """Metrics of the run recorded in ``bag_dir`` (see the module docstring).

    Raises
    ------
    BagError
        Missing, empty, truncated or corrupt bag, or one without the contact topic.
    """
    info_bag = open_bag(bag_dir)
    bag = Path(info_bag.path) if hasattr(info_bag, 'path') else Path(bag_dir)
    series = _load_series(bag)
    info = _run_info(bag)
    pose = series['pose']
    fall_t = None
    if len(pose):
        fallen_mask = (pose[:, 1] < FALL_HEIGHT_M) | (np.abs(pose[:, 2]) > FALL_PITCH_RAD)
        if fallen_mask.any():
            fall_t = float(series['odom_t'][int(np.argmax(fallen_mask))])
    events = [strike_metrics(series, leg, t) for leg, t, _load in series['strikes']
              if fall_t is None or t < fall_t]
    strikes = [e for e in events if e['airborne_s'] >= MIN_AIRBORNE_S]
    recontacts = [e for e in events if e['airborne_s'] < MIN_AIRBORNE_S]
    metrics: dict[str, Any] = {
        'bag': str(bag),
        'scenario': info.get('scenario'),
        'controller': info.get('controller'),
        'duration_s': round(float(series['contacts_t'][-1] - series['contacts_t'][0]), 3),
        'steps': len(strikes),
        'fallen': fall_t is not None,
        'fall_time_s': None if fall_t is None else round(fall_t, 3),
        'base_tracking_rms_m': _tracking_rms(series, info, fall_t),
        'strikes': strikes,
        'recontacts': recontacts,
    }
    return metrics


def format_table(m: dict[str, Any]) -> str:
    """The metrics as a readable text table."""
    rms = m['base_tracking_rms_m']
    lines = [
        f"run        {m.get('scenario') or '?'} / {m.get('controller') or '?'}   "
        f"({m['duration_s']:.2f} s simulated)",
        f"steps      {m['steps']}",
        f"fallen     {'yes at t = %.2f s' % m['fall_time_s'] if m['fallen'] else 'no'}",
        f"tracking   {'n/a' if rms is None else '%.4f m RMS' % rms}",
        '',
        '  #  leg    t [s]  liftoffs  impact peak [N]  peak force [N]  max compression [mm]',
    ]
    for i, s in enumerate(m['strikes'], 1):
        lines.append(f"{i:3d}  {s['leg']:<5s} {s['t']:7.3f}  {s['liftoffs']:8d}  "
                     f"{s['impact_peak_force_n']:15.1f}  {s['peak_force_n']:14.1f}  "
                     f"{1000 * s['max_compression_m']:20.2f}")
    if m['strikes']:
        bounced = sum(1 for s in m['strikes'] if s['liftoffs'] > 0)
        lines.append(f'strikes with a bounce: {bounced} of {len(m["strikes"])}')
    if m.get('recontacts'):
        lines.append(f"re-contacts (< {MIN_AIRBORNE_S:.1f} s in the air, not steps): "
                     + ', '.join(f"{r['leg']} {r['t']:.3f} s" for r in m['recontacts']))
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-analyze``."""
    p = argparse.ArgumentParser(prog='biped-analyze', description=__doc__.split('\n')[0])
    p.add_argument('run', type=Path, help='bag directory of the run')
    p.add_argument('--json', action='store_true', help='print the metrics as JSON')
    args = p.parse_args(argv)
    try:
        metrics = analyze_bag(args.run)
    except BagError as exc:
        print(f'biped-analyze: error: {exc}', file=sys.stderr)
        return 1
    print(json.dumps(metrics, indent=2) if args.json else format_table(metrics))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
