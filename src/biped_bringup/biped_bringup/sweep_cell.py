"""One cell of a ``biped-sweep``: the task a Dask worker runs, with either backend.

``core``: the pure closed loop (simulator, detector, controller called in order, no ROS), with
the cell's node-parameter overrides applied to the pure parameter sets, and the metrics of
``biped-analyze`` computed from its arrays. ``ros``: the full ``biped-walk`` (three node
processes over DDS, recorded), metrics from its ``--json``. Both take the same overrides
(:mod:`biped_bringup.sweep_axes`), so a map made with the core backend stands for the ROS
system (tests/system/test_sweep_engine.py compares their commands tick by tick).

A cell never raises for a failed run: :func:`run_cell` returns its row with ``error`` set. No
rclpy import.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

#: the packages whose source decides a cell's result (their code version is in every row)
CODE_PACKAGES = ('biped_model', 'biped_sim', 'biped_gait_phase', 'biped_impedance_controller',
                 'biped_common', 'biped_bag', 'biped_analysis', 'biped_bringup')
#: row keys that differ between two runs of one cell (ignored when rows are compared)
TIMING_FIELDS = ('wall_s', 'finished_at', 'worker', 'attempt_started_at')


@lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+<12 hex digits>``: a hash of every ``.py`` file of
    :data:`CODE_PACKAGES` as this process imports them (an edit anywhere changes it)."""
    import importlib
    from importlib.metadata import PackageNotFoundError, version
    digest = hashlib.sha256()
    for name in CODE_PACKAGES:
        root = Path(importlib.import_module(name).__file__).parent
        for path in sorted(root.rglob('*.py')):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    try:
        base = version('biped_bringup')
    except PackageNotFoundError:
        base = '0'
    return f'{base}+{digest.hexdigest()[:12]}'


def cell_seed(sweep_seed: int, key: str) -> int:
    """The seed of every random input of one cell (sensor noise), from the sweep's seed and
    the cell's key: the same cell draws the same numbers on any worker, in any order."""
    h = hashlib.sha256(f'{int(sweep_seed)}:{key}'.encode()).digest()
    return int.from_bytes(h[:4], 'little')


# --------------------------------------------------------------------------- core backend
def _core_params(overrides: dict[str, dict[str, Any]], scenario_name: str):
    """The pure parameter sets of a cell: the scenario's, with the node-parameter overrides
    (ROS names) laid on top. ValueError naming a parameter the pure loop does not have."""
    from biped_bringup.scenarios import get_scenario
    from biped_gait_phase.detector import DetectorParams
    from biped_impedance_controller.controller import ControllerParams
    from biped_sim.contact import PadParams
    from biped_sim.ground import GroundProfile
    from biped_sim.simulator import SimParams

    scenario = get_scenario(scenario_name)
    sim_kw: dict[str, Any] = {}
    pad_kw: dict[str, Any] = {}
    ground = {'ground_step_x': [x for x, _ in scenario.ground.steps],
              'ground_step_height': [h for _, h in scenario.ground.steps]}
    fields = {f.name for f in dataclasses.fields(SimParams)}
    pad_fields = {f.name for f in dataclasses.fields(PadParams)}
    for name, value in overrides.get('biped_sim', {}).items():
        if name in ground:
            ground[name] = list(value)
        elif name.startswith('pad.') and name[4:] in pad_fields:
            pad_kw[name[4:]] = value
        elif name in fields:
            sim_kw[name] = value
        else:
            raise ValueError(f'core backend: biped_sim parameter {name!r} has no pure-loop '
                             'counterpart')
    ctl_kw: dict[str, Any] = {}
    gait_kw: dict[str, Any] = {}
    ctl_fields = {f.name for f in dataclasses.fields(ControllerParams)}
    gait_fields = set(scenario.gait.__dataclass_fields__)
    for name, value in overrides.get('biped_impedance_controller', {}).items():
        if name.startswith('gait.') and name[5:] in gait_fields:
            gait_kw[name[5:]] = value
        elif name in ctl_fields:
            ctl_kw[name] = value
        else:
            raise ValueError(f'core backend: biped_impedance_controller parameter {name!r} '
                             'has no pure-loop counterpart')
    det_fields = {f.name for f in dataclasses.fields(DetectorParams)}
    det_kw = {}
    for name, value in overrides.get('biped_gait_phase', {}).items():
        if name not in det_fields:
            raise ValueError(f'core backend: biped_gait_phase parameter {name!r} has no '
                             'pure-loop counterpart')
        det_kw[name] = value
    return (SimParams(**sim_kw), PadParams(**pad_kw),
            GroundProfile.from_lists(ground['ground_step_x'], ground['ground_step_height']),
            ControllerParams(**ctl_kw), dataclasses.replace(scenario.gait, **gait_kw),
            DetectorParams(**det_kw))


