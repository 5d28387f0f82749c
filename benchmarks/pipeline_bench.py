"""Instrumented runs of the lockstep pipeline: where does the wall time of one tick go?

:func:`instrument` wraps (monkey-patches, in this process only) the few methods every tick passes
through -- ``Simulator.advance`` (physics), ``GaitPhaseDetector.update`` (detector),
``WalkingController.update`` (controller) and the node callbacks around them -- and stores
``time.perf_counter()`` marks keyed by the tick's stamp [ns]. On Linux ``perf_counter`` is
CLOCK_MONOTONIC, one clock for every process of the machine, so the marks of three node
processes can be merged by stamp and the DDS hops measured between them.

Marks of tick k (stamp t_k), in loop order::

    sim_pub_start  sim_pub_end | gp_in gp_out | ctl_first_in ctl_last_in ctl_out | sim_cmd_in
        (6 publishes)           (gait phase)   (5 inputs paired, update, publish)  (physics ->
                                                                                    tick k+1)

plus ``ctl_in_<input>`` for each of the controller's five inputs (``joint_states``, ``odom``,
``left_wrench``, ``right_wrench``, ``gait_phase``): when it reached the controller, so a
timeline shows which input came last.

:func:`breakdown` turns them into per-tick durations (seconds):

``period``       sim_pub_start[k+1] - sim_pub_start[k]: the wall time of one control period
``physics``, ``detector``, ``controller``   the pure calls
``sim_publish``  sim_pub_end - sim_pub_start (6 messages)
``state_to_gait_phase``  gp_in - sim_pub_start: ``/foot_contacts`` is the first of them
``state_to_controller``  ctl_last_in - sim_pub_end: DDS delivery of the five inputs (includes
                 the gait-phase hop and, in one process, the callbacks that run in between)
``controller_node``  ctl_out - ctl_last_in - controller: pairing, parsing, command publish
``command_transit``  sim_cmd_in - ctl_out: DDS delivery of /joint_commands
``ros_overhead`` period - physics - detector - controller: everything that is not the pure core

Used by ``benchmarks/bench_pipeline.py`` through the ``node`` sub-command, which runs one node
executable (or the composed system) instrumented and writes the marks as JSON at exit::

    python -m pipeline_bench node sim --probe-out sim.json --ros-args ...

The nodes' message path is their own parameter ``fast_cdr`` (default true: raw subscriptions and
CDR bytes, :mod:`biped_common.fastcdr`); :data:`RCLPY_MESSAGES` are the ``biped-walk`` options
that switch all three nodes to rclpy message objects, for comparison.
"""

from __future__ import annotations

import argparse
import atexit
import functools
import json
import os
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

_perf = time.perf_counter
_NODE_NAMES = {'sim': 'biped_sim', 'gait_phase': 'biped_gait_phase',
               'controller': 'biped_impedance_controller'}
#: ``biped-walk`` options running every node with rclpy message objects (``fast_cdr: false``)
RCLPY_MESSAGES = [a for key in _NODE_NAMES for a in ('--set', f'{key}:fast_cdr:=false')]

#: mark name -> {stamp_ns: perf_counter seconds}; duration name -> {stamp_ns: seconds}
MARKS: dict[str, dict[int, float]] = defaultdict(dict)
DURATIONS: dict[str, dict[int, float]] = defaultdict(dict)


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _timed(name: str, fn: Callable, stamp_of: Callable[..., float]) -> Callable:
    """Wrap ``fn``; store its duration under the tick stamp ``stamp_of(*args)`` [s]."""
    durations = DURATIONS[name]

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        key = int(round(stamp_of(*args) * 1e9))  # before the call: advance() moves sim.t
        t0 = _perf()
        try:
            return fn(*args, **kwargs)
        finally:
            durations[key] = _perf() - t0
    return wrapper


