"""One cell of a ``biped-sweep``: the task a Dask worker runs, with either backend.

``core``: the pure closed loop (simulator, detector, controller called in order, no ROS), with
the cell's node-parameter overrides, and its footing metrics with ``biped-analyze``'s
definitions (:func:`biped_bringup.footing.run_footing_cell`). ``ros``: the
full ``biped-walk`` (three node processes over DDS, recorded), the same metrics from its
``--json`` (:func:`biped_bringup.footing.metrics_from_analysis`). Both take the same overrides
(:mod:`biped_bringup.sweep_axes`), so a map made with the core backend stands for the ROS
system (tests/system/test_sweep_engine.py compares their commands tick by tick).

A cell never raises for a failed run: :func:`run_cell` returns its row with ``error`` set. No
rclpy import.
"""

from __future__ import annotations

import ctypes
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

from biped_common.cli import EXIT_INCOMPLETE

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
    the cell's draw key (:func:`biped_bringup.sweep_spec.draw_key`): the same cell draws the
    same numbers on any worker, in any order, with any code version and backend."""
    h = hashlib.sha256(f'{int(sweep_seed)}:{key}'.encode()).digest()
    return int.from_bytes(h[:4], 'little')


# --------------------------------------------------------------------------- core backend
def resolve(overrides: dict[str, dict[str, Any]], scenario: str, seed: int
            ) -> tuple[str, dict[str, dict[str, Any]]]:
    """``(mode, per-node parameters)`` of a cell: the overrides' controller mode taken out,
    the ``footing`` pseudo-node turned into the ground it means and ``seed`` into
    ``sensor.seed`` (:func:`biped_bringup.footing.cell_parameters`): what both backends run."""
    from biped_bringup.footing import cell_parameters
    nodes = {node: dict(params) for node, params in overrides.items()}
    mode = nodes.get('biped_impedance_controller', {}).pop('mode', 'impedance')
    _scenario, mode, nodes = cell_parameters(nodes, scenario, mode, int(seed))
    return mode, nodes


def run_core(overrides: dict[str, dict[str, Any]], scenario: str, duration: float,
             seed: int) -> dict[str, Any]:
    """One cell on the pure closed loop (:func:`biped_bringup.footing.run_footing_cell`): its
    footing metrics (``biped-analyze``'s definitions) plus ``wall_s`` and
    ``real_time_factor``. ``seed`` seeds the sensor noise."""
    from biped_bringup.footing import run_footing_cell
    nodes = {node: dict(params) for node, params in overrides.items()}
    mode = nodes.get('biped_impedance_controller', {}).pop('mode', 'impedance')
    t0 = time.perf_counter()
    metrics = run_footing_cell(nodes, scenario, mode, float(duration), int(seed))
    wall = time.perf_counter() - t0
    metrics.update(wall_s=round(wall, 2), real_time_factor=round(duration / wall, 3))
    return metrics


def core_commands(overrides: dict[str, dict[str, Any]], scenario: str, duration: float,
                  seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The core backend's run of a cell as ``(t (n,) [s], tau (n, 6) [N m])``: the commands
    the ros backend's bag must hold (the equivalence test)."""
    from biped_bringup.core_loop import run_core_loop
    from biped_bringup.scenarios import get_scenario
    mode, nodes = resolve(overrides, scenario, seed)
    log, _ = run_core_loop(get_scenario(scenario), mode, float(duration), overrides=nodes)
    return np.asarray(log.t), np.asarray(log.tau)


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
    controller, nodes = resolve(spec['overrides'], spec['scenario'], spec.get('seed', 0))
    exe = Path(sys.executable).parent / 'biped-walk'
    argv = [str(exe), '--scenario', spec['scenario'], '--controller', controller,
            '--duration', repr(float(spec['duration_s'])), '--bag', str(bag), '--json',
            '--quiet']
    cpu = spec.get('cpu')
    if cpu is not None:
        argv += ['--cpus', str(cpu)]
    elif not spec.get('alone', False):
        argv += ['--placement', 'none']
    for s in [*overrides_as_sets(nodes), *spec.get('extra_sets', ())]:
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
    if proc.returncode not in (0, EXIT_INCOMPLETE):   # 3: the metrics of an incomplete bag
        tail = log.read_text(errors='replace').strip().splitlines()[-1:]
        raise RuntimeError(f'biped-walk exit {proc.returncode}: {" ".join(tail)}')
    try:
        analysis = json.loads(proc.stdout)
    except ValueError:
        raise RuntimeError('biped-walk printed no JSON metrics') from None
    (cell_dir / 'metrics.json').write_text(json.dumps(analysis, indent=1) + '\n')
    from biped_bringup.footing import metrics_from_analysis
    metrics = metrics_from_analysis(analysis)
    metrics.update({k: analysis.get(k) for k in ('recorder_missed', 'wall_s',
                                                 'real_time_factor', 'bag')})
    metrics.update(complete=analysis.get('complete', True),
                   warnings=list(analysis.get('warnings') or []))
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