def run_core(overrides: dict[str, dict[str, Any]], scenario: str, duration: float,
             seed: int, record_tau: bool = False) -> dict[str, Any]:
    """One cell on the pure closed loop: ``biped-analyze``'s metrics (``steps``, ``fallen``,
    ``fall_time_s``, ``torque_at_limit_fraction``, ``strikes``, ...) plus ``wall_s`` and
    ``real_time_factor``; with ``record_tau`` also ``tau`` (n, 6) [N m] and ``t`` (n,) [s].

    The same order as the lockstep nodes: state k -> phase k -> command k -> step. ``seed``
    seeds the cell's random inputs (none yet: the default sensors are noise-free).
    """
    from biped_analysis import analyze
    from biped_gait_phase.detector import GaitPhaseDetector
    from biped_impedance_controller.controller import ControllerInput, WalkingController
    from biped_model.dynamics import BipedModel
    from biped_sim.simulator import Simulator

    del seed   # no random input on this path yet
    t0 = time.perf_counter()
    sim_p, pad, ground, ctl_p, gait, det_p = _core_params(overrides, scenario)
    sim = Simulator(model=BipedModel(), pad=pad, ground=ground, params=sim_p)
    detector = GaitPhaseDetector(det_p)
    controller = WalkingController(ctl_p, gait, BipedModel())
    n = int(round(duration / sim.params.control_period))
    t = np.empty(n)
    comp = np.empty((n, 4))
    force = np.empty((n, 4))
    pose = np.empty((n, 3))
    peak = np.empty(n)
    taus = np.empty((n, 6)) if record_tau else None
    phases: list[tuple[str, str]] = []
    strikes: list[tuple[str, float, float]] = []
    for k in range(n):
        reading = sim.contact_reading()
        out = detector.update(sim.t, reading.foot_load('left'), reading.foot_load('right'))
        strikes.extend((e.leg, e.t_strike, e.load_n) for e in out.heel_strikes)
        phase = {leg: out.legs[leg].phase.value for leg in ('left', 'right')}
        q = sim.q
        tau = controller.update(ControllerInput(sim.t, q, sim.v, reading.wrench, phase))
        t[k] = sim.t
        comp[k] = reading.compression
        force[k] = reading.vertical_force
        pose[k] = q[:3]
        peak[k] = float(np.abs(tau).max())
        phases.append((phase['left'], phase['right']))
        if taus is not None:
            taus[k] = tau
        sim.advance(tau)
    wall = time.perf_counter() - t0
    series = {'contacts_t': t, 'compression': comp, 'force': force, 'odom_t': t,
              'pose': pose, 'phase_t': t, 'phase': phases, 'strikes': strikes,
              'command_t': t, 'command_peak': peak}
    info = {'scenario': scenario, 'controller': ctl_p.mode, 'parameters': {
        'biped_sim': {'ros__parameters': {
            'ground_step_x': [x for x, _ in ground.steps],
            'ground_step_height': [h for _, h in ground.steps]}},
        'biped_impedance_controller': {'ros__parameters': {
            'torque_limit': ctl_p.torque_limit,
            'gait': dataclasses.asdict(gait)}}}}
    metrics = analyze.analyze_series(series, info)
    metrics.update(wall_s=round(wall, 2), real_time_factor=round(duration / wall, 3))
    if taus is not None:
        metrics['t'], metrics['tau'] = t, taus
    return metrics