def instrument(nodes: set[str]) -> None:
    """Patch the classes of ``nodes`` (subset of sim, gait_phase, controller) with timing marks."""
    if 'sim' in nodes:
        from biped_sim import sim_node, simulator
        simulator.Simulator.advance = _timed('physics', simulator.Simulator.advance,
                                             lambda sim, _tau: sim.t)
        pub_start, pub_end, cmd_in = (MARKS['sim_pub_start'], MARKS['sim_pub_end'],
                                      MARKS['sim_cmd_in'])
        orig_publish = sim_node.SimNode._publish_state
        orig_command = sim_node.SimNode._on_command

        def publish_state(self) -> float:
            k = self.core.k_ns
            t0 = _perf()
            out = orig_publish(self)
            pub_start.setdefault(k, t0)
            pub_end.setdefault(k, _perf())
            return out

        def on_command(self, msg) -> None:
            cmd_in.setdefault(_ns(msg.header.stamp), _perf())
            orig_command(self, msg)
        sim_node.SimNode._publish_state = publish_state
        sim_node.SimNode._on_command = on_command
    if 'gait_phase' in nodes:
        from biped_gait_phase import detector, gait_phase_node
        detector.GaitPhaseDetector.update = _timed('detector', detector.GaitPhaseDetector.update,
                                                   lambda _self, t, *_: t)
        gp_in, gp_out = MARKS['gp_in'], MARKS['gp_out']
        orig_contacts = gait_phase_node.GaitPhaseNode._on_contacts

        def on_contacts(self, msg) -> None:
            k = _ns(msg.header.stamp)
            gp_in.setdefault(k, _perf())
            orig_contacts(self, msg)
            gp_out.setdefault(k, _perf())
        gait_phase_node.GaitPhaseNode._on_contacts = on_contacts
    if 'controller' in nodes:
        from biped_impedance_controller import controller, controller_node
        controller.WalkingController.update = _timed('controller',
                                                     controller.WalkingController.update,
                                                     lambda _self, inp: inp.t)
        first, last, out = MARKS['ctl_first_in'], MARKS['ctl_last_in'], MARKS['ctl_out']
        orig_input = controller_node.ControllerNode._on_input
        orig_send = controller_node.ControllerNode.send_command

        def on_input(self, kind, msg) -> None:
            k = _ns(msg.header.stamp)
            now = _perf()
            first.setdefault(k, now)
            last[k] = now
            MARKS['ctl_in_' + kind].setdefault(k, now)
            orig_input(self, kind, msg)

        def send_command(self, stamp, tau) -> None:   # the step's answer, published
            orig_send(self, stamp, tau)
            out.setdefault(stamp, _perf())
        controller_node.ControllerNode._on_input = on_input
        controller_node.ControllerNode.send_command = send_command


def dump(path: Path) -> None:
    """Write the marks and durations collected in this process as JSON."""
    data = {name: {str(s): t for s, t in values.items()}
            for name, values in (*MARKS.items(), *DURATIONS.items())}
    Path(path).write_text(json.dumps(data))


def load(paths: list[Path]) -> dict[str, dict[int, float]]:
    """Merge the JSON files of several processes: {name: {stamp_ns: seconds}}."""
    merged: dict[str, dict[int, float]] = defaultdict(dict)
    for p in paths:
        for name, values in json.loads(Path(p).read_text()).items():
            merged[name].update({int(s): t for s, t in values.items()})
    return merged


