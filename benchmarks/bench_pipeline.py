"""Full lockstep pipeline: real-time factor of 3 processes vs one composed process, recorder on
and off, and the per-tick breakdown (physics / detector / controller / DDS hops).

    .venv/bin/python benchmarks/bench_pipeline.py [--duration 8] [--breakdown-duration 4]
        [--only processes,composed] [--json out.json]

Every configuration is one ``biped-walk``-equivalent run (``pipeline_bench``:
the same Walk class, lockstep, own DDS domain), flat ground, impedance controller, run one after
the other so that the ratios come from one session. Reported per run: ``rtf`` = simulated s /
wall s of the simulator process (start-up included), ``steady_rtf`` = from the simulator's
first step to its end (start-up excluded; its run summary), ``cpu_s`` = CPU seconds of all child
processes (a load-independent cost). The breakdown runs are instrumented
(``pipeline_bench.instrument``), one per ``--recorder`` and ``--record-qos`` value (tags
``_rec``, ``_rec_best_effort``). Goals: 3 processes >= 1.0,
composed >= 2.0. ``--variants cdr,rclpy`` also runs every configuration with the nodes on rclpy
message objects (``fast_cdr: false``; ``cdr``, the nodes' default, is raw subscriptions and CDR
bytes, ``biped_common.fastcdr``). ``--composed-dds`` adds the composed layout with its loop over
DDS (``--no-intra-process``) beside the default direct delivery (``biped_common.intra_ros``).
``--cpu-latency off,on`` runs every configuration without and with ``biped-walk
--low-latency`` (the simulator holds a CPU wake-up latency bound of 0 us: idle cores poll;
needs root). ``--placement auto,pair,none`` runs the 3-process layout with each
``biped-walk --placement`` (default ``auto``: the simulator, controller and recorder on one
CPU and the gait-phase node on the other on a 2-core machine without the latency bound; the
table says what each run used). ``--loop-qos best_effort,reliable`` runs the 3-process
layout with each ``biped-walk --loop-qos`` (the loop nodes' subscriptions; default
``best_effort``, biped-walk's), ``--record-qos best_effort,reliable`` the recording runs
with each ``biped-walk --record-qos`` (the recorder's readers; default ``reliable``,
biped-walk's). ``--nack-suppression on,off`` runs every configuration with the system's Fast
DDS profile and with that profile minus its ``nackSupressionDuration``. ``--repeats N`` runs
every configuration N times, round after round, and the table gives medians (the machine is
noisy: single runs vary by +-15 %).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from pipeline_bench import RCLPY_MESSAGES, run_walk
from biped_bringup.walk import (
    LOOP_QOS_CHOICES, PLACEMENTS, RECORD_QOS_CHOICES, WalkError, check_cpu_latency,
)
from biped_common.dds import FASTDDS_PROFILES_ENV, fastdds_profiles_without

PARTS = ('period', 'physics', 'detector', 'controller', 'sim_publish', 'state_to_gait_phase',
         'state_to_controller', 'controller_node', 'command_transit', 'ros_overhead')


def use_profile(path: Path | str | None) -> None:
    """The Fast DDS profile of the walks started next: ``path``, or (None) the system's, which
    every biped process loads by itself when the variable is unset."""
    if path is None:
        os.environ.pop(FASTDDS_PROFILES_ENV, None)
    else:
        os.environ[FASTDDS_PROFILES_ENV] = str(path)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=8.0)
    p.add_argument('--breakdown-duration', type=float, default=4.0,
                   help='simulated s of each instrumented run (0: no breakdown)')
    p.add_argument('--only', default='processes,composed')
    p.add_argument('--variants', default='cdr',
                   help='comma list of cdr,rclpy: the nodes\' message path (fast_cdr true / '
                        'false)')
    p.add_argument('--recorder', default='off,on', help='comma list of off,on')
    p.add_argument('--repeats', type=int, default=1,
                   help='rounds of every configuration, interleaved; the table gives medians')
    p.add_argument('--composed-dds', action='store_true',
                   help='also run the composed layout with --no-intra-process (loop over DDS)')
    p.add_argument('--cpu-latency', default='off',
                   help='comma list of off,on: on = biped-walk --low-latency (needs root)')
    p.add_argument('--placement', default='auto',
                   help='comma list of biped-walk --placement values (auto, pair, none)')
    p.add_argument('--loop-qos', default='best_effort',
                   help='comma list of biped-walk --loop-qos values (best_effort, reliable)')
    p.add_argument('--record-qos', default='reliable',
                   help='comma list of biped-walk --record-qos values (best_effort, reliable)')
    p.add_argument('--nack-suppression', default='on',
                   help='comma list of on,off: off = the system\'s Fast DDS profile without its '
                        'nackSupressionDuration (Fast DDS\'s 0: a wake-up of the writer\'s '
                        'event thread per sample to each reliable reader), to measure what it '
                        'buys')
    p.add_argument('--controller', default='impedance')
    p.add_argument('--json', type=Path)
    args = p.parse_args()
    layouts = [s for s in args.only.split(',') if s]
    tmp = Path(tempfile.mkdtemp(prefix='bench_pipeline_'))
    base = ['--scenario', 'flat', '--controller', args.controller, '--quiet']

    def comma_list(flag: str, choices: Sequence[str]) -> list[str]:
        """The option's comma list, each item one of ``choices`` (else a usage error)."""
        value = getattr(args, flag[2:].replace('-', '_'))
        items = [c for c in value.split(',') if c]
        if not items or set(items) - set(choices):
            p.error(f'{flag} {value!r}: expected a comma list of {",".join(choices)}')
        return items

    variants = comma_list('--variants', ('cdr', 'rclpy'))
    sets = {'cdr': [], 'rclpy': RCLPY_MESSAGES}
    records = [r == 'on' for r in comma_list('--recorder', ('off', 'on'))]
    if args.repeats < 1:
        p.error(f'--repeats {args.repeats}: must be >= 1')
    latencies = [c == 'on' for c in comma_list('--cpu-latency', ('off', 'on'))]
    if any(latencies):
        try:
            check_cpu_latency()
        except WalkError as exc:
            p.error(str(exc))
    placements = comma_list('--placement', PLACEMENTS)
    qoses = comma_list('--loop-qos', LOOP_QOS_CHOICES)
    record_qoses = comma_list('--record-qos', RECORD_QOS_CHOICES)
    nacks = [c == 'on' for c in comma_list('--nack-suppression', ('on', 'off'))]
    # on: as without the option (the user's profile if the variable names one, else the system's)
    profiles = {True: os.environ.get(FASTDDS_PROFILES_ENV) or None,
                False: tmp / 'fastdds_profiles_without_nack_suppression.xml'}
    if not all(nacks):
        if os.environ.get(FASTDDS_PROFILES_ENV):
            p.error(f'--nack-suppression off replaces the Fast DDS profile, and '
                    f'{FASTDDS_PROFILES_ENV} chooses one already; unset it')
        profiles[False].write_text(fastdds_profiles_without('nackSupressionDuration'))
    # (layout, variant, intra_process, record, low_latency, placement, loop_qos, record_qos,
    #  nack_suppression)
    configs = []
    for layout in layouts:
        intras = [True, False] if layout == 'composed' and args.composed_dds else [True]
        # one process: nothing to place, and the loop is not on DDS
        places = placements if layout == 'processes' else placements[:1]
        loop_qoses = qoses if layout == 'processes' else qoses[:1]
        for variant in variants:
            for intra in intras:
                configs += [(layout, variant, intra, record, low, place, qos, rqos, nack)
                            for low in latencies for place in places for qos in loop_qoses
                            for nack in nacks for record in records
                            for rqos in (record_qoses if record else record_qoses[:1])]
    runs = []
    for rnd in range(args.repeats):
        for layout, variant, intra, record, low, place, qos, rqos, nack in configs:
            tag = (f"{layout}{'_rclpy' if variant == 'rclpy' else ''}"
                   f"{'' if intra else '_dds'}{'_lowlat' if low else ''}"
                   f"{'' if place == 'auto' else '_' + place}"
                   f"{'' if qos == 'best_effort' else '_' + qos}"
                   f"{'' if nack else '_no_nack'}"
                   f"{'' if rqos == 'reliable' or not record else '_rec_' + rqos}")
            rec = (['--bag', str(tmp / f'{tag}_{rnd}_bag'), '--record-qos', rqos] if record
                   else ['--no-record'])
            extra = ([] if intra else ['--no-intra-process']) + (['--low-latency'] if low
                                                                 else [])
            use_profile(profiles[nack])
            r = run_walk([*base, *sets[variant], *extra, '--duration', str(args.duration),
                          '--placement', place, '--loop-qos', qos, *rec], layout)
            r.update(messages=variant, intra_process=intra, round=rnd, low_latency=low,
                     placement_option=place, loop_qos=qos, record_qos=rqos,
                     nack_suppression=nack)
            runs.append(r)
            print(f"{tag:26s} recorder {'on ' if record else 'off'}: rtf {r['rtf']:.3f}, "
                  f"steady {r['steady_rtf']}, cpu {r['cpu_s']} s, {r['placement']}",
                  file=sys.stderr, flush=True)
    use_profile(profiles[True])   # the breakdowns: as without the option
    breakdowns = {}
    if args.breakdown_duration > 0:
        for layout in layouts:
            for variant in variants:
                # recording too: what the recorder's readers cost the loop shows per hop
                for low, record, rqos in [(low, record, rqos) for low in latencies
                                          for record in records
                                          for rqos in (record_qoses if record else [None])]:
                    tag = (f"{layout}{'_rclpy' if variant == 'rclpy' else ''}"
                           f"{'_lowlat' if low else ''}{'_rec' if record else ''}"
                           f"{'_' + rqos if record and rqos != 'reliable' else ''}")
                    probe = tmp / f'probe_{tag}'
                    probe.mkdir()
                    rec = (['--bag', str(tmp / f'probe_{tag}_bag'), '--record-qos', rqos]
                           if record else ['--no-record'])
                    r = run_walk([*base, *sets[variant], *(['--low-latency'] if low else []),
                                  '--duration', str(args.breakdown_duration), *rec,
                                  '--loop-qos', qoses[0]],
                                 layout, probe)
                    breakdowns[tag] = r
                    print(f"{tag:21s} instrumented: steady {r['steady_rtf']}",
                          file=sys.stderr)
    load = os.getloadavg()
    result = {'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
                         f'python {platform.python_version()}',
              'load_avg_1_5_15': [round(x, 2) for x in load], 'runs': runs,
              'breakdowns': breakdowns}
    lines = ['| layout | loop in process | messages | recorder | CPU latency bound '
             '| placement | loop QoS | recorder QoS | nack suppression | runs | rtf (wall) '
             '| steady rtf | steady rtf, each run | child CPU [s] |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for config in configs:
        layout, variant, intra, record, low, place, qos, rqos, nack = config
        rs = [r for r in runs if (r['layout'], r['messages'], r['intra_process'], r['recorded'],
                                  r['low_latency'], r['placement_option'],
                                  r['loop_qos'], r['record_qos'],
                                  r['nack_suppression']) == config]
        steady = [r['steady_rtf'] for r in rs if r['steady_rtf'] is not None]
        med = f'{statistics.median(steady):.3f}' if steady else '-'
        loop = '-' if layout == 'processes' else ('direct' if intra else 'DDS')
        used = '/'.join(sorted({r['placement'] for r in rs}))
        placed = '-' if layout != 'processes' else (
            used if place == used else f'{place}: {used}')
        lines.append(f"| {layout} | {loop} | {variant} | {'on' if record else 'off'} "
                     f"| {'0 us' if low else 'none'} | {placed} "
                     f"| {qos if layout == 'processes' else '-'} "
                     f"| {rqos if record and layout == 'processes' else '-'} "
                     f"| {'on' if nack else 'off'} | {len(rs)} "
                     f"| {statistics.median(r['rtf'] for r in rs):.3f} | **{med}** "
                     f"| {', '.join(f'{x:.2f}' for x in steady)} "
                     f"| {statistics.median(r['cpu_s'] for r in rs):.1f} |")
    if breakdowns:
        lines += ['', '| per tick [us] median / p99 | ' + ' | '.join(breakdowns) + ' |',
                  '|---|' + '---|' * len(breakdowns)]
        for part in PARTS:
            cells = []
            for r in breakdowns.values():
                b = r.get('breakdown_us', {}).get(part)
                cells.append(f"{b['median_us']:.0f} / {b['p99_us']:.0f}" if b else '-')
            lines.append(f'| {part} | ' + ' | '.join(cells) + ' |')
    print('\n'.join(lines))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