# --------------------------------------------------------------------------- ros backend
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the walk's child process: SIGTERM when the worker that started it dies (a killed
    worker must not leave its walk running; biped-walk stops its nodes on SIGTERM)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def walk_argv(spec: dict[str, Any], bag: Path) -> list[str]:
    """``biped-walk`` command line of one ros cell (``spec``: see :func:`run_cell`)."""
    from biped_bringup.sweep_axes import overrides_as_sets
    overrides = {node: dict(p) for node, p in spec['overrides'].items()}
    controller = overrides.get('biped_impedance_controller', {}).pop('mode', 'impedance')
    exe = Path(sys.executable).parent / 'biped-walk'
    argv = [str(exe), '--scenario', spec['scenario'], '--controller', controller,
            '--duration', repr(float(spec['duration_s'])), '--bag', str(bag), '--json',
            '--quiet']
    cpu = spec.get('cpu')
    if cpu is not None:
        argv += ['--cpus', str(cpu)]
    elif not spec.get('alone', False):
        argv += ['--placement', 'none']
    for s in [*overrides_as_sets(overrides), *spec.get('extra_sets', ())]:
        argv += ['--set', s]
    return argv


def run_ros(spec: dict[str, Any]) -> dict[str, Any]:
    """One cell as a ``biped-walk`` process tree; its bag and log in ``<out>/cells/<cell>``.
    RuntimeError (one line) when the walk fails."""
    cell_dir = Path(spec['out']) / 'cells' / spec['cell']
    bag = cell_dir / 'bag'
    if bag.exists():   # a retried cell (its worker died): the walk would refuse the old bag
        import shutil
        shutil.rmtree(bag)
    cell_dir.mkdir(parents=True, exist_ok=True)
    mine = os.sched_getaffinity(0)
    if spec.get('pin') and len(mine) == 1:   # the sweep pinned this worker: the walk too
        spec = {**spec, 'cpu': next(iter(mine))}
    argv = walk_argv(spec, bag)
    log = cell_dir / 'walk.log'
    with open(log, 'w') as fh:
        fh.write(' '.join(argv) + '\n')
        fh.flush()
        proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=fh, text=True,
                              stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
    if proc.returncode != 0:
        tail = log.read_text(errors='replace').strip().splitlines()[-1:]
        raise RuntimeError(f'biped-walk exit {proc.returncode}: {" ".join(tail)}')
    try:
        metrics = json.loads(proc.stdout)
    except ValueError:
        raise RuntimeError('biped-walk printed no JSON metrics') from None
    (cell_dir / 'metrics.json').write_text(json.dumps(metrics, indent=1) + '\n')
    return metrics


# --------------------------------------------------------------------------- the task
def run_cell(spec: dict[str, Any]) -> dict[str, Any]:
    """The Dask task of one cell: its result row (never raises for a failed run).

    ``spec``: ``key``, ``cell`` (name), ``axes`` (axis -> value), ``overrides`` (node ->
    parameter -> value), ``scenario``, ``duration_s``, ``backend``, ``seed`` (the cell's),
    ``code_version`` (the submitting process'), ``out`` (the sweep directory, ros backend),
    ``extra_sets``, ``cpu``, ``alone``.
    """
    started = time.time()
    row = {k: spec[k] for k in ('key', 'cell', 'axes', 'overrides', 'scenario', 'duration_s',
                                'backend', 'seed')}
    row.update(code_version=spec['code_version'], metrics=None, error='',
               worker=f'{socket.gethostname()}:{os.getpid()}')
    try:
        mine = code_version()
        if mine != spec['code_version']:
            raise RuntimeError(f'the worker runs code {mine}, the sweep {spec["code_version"]}'
                               ': install the same source on every worker')
        if spec['backend'] == 'core':
            if spec.get('extra_sets'):
                raise RuntimeError('--set is for the ros backend; use a spec axis')
            row['metrics'] = run_core(spec['overrides'], spec['scenario'],
                                      float(spec['duration_s']), int(spec['seed']))
        else:
            row['metrics'] = run_ros(spec)
    except Exception as exc:  # noqa: BLE001 -- a cell's failure is its result, the sweep goes on
        row['error'] = f'{type(exc).__name__}: {exc}'.replace('\n', ' ')
    row['wall_s'] = round(time.time() - started, 3)
    row['finished_at'] = round(time.time(), 3)
    return row
