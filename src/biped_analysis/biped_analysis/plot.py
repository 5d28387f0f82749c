"""biped-plot: the paper's figures (Section 4, Figs. 3-6) from a recorded run (MCAP bag).

Usage::

    biped-plot BAG [--out DIR] [--strike N] [--animate]
    biped-plot --compare BAG_A BAG_B [--out DIR] [--strike N]

Writes PNGs into ``DIR`` (default ``BAG/figures``):

    fig3_foot_heights.png        vertical motion of both feet over the walk (Fig. 3)
    fig4_impact.png              close view of strike N (default 2) in weight acceptance (Fig. 4);
                                 named fig5_impact_computed_torque.png for a computed-torque run
    fig6_uneven_walk.png         the walk over the ground profile (uneven scenario only)
    pad_forces_strikes.png       heel/toe vertical pad forces around every strike
    walk.gif                     (--animate) stick figure, ground, pad forces as arrows
    markers/                     (--markers) a rosbag2 MCAP bag with /robot_markers and
                                 /foot_heights computed offline, to open beside the run's
                                 .mcap in Foxglove (same topics as biped_markers_node)
    compare_<A>_vs_<B>.png       (--compare) the same strike of two runs, and peak forces
                                 (or the file --out names, if it ends in .png)

The feet come from the kinematics of the recorded ``/joint_states`` and ``/ground_truth/odom``
(paired by stamp), forces from ``/foot_contacts``, phases from ``/gait_phase``, strikes from
``/heel_strike``, scenario and ground from the ``run.yaml`` that biped-walk writes beside the bag.
A missing or corrupt bag, one without the needed topics, a message or a ``run.yaml`` that cannot
be read gives one line on stderr and exit 1; a bad option value one line and exit 2, before
anything is written.

An incomplete bag is drawn by biped-analyze's rules: missing phases and strikes are recomputed
from ``/foot_contacts``, time ranges without data are shaded (grey, hatched) on the time axes,
a strike whose window overlaps them or the end of the bag is marked incomplete (no peak in its
title, left out of the peak bars of ``--compare``), a warning line per problem; exit 3.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from biped_analysis.analyze import (CONTENT_ERRORS, check_topic_types, checked_strikes,
                                    content_error, fall_time, gap_lines, ground_steps_of_run,
                                    load_run_info, recomputed_line, run_params, strike_metrics,
                                    strike_warning, strikes_lost_in_gaps)
from biped_analysis.coverage import find_gaps, merged, recorded_period, run_span
from biped_analysis.recompute import detector_params_of_run, recompute_phases
from biped_bag.bagio import BagError, open_bag, read_messages
from biped_common.cli import EXIT_INCOMPLETE, description, finite_float
from biped_analysis.figures import (PHASES, RunSeries, Strike, figure_compare,
                                    figure_foot_heights, figure_impact, figure_strike_forces,
                                    figure_uneven_walk, phase_code, save_figure)
from biped_common import topics
from biped_common.conversions import (foot_contact_arrays, gait_phase_from_msg,
                                      joint_state_arrays, odom_planar, stamp_to_ns)

#: topics without which no figure can be drawn
REQUIRED_TOPICS = (topics.JOINT_STATES, topics.GROUND_TRUTH_ODOM, topics.FOOT_CONTACTS)
#: phases and strikes (recomputed from /foot_contacts, with a warning, if the bag lacks them)
OPTIONAL_TOPICS = (topics.GAIT_PHASE, topics.HEEL_STRIKE)
DEFAULT_PAD_THICKNESS_M = 0.01
CT_CONTROLLER = 'computed_torque'
#: --fps and --speed of the GIF: GIF frame delays are whole centiseconds (100 fps at most), and
#: beyond these ranges the frame times of a run are either one frame or billions of them
FPS_RANGE = (0.1, 100.0)
SPEED_RANGE = (0.01, 100.0)


def _pad_thickness(info: dict[str, Any]) -> float:
    sim = run_params(info, 'biped_sim')
    pad = sim.get('pad') or {}
    gait = run_params(info, 'biped_impedance_controller').get('gait') or {}
    for value in (pad.get('t_pad'), gait.get('pad_thickness_m')):
        if isinstance(value, (int, float)) and value > 0:
            return float(value)
    return DEFAULT_PAD_THICKNESS_M


def _sorted_unique(stamps: dict[int, Any]) -> tuple[np.ndarray, list[Any]]:
    keys = sorted(stamps)
    return np.array(keys, dtype=np.int64), [stamps[k] for k in keys]


def load_run(bag_dir: Path | str, warn: Callable[[str], None] | None = None) -> RunSeries:
    """Read one run from its bag into a :class:`RunSeries`.

    Messages are keyed by their header stamp, so a state the simulator re-published at start-up
    counts once; joint states and odometry are paired on equal stamps.

    Raises
    ------
    BagError
        Missing, empty, truncated or corrupt bag, one lacking a topic of
        :data:`REQUIRED_TOPICS` (or any message on it), a topic of the wrong type, a message
        that cannot be read, or a bad ``run.yaml`` (each named).
    """
    from biped_model.dynamics import BipedModel
    from biped_model.params import JOINT_NAMES

    info_bag = open_bag(bag_dir)
    bag = info_bag.path
    missing = [t for t in REQUIRED_TOPICS if t not in info_bag.topics]
    if missing:
        raise BagError(f'{bag}: the bag lacks {", ".join(missing)} (needed for the figures)')
    check_topic_types(info_bag, REQUIRED_TOPICS + OPTIONAL_TOPICS)
    info = load_run_info(bag)   # before the long read: a bad run.yaml fails at once
    have = {t for t, ti in info_bag.topics.items() if ti.count > 0 or t == topics.HEEL_STRIKE}
    joints: dict[int, np.ndarray] = {}
    odom: dict[int, np.ndarray] = {}
    contacts: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    phases: dict[int, tuple[int, int]] = {}
    strikes: dict[tuple[str, float], Strike] = {}
    for topic, _t_ns, msg in read_messages(info_bag, REQUIRED_TOPICS + OPTIONAL_TOPICS):
        try:
            ns = stamp_to_ns(msg.header.stamp)
            if topic == topics.JOINT_STATES:
                joints[ns] = joint_state_arrays(msg, JOINT_NAMES)[0]
            elif topic == topics.GROUND_TRUTH_ODOM:
                odom[ns] = odom_planar(msg)[0]
            elif topic == topics.FOOT_CONTACTS:
                comp, _rate, force = foot_contact_arrays(msg)
                contacts[ns] = (comp, force)
            elif topic == topics.GAIT_PHASE:
                legs = gait_phase_from_msg(msg)
                phases[ns] = tuple(phase_code(legs.get(leg, {}).get('phase', ''))
                                   for leg in ('left', 'right'))
            elif topic == topics.HEEL_STRIKE:
                for leg, t_s, load in checked_strikes(msg):
                    strikes[(leg, round(t_s, 6))] = Strike(leg, t_s, load)
        except CONTENT_ERRORS as err:
            raise content_error(bag, topic, err) from None
    stamps = sorted(set(joints) & set(odom))
    if not stamps or not contacts:
        raise BagError(f'{bag}: no joint states with matching odometry, or no foot contacts')
    t = np.array(stamps, dtype=np.int64) * 1e-9
    q = np.array([np.concatenate([odom[s], joints[s]]) for s in stamps])
    model = BipedModel()
    per_state = [model.joint_positions(row) for row in q]
    points = {name: np.array([p[name] for p in per_state]) for name in per_state[0]}
    tc, cvals = _sorted_unique(contacts)
    compression = np.array([c for c, _ in cvals]).reshape(-1, 4)
    force = np.array([f for _, f in cvals]).reshape(-1, 4)
    tp, pvals = _sorted_unique(phases)
    t_phase = tp * 1e-9
    problems = []
    # the same rules as biped-analyze: missing phases and strikes recomputed, gaps found
    recomputed = [t for t in OPTIONAL_TOPICS if t not in have]
    if recomputed:
        params = detector_params_of_run(info, bag / 'run.yaml')
        ph_t, ph, found = recompute_phases(tc, force, params)
        if topics.GAIT_PHASE in recomputed:
            t_phase = ph_t
            pvals = [tuple(phase_code(name) for name in row) for row in ph]
        if topics.HEEL_STRIKE in recomputed:
            strikes = {(leg, round(t_s, 6)): Strike(leg, t_s, load) for leg, t_s, load in found}
            if not found and topics.GAIT_PHASE not in recomputed:
                recomputed.remove(topics.HEEL_STRIKE)   # no strike, no message (analyze)
    if recomputed:
        problems.append(recomputed_line(recomputed))
    stamps = {topics.JOINT_STATES: np.array(sorted(joints)) * 1e-9,
              topics.GROUND_TRUTH_ODOM: np.array(sorted(odom)) * 1e-9,
              topics.FOOT_CONTACTS: tc * 1e-9}
    if topics.GAIT_PHASE not in recomputed:
        stamps[topics.GAIT_PHASE] = t_phase
    span = run_span(info, stamps)
    gaps = find_gaps(stamps, span, recorded_period(info))
    every_gap = [g for gs in gaps.values() for g in gs]
    problems += gap_lines(every_gap, span)
    series = {'contacts_t': tc * 1e-9, 'compression': compression, 'force': force,
              'phase_t': t_phase, 'phase': [tuple(PHASES[c] if c >= 0 else '' for c in row)
                                            for row in pvals],
              'gaps': gaps, 'span': span,
              'phase_topic': (topics.FOOT_CONTACTS if topics.GAIT_PHASE in recomputed
                              else topics.GAIT_PHASE)}
    if topics.HEEL_STRIKE not in recomputed:
        series.update(contacts_ns=tc, strikes=[(s.leg, s.t, s.load_n) for s in strikes.values()])
        problems += strikes_lost_in_gaps(series, info, bag)
        strikes = {(leg, round(t_s, 6)): Strike(leg, t_s, load)
                   for leg, t_s, load in series['strikes']}
    marked = []
    for i, s in enumerate(sorted(strikes.values(), key=lambda s: s.t), 1):
        e = strike_metrics(series, s.leg, s.t)
        line = strike_warning(i, e)
        if line:
            problems.append(line)
        marked.append(Strike(s.leg, s.t, s.load_n, e['complete'], e['incomplete'] or ''))
    if warn is not None:
        for line in problems:
            warn(f'{bag}: {line}')
    return RunSeries(
        t=t, q=q, points=points,
        t_contact=tc * 1e-9, compression=compression, force=force,
        t_phase=t_phase, phase=np.array(pvals, dtype=int).reshape(-1, 2),
        strikes=tuple(marked),
        gaps=tuple((a, min(b, span.end_s)) for a, b, _kind, _names in merged(every_gap)),
        complete=not problems,
        ground_steps=ground_steps_of_run(info),
        pad_thickness_m=_pad_thickness(info),
        fall_time_s=fall_time(t, q[:, :3], info),
        scenario=str(info.get('scenario') or ''),
        controller=str(info.get('controller') or ''),
        name=bag.name)


# ------------------------------------------------------------------ offline markers

_NUMPY_TYPES = {'float32': np.float32, 'float64': np.float64, 'int8': np.int8,
                'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32,
                'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64, 'byte': np.uint8,
                'char': np.uint8}


def _base_default(typ: str) -> Any:
    if typ == 'string':
        return ''
    if typ == 'bool':
        return False
    return 0.0 if typ.startswith('float') else 0


def default_message(typestore: Any, msgtype: str) -> Any:
    """A rosbags message of ``msgtype`` with every field at its ROS default (zeros, empty)."""
    from rosbags.typesys.base import Nodetype
    kwargs = {}
    for name, (node, desc) in typestore.fielddefs[msgtype][1]:
        if node == Nodetype.BASE:
            kwargs[name] = _base_default(desc[0])
        elif node == Nodetype.NAME:
            kwargs[name] = default_message(typestore, desc)
        else:  # array or sequence
            (inner_node, inner), length = desc
            if inner_node == Nodetype.BASE and inner[0] in _NUMPY_TYPES:
                kwargs[name] = np.zeros(length, dtype=_NUMPY_TYPES[inner[0]])
            elif inner_node == Nodetype.BASE:
                kwargs[name] = [_base_default(inner[0])] * length
            else:
                kwargs[name] = [default_message(typestore, inner) for _ in range(length)]
    return typestore.types[msgtype](**kwargs)


def write_markers_bag(run: RunSeries, path: Path, every: int = 20) -> int:
    """Write /robot_markers and /foot_heights of every ``every``-th state of ``run`` into a new
    rosbag2 MCAP bag at ``path`` (what biped_markers_node publishes live); return the number of
    MarkerArrays."""
    from biped_bag.bagio import BagWriter, jazzy_typestore, make_qos
    from biped_analysis.markers import MarkerParams, foot_point_heights, robot_markers
    ts = jazzy_typestore()
    params = MarkerParams(publish_every=every,
                          ground_step_x=tuple(x for x, _ in run.ground_steps),
                          ground_step_height=tuple(z for _, z in run.ground_steps))
    kinds = {'line_strip': 4, 'sphere_list': 7, 'arrow': 0}
    types = {name: ts.types[name] for name in (
        'std_msgs/msg/Header', 'builtin_interfaces/msg/Time', 'geometry_msgs/msg/Point',
        'std_msgs/msg/ColorRGBA', 'geometry_msgs/msg/Vector3')}
    time_t, point_t = types['builtin_interfaces/msg/Time'], types['geometry_msgs/msg/Point']
    color_t, vec_t = types['std_msgs/msg/ColorRGBA'], types['geometry_msgs/msg/Vector3']
    template = default_message(ts, 'visualization_msgs/msg/Marker')
    qos = make_qos(reliability=1, durability=2, history=1, depth=10)
    writer = BagWriter(path)
    writer.add_topic(topics.ROBOT_MARKERS, 'visualization_msgs/msg/MarkerArray', [qos])
    writer.add_topic(topics.FOOT_HEIGHTS, 'sensor_msgs/msg/JointState', [qos])
    marker_array_t = ts.types['visualization_msgs/msg/MarkerArray']
    joint_state_t = ts.types['sensor_msgs/msg/JointState']
    count = 0
    try:
        for i in range(0, len(run.t), every):
            ns = int(round(run.t[i] * 1e9))
            header = types['std_msgs/msg/Header'](time_t(ns // 1_000_000_000,
                                                         ns % 1_000_000_000), 'odom')
            pts = {name: xz[i] for name, xz in run.points.items()}
            j = min(int(np.searchsorted(run.t_contact, run.t[i])), len(run.t_contact) - 1)
            markers = []
            for spec in robot_markers(pts, run.force[j], run.compression[j], params):
                m = dataclasses.replace(
                    template, header=header, ns=spec.ns, id=spec.id, type=kinds[spec.kind],
                    action=2 if spec.delete else 0, scale=vec_t(*spec.scale),
                    color=color_t(*spec.rgba), points=[point_t(*p) for p in spec.points],
                    colors=[color_t(*c) for c in spec.colors])
                m.pose.orientation.w = 1.0
                markers.append(m)
            writer.write(topics.ROBOT_MARKERS, ns, bytes(ts.serialize_cdr(
                marker_array_t(markers), marker_array_t.__msgtype__)))
            heights = foot_point_heights(pts, run.ground_steps)
            js = joint_state_t(header, list(topics.CONTACT_POINT_NAMES), heights.astype(float),
                               np.zeros(0), np.asarray(run.force[j], dtype=float))
            writer.write(topics.FOOT_HEIGHTS, ns, bytes(ts.serialize_cdr(
                js, joint_state_t.__msgtype__)))
            count += 1
    finally:
        writer.close()
    return count


def impact_figure_name(run: RunSeries) -> str:
    """``fig5_impact_computed_torque.png`` for a computed-torque run, else ``fig4_impact.png``."""
    if run.controller == CT_CONTROLLER:
        return 'fig5_impact_computed_torque.png'
    return 'fig4_impact.png'


def figure_plan(run: RunSeries, strike: int = 2) -> list[tuple[str, Callable[[], Any]]]:
    """The figures of one run, in the order they are written: ``(file name, build)``, where
    ``build()`` makes the figure. Fig. 3 always; the close view of strike ``strike`` (Fig. 4,
    Fig. 5 for computed torque) if the run has strikes; Fig. 6 on uneven ground; the pad
    forces of every strike."""
    plan: list[tuple[str, Callable[[], Any]]] = [
        ('fig3_foot_heights.png', lambda: figure_foot_heights(run))]
    if run.strikes:
        plan.append((impact_figure_name(run), lambda: figure_impact(run, strike)))
    if run.scenario == 'uneven' or any(z != 0.0 for _, z in run.ground_steps):
        plan.append(('fig6_uneven_walk.png', lambda: figure_uneven_walk(run)))
    plan.append(('pad_forces_strikes.png', lambda: figure_strike_forces(run)))
    return plan


def write_figures(run: RunSeries, out: Path, strike: int = 2,
                  warn: Callable[[str], None] | None = None) -> list[Path]:
    """Write the figures of :func:`figure_plan` into ``out`` (created); return the paths."""
    if warn is not None and not run.strikes:
        warn('no heel strike in the run: no close view of an impact')
    elif warn is not None and strike > len(run.strikes):
        warn(f'only {len(run.strikes)} strikes: the close view shows strike {len(run.strikes)}')
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, build in figure_plan(run, strike):
        path = out / name
        save_figure(build(), path)
        written.append(path)
    return written


def _safe(name: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_' else '_' for c in name) or 'run'


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-plot``."""
    import matplotlib
    matplotlib.use('Agg')  # never a display, even if a GUI backend is configured

    p = argparse.ArgumentParser(
        prog='biped-plot', description=description(__doc__),
        epilog=f'Exit status: 0 figures of a complete bag, {EXIT_INCOMPLETE} figures of an '
               'incomplete one (gaps shaded, incomplete strikes marked, a warning line per '
               'problem), 1 the bag cannot be read, 2 bad arguments.')
    p.add_argument('bag', type=Path, nargs='?', help='bag directory of the run')
    p.add_argument('--out', type=Path, help='output directory (default BAG/figures)')
    p.add_argument('--strike', type=int, default=2,
                   help='strike number (1-based) of the close view (default 2)')
    p.add_argument('--animate', action='store_true', help='also write walk.gif')
    p.add_argument('--fps', type=finite_float, default=20.0,
                   help='GIF frames per second (default 20)')
    p.add_argument('--speed', type=finite_float, default=1.0,
                   help='GIF playback speed relative to simulation time (default 1)')
    p.add_argument('--markers', action='store_true',
                   help='also write OUT/markers: /robot_markers + /foot_heights for Foxglove')
    p.add_argument('--markers-every', type=int, default=20,
                   help='one MarkerArray per this many states (default 20)')
    p.add_argument('--compare', type=Path, nargs=2, metavar=('BAG_A', 'BAG_B'),
                   help='compare two runs at the same strike')
    args = p.parse_args(argv)

    def warn(text: str) -> None:
        print(f'biped-plot: warning: {text}', file=sys.stderr)

    def fail(text: str) -> int:
        print(f'biped-plot: error: {text}', file=sys.stderr)
        return 1

    def usage(text: str) -> int:   # a bad option: exit 2, like argparse's own errors
        print(f'biped-plot: error: {text}', file=sys.stderr)
        return 2

    if args.strike < 1:
        return usage(f'--strike {args.strike}: strike numbers start at 1')
    for name, value, (low, high) in (('--fps', args.fps, FPS_RANGE),
                                     ('--speed', args.speed, SPEED_RANGE)):
        if not low <= value <= high:
            return usage(f'{name} {value:g}: must be in [{low:g}, {high:g}]')
    if args.markers_every < 1:
        return usage(f'--markers-every {args.markers_every}: must be >= 1')
    if (args.compare is None) == (args.bag is None):
        return usage('give one BAG, or --compare BAG_A BAG_B')
    if args.bag is not None and args.markers:
        markers = (args.out or args.bag / 'figures') / 'markers'
        if markers.exists():   # the bag writer never overwrites: found only after the PNGs
            return usage(f'{markers} exists already; remove it or choose another --out')
    try:
        if args.compare is not None:
            run_a, run_b = (load_run(b, warn) for b in args.compare)
            for run in (run_a, run_b):
                if not run.strikes:
                    return fail(f'{run.name}: no heel strike to compare')
            out = args.out or args.compare[0] / 'figures'
            if out.suffix.lower() == '.png':  # --out names the file itself
                path = out
            else:
                path = out / f'compare_{_safe(run_a.name)}_vs_{_safe(run_b.name)}.png'
            path.parent.mkdir(parents=True, exist_ok=True)
            save_figure(figure_compare(run_a, run_b, args.strike), path)
            print(path)
            return 0 if run_a.complete and run_b.complete else EXIT_INCOMPLETE
        run = load_run(args.bag, warn)
        out = args.out or args.bag / 'figures'
        for path in write_figures(run, out, args.strike, warn):
            print(path)
        if args.animate:
            from biped_analysis.animate import write_gif
            path = out / 'walk.gif'
            write_gif(run, path, fps=args.fps, speed=args.speed)
            print(path)
        if args.markers:
            path = out / 'markers'
            write_markers_bag(run, path, args.markers_every)
            print(path)
    except BagError as err:
        return fail(str(err))
    except OSError as err:
        return fail(f'cannot write the figures: {err}')
    return 0 if run.complete else EXIT_INCOMPLETE


if __name__ == '__main__':
    raise SystemExit(main())