def breakdown(data: dict[str, dict[int, float]], skip_s: float = 0.2) -> dict[str, np.ndarray]:
    """Per-tick durations [s] (see the module docstring); the first ``skip_s`` of sim time
    (start-up, re-published state 0) and the last tick are left out."""
    start = data['sim_pub_start']
    ticks = sorted(k for k in start if k >= skip_s * 1e9)
    complete = ticks[:-1]
    nxt = dict(zip(ticks[:-1], ticks[1:]))

    def diff(late: str, early: str) -> np.ndarray:
        a, b = data.get(late, {}), data.get(early, {})
        return np.array([a[k] - b[k] for k in complete if k in a and k in b])

    def dur(name: str) -> np.ndarray:
        d = data.get(name, {})
        return np.array([d[k] for k in complete if k in d])
    out: dict[str, np.ndarray] = {
        'period': np.array([start[nxt[k]] - start[k] for k in complete]),
        'physics': dur('physics'), 'detector': dur('detector'), 'controller': dur('controller'),
        'sim_publish': diff('sim_pub_end', 'sim_pub_start'),
        'state_to_gait_phase': diff('gp_in', 'sim_pub_start'),
        'state_to_controller': diff('ctl_last_in', 'sim_pub_end'),
        'command_transit': diff('sim_cmd_in', 'ctl_out'),
    }
    ctl = data.get('controller', {})
    out['controller_node'] = np.array([data['ctl_out'][k] - data['ctl_last_in'][k] - ctl[k]
                                       for k in complete if k in ctl and k in
                                       data.get('ctl_out', {})])
    core = ('physics', 'detector', 'controller')
    if all(data.get(n) for n in core):
        out['ros_overhead'] = np.array([start[nxt[k]] - start[k] - sum(data[n][k] for n in core)
                                        for k in complete if all(k in data[n] for n in core)])
    return out


def summarize(parts: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """{name: {'median_us', 'p99_us', 'n'}} of :func:`breakdown`'s arrays."""
    res = {}
    for name, arr in parts.items():
        if len(arr):
            res[name] = {'median_us': round(float(np.median(arr)) * 1e6, 1),
                         'p99_us': round(float(np.percentile(arr, 99)) * 1e6, 1),
                         'n': int(len(arr))}
    return res


def composed_argv(param_files: list[str], executable: str | None = None,
                  intra_process: bool = True, record: list[str] = ()) -> list[str]:
    """Command line of the composed system for these parameter files (in order);
    ``record``: its ``--record ...`` options."""
    exe = executable or str(Path(sys.executable).parent / 'biped-system')
    argv = [exe, *([] if intra_process else ['--no-intra-process']), *record, '--ros-args']
    for f in param_files:
        argv += ['--params-file', str(f)]
    return argv


def make_walk(argv: list[str], layout: str = 'processes', probe_dir: Path | None = None):
    """A :class:`biped_bringup.walk.Walk` for ``biped-walk`` arguments ``argv``, with

    ``layout='composed'``: the three nodes in one ``biped-system`` process (started where the
    simulator would be; the recorder stays separate), and ``probe_dir``: every node runs
    instrumented and writes ``<key>.json`` there (merge them with :func:`load`).
    """
    from biped_bringup import walk as walk_mod

    class BenchWalk(walk_mod.Walk):
        _node_configs: list[str] = []

        def _start(self, key: str, node_argv: list[str]) -> None:
            if key == 'recorder':
                if self.records_in_process(layout == 'composed'):
                    return None   # recorded inside the composed process, as biped-walk does
                return super()._start(key, node_argv)
            # walk.py's node argv: exe --ros-args --params-file <node yaml with the run's values>
            files = node_argv[node_argv.index('--ros-args') + 1:][1::2]
            key_run = key
            if layout == 'composed':
                if key != 'sim':  # started inside the simulator's process below
                    self._node_configs = [*self._node_configs, files[0]]
                    return None
                record = self.record_options() if self.records_in_process(True) else []
                node_argv = composed_argv([files[0], *self._node_configs, *files[1:]],
                                          intra_process=self.args.intra_process,
                                          record=record)
                key_run = 'composed'
            if probe_dir is not None:
                node_argv = [sys.executable, '-m', 'pipeline_bench', 'node',
                             key_run, '--probe-out', str(Path(probe_dir) / f'{key}.json'),
                             *node_argv[1:]]
            return super()._start(key, node_argv)

    args = walk_mod.build_parser().parse_args(argv)
    if layout == 'composed':
        args.placement = 'none'   # one process (started under the simulator's key)
    return BenchWalk(args)


def steady_rtf(summary: dict[str, Any] | None) -> float | None:
    """Real-time factor from the simulator's first step to its end (start-up excluded), from
    its run summary (``sim_time_s / wall_s``); None without one."""
    if not summary or not summary.get('wall_s'):
        return None
    return summary['sim_time_s'] / summary['wall_s']


def fast_cdr_of(params: dict[str, Any]) -> dict[str, bool]:
    """Each node's ``fast_cdr`` in a walk's parameter overrides (default true)."""
    return {key: bool(params.get(name, {}).get('ros__parameters', {}).get('fast_cdr', True))
            for key, name in _NODE_NAMES.items()}


def run_walk(argv: list[str], layout: str = 'processes', probe_dir: Path | None = None
             ) -> dict[str, Any]:
    """Run one walk (``biped-walk`` arguments) and return wall time, real-time factors, the
    nodes' ``fast_cdr`` and, with ``probe_dir``, the per-tick breakdown. Raises ``WalkError``
    like ``biped-walk``."""
    w = make_walk(argv, layout, probe_dir)
    cpu0 = os.times()
    try:
        w.start()
        w.wait()
    finally:
        w.stop()
    cpu1 = os.times()
    w.write_run_yaml()
    result: dict[str, Any] = {
        'layout': layout, 'fast_cdr': fast_cdr_of(w.params), 'recorded': w.bag is not None,
        'placement': 'pair' if w.placed else 'none',
        'duration_s': w.args.duration,
        'wall_s': round(w.wall_s, 3), 'rtf': round(w.args.duration / w.wall_s, 3),
        'steady_rtf': steady_rtf(w.sim_summary()),
        # children's CPU: what the run costs independently of other load on the machine
        'cpu_s': round((cpu1.children_user + cpu1.children_system)
                       - (cpu0.children_user + cpu0.children_system), 3),
        'bag': str(w.bag) if w.bag is not None else None, 'logs': str(w.tmp)}
    if result['steady_rtf'] is not None:
        result['steady_rtf'] = round(result['steady_rtf'], 3)
    if probe_dir is not None:
        files = sorted(Path(probe_dir).glob('*.json'))
        if files:
            result['breakdown_us'] = summarize(breakdown(load(files)))
    return result


def _node_main(key: str) -> Callable[[list[str]], int]:
    if key == 'sim':
        from biped_sim.sim_node import main
    elif key == 'gait_phase':
        from biped_gait_phase.gait_phase_node import main
    elif key == 'controller':
        from biped_impedance_controller.controller_node import main
    elif key == 'composed':
        from biped_bringup.composed import main
    else:
        raise ValueError(f'unknown node {key!r}')
    return main


def main(argv: list[str] | None = None) -> int:
    """``python -m pipeline_bench node KEY --probe-out FILE [node args...]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog='pipeline_bench')
    sub = p.add_subparsers(dest='cmd', required=True)
    n = sub.add_parser('node', help='run one node (or the composed system) instrumented')
    n.add_argument('key', choices=('sim', 'gait_phase', 'controller', 'composed'))
    n.add_argument('--probe-out', type=Path, help='instrument; write the marks here')
    w = sub.add_parser('walk', help='run a walk (biped-walk options after --), print JSON')
    w.add_argument('--layout', choices=('processes', 'composed'), default='processes')
    w.add_argument('--probe-dir', type=Path, help='instrument the nodes, write marks here')
    ns, rest = p.parse_known_args(argv)
    if ns.cmd == 'walk':
        from biped_bringup.walk import WalkError
        rest = rest[1:] if rest[:1] == ['--'] else rest
        if ns.probe_dir is not None:
            ns.probe_dir.mkdir(parents=True, exist_ok=True)
        try:
            result = run_walk(rest, ns.layout, ns.probe_dir)
        except WalkError as exc:
            print(f'pipeline_bench: error: {exc}', file=sys.stderr)
            return 1
        print(json.dumps(result, indent=1))
        return 0
    nodes = {'sim', 'gait_phase', 'controller'} if ns.key == 'composed' else {ns.key}
    if ns.probe_out is not None:
        instrument(nodes)
        atexit.register(dump, ns.probe_out)
    return _node_main(ns.key)([f'biped-{ns.key}', *rest])


if __name__ == '__main__':
    raise SystemExit(main())
