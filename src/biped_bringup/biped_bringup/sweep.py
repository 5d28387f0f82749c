"""``biped-sweep``: a grid of walks (any axes of :mod:`biped_bringup.sweep_axes`: controller,
ground step, pad k_v and alpha, ...) run on Dask distributed, a result store, a summary table
and plots.

Each cell is an independent run with the cell's node-parameter overrides, by one of two
backends: ``--backend core`` (default) runs the pure closed loop (simulator, gait-phase
detector and controller called in order, no ROS; 4.6-6.6x the cells per minute),
``--backend ros`` the full ``biped-walk`` (three node processes on their own DDS domain,
lockstep, recorded to ``OUT/cells/<cell>/bag``). Both give the same commands to 1e-9 N m
(tested), so a map made with the core backend stands for the ROS system. The cells run on a
``distributed.LocalCluster`` of ``--workers`` processes (one thread each), or on an existing
Dask cluster with ``--scheduler tcp://HOST:8786`` (docs/sweeps.md); a cell whose worker dies is
run again on another.

Axes come from the options ``--controllers``, ``--ground-offsets`` (one step of the ground,
``offset`` metres high, at ``--step-x``: by default midway in the gap between the soles of the
first and second footholds), ``--pad-k-v``, ``--pad-alpha``, or from a YAML spec (``--spec``,
see :mod:`biped_bringup.sweep_spec`). Without ``--spec`` the four options are the axes, with
their defaults; with it, the spec's axes, and each of these options given replaces its axis.

Outputs in ``OUT``: ``results.jsonl`` (the result store: one JSON row per cell, written as the
cell ends: parameters, metrics, seed, backend, code version, error; ``--resume`` skips the
cells it holds), ``summary.csv`` and ``summary.md`` (one row per cell: success, steps,
liftoffs during weight acceptance, peak pad force, share of commands clipped at the torque
limit, messages the recorder missed (ros backend; 0 for a complete bag), wall time),
``sweep.json`` (the same plus the sweep's settings and wall time), ``sweep.png`` (success,
liftoffs, peak force per cell) and, per ``--plot-map X Y METRIC``, ``map_METRIC_X_Y.png``.

Example::

    biped-sweep --scenario uneven --controllers impedance computed_torque \\
        --ground-offsets -0.01 0.0 0.01 --pad-k-v 20000 40000 --pad-alpha 0.5 \\
        --duration 4 --workers 2 --out sweeps/demo --plot-map ground_offset_m pad_k_v liftoffs
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from biped_common.cli import description, dir_location_error, finite_float
from biped_bringup.scenarios import SCENARIOS, get_scenario
from biped_bringup.sweep_axes import AXES, LEGACY_AXES
from biped_bringup.sweep_spec import (
    BACKENDS, CellSpec, Spec, SpecError, build_axes, grid, load_spec_file,
)
from biped_bringup.footing import CONTROLLERS
from biped_bringup.sweep_store import ResultStore
from biped_model.params import RobotParams

#: summary columns after the cell name and the axes
METRIC_COLUMNS = ('success', 'fallen', 'steps', 'liftoffs', 'max_liftoffs', 'peak_force_n',
                  'impact_peak_force_n', 'clipped_fraction', 'recorder_missed', 'wall_s', 'rtf',
                  'fall_time_s', 'bounces', 'accept_80_s', 'backend')
#: the summary columns of a sweep over the four option axes (earlier sweeps' columns first)
COLUMNS = ('cell', *LEGACY_AXES, *METRIC_COLUMNS, 'error')
#: metrics a map can show
MAP_METRICS = ('success', 'fallen', 'steps', 'liftoffs', 'bounces', 'max_liftoffs',
               'peak_force_n', 'impact_peak_force_n', 'accept_80_s', 'clipped_fraction',
               'fall_time_s')
#: the legacy options' defaults (the axes of a sweep without --spec)
OPTION_DEFAULTS = {'controller': ['impedance', 'computed_torque'], 'ground_offset_m': [0.0],
                   'pad_k_v': [20000.0], 'pad_alpha': [0.5]}
OPTION_OF_AXIS = {'controller': '--controllers', 'ground_offset_m': '--ground-offsets',
                  'pad_k_v': '--pad-k-v', 'pad_alpha': '--pad-alpha'}


def default_step_x(scenario: str) -> float:
    """Ground edge [m] in the middle of the gap between the first and second footholds."""
    gait = get_scenario(scenario).gait
    half = 0.5 * RobotParams().foot_length
    spacing = gait.first_step_length_m
    return spacing + half + 0.5 * (spacing - 2.0 * half)


def summarize_row(row: dict[str, Any], axes: Sequence[str]) -> dict[str, Any]:
    """One summary row (``cell``, the axes, :data:`METRIC_COLUMNS`, ``error``) from a result
    store row; the metrics are :data:`biped_bringup.footing.METRIC_KEYS` (strikes before any
    fall only)."""
    out: dict[str, Any] = {'cell': row['cell'], **{a: row['axes'].get(a) for a in axes},
                           'key': row['key'], 'backend': row.get('backend')}
    metrics = row.get('metrics')
    if not metrics:
        out.update({k: None for k in METRIC_COLUMNS if k != 'backend'})
        out.update(success=False, steps=0, error=row.get('error') or 'no metrics')
        return out
    strikes = metrics.get('strikes') or []
    # a strike cut by the end of the run or by a gap in the bag is no footing figure
    lift = [int(s['liftoffs']) for s in strikes
            if s.get('complete', True) and s.get('liftoffs') is not None]
    fallen = metrics.get('fallen', False)   # None: unknown (an incomplete bag)
    peak, impact = metrics.get('max_peak_force_n'), metrics.get('max_impact_peak_force_n')
    error = row.get('error') or ''
    if not error and metrics.get('complete') is False:
        error = 'incomplete bag: ' + '; '.join(metrics.get('warnings') or [])[:300]
    out.update(success=fallen is False and len(strikes) > 0, fallen=fallen,
               steps=int(metrics.get('steps', 0)), liftoffs=metrics.get('liftoffs', sum(lift)),
               max_liftoffs=max(lift) if lift else 0,
               peak_force_n=None if peak is None else round(float(peak), 2),
               impact_peak_force_n=None if impact is None else round(float(impact), 2),
               clipped_fraction=metrics.get('torque_at_limit_fraction'),
               recorder_missed=metrics.get('recorder_missed'), wall_s=metrics.get('wall_s'),
               rtf=metrics.get('real_time_factor'), fall_time_s=metrics.get('fall_time_s'),
               bounces=metrics.get('bounces'), accept_80_s=metrics.get('accept_80_s'),
               error=error)
    return out


def check_sets(cells: Sequence[CellSpec], spec: Spec) -> None:
    """ValueError naming a ``--set`` (or an axis value) that biped-walk would reject as a
    usage error, checked with biped-walk's own rules on every cell before any cell starts."""
    from biped_bringup.scenarios import scenario_params
    from biped_bringup.sweep_cell import walk_argv
    from biped_bringup.walk import WalkError, apply_sets
    for cell in cells:
        argv = walk_argv({'overrides': cell.overrides, 'scenario': spec.scenario,
                          'duration_s': spec.duration, 'extra_sets': spec.extra_sets},
                         Path('bag'))
        sets = [argv[i + 1] for i, a in enumerate(argv) if a == '--set']
        mode = argv[argv.index('--controller') + 1]
        params = scenario_params(get_scenario(spec.scenario), mode, spec.duration, 'lockstep')
        try:
            apply_sets(params, sets)
        except WalkError as err:
            raise ValueError(str(err)) from None


def check_cells(cells: Sequence[CellSpec], spec: Spec) -> None:
    """ValueError (one line) naming a parameter of some cell that the nodes and the pure loop
    would reject (a value out of a parameter's range, a step in a scenario without gaps),
    checked on every cell with the nodes' own parameter rules before any cell starts."""
    from biped_bringup.core_loop import core_setup
    from biped_bringup.sweep_cell import resolve
    from biped_common.params import ParameterError
    scenario = get_scenario(spec.scenario)
    for cell in cells:
        try:
            mode, nodes = resolve(cell.overrides, spec.scenario, 0)
            core_setup(scenario, mode, nodes)
        except (ParameterError, ValueError) as exc:
            text = str(exc).removeprefix('error: ')
            raise ValueError(f'cell {cell.name}: {text}') from None


def check_out(out: Path, cells: Sequence[CellSpec], resume: bool) -> None:
    """ValueError unless ``out`` can hold this sweep: not a file; without ``resume`` no sweep
    or cell of an earlier one in it; creatable and writable. Creates ``out``."""
    if out.exists() and not out.is_dir():
        raise ValueError(f'--out {out}: exists and is not a directory')
    if not resume:
        for name in ('sweep.json', 'results.jsonl'):
            if (out / name).exists():
                raise ValueError(f'--out {out}: holds a sweep already; choose another --out '
                                 'or --resume it')
        for cell in cells:
            if (out / 'cells' / cell.name).exists():
                raise ValueError(f'--out {out}: holds cells/{cell.name} of an earlier sweep; '
                                 'choose another --out')
    # probed by writing, not os.access (which says yes to root everywhere, /proc included)
    problem = (dir_location_error('--out', out / '.probe') if out.is_dir()
               else dir_location_error('--out', out))
    if problem:
        raise ValueError(problem)
    out.mkdir(parents=True, exist_ok=True)


class Progress:
    """The sweep's one progress line: cells done, failed, elapsed, estimated time left."""

    def __init__(self, total: int, skipped: int, quiet: bool) -> None:
        self.total, self.skipped, self.quiet = total, skipped, quiet
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self.submitted: float | None = None

    def line(self, last: str = '') -> str:
        now = time.monotonic()
        elapsed = now - self.t0
        todo = self.total - self.skipped
        running = now - (self.submitted or now)   # the cluster's start-up not counted
        left = (running / self.done * (todo - self.done)) if self.done else None
        resumed = f' ({self.skipped} from the store)' if self.skipped else ''
        eta = f'{left:.0f} s' if left is not None else '?'
        return (f'biped-sweep: cells {self.skipped + self.done}/{self.total} done{resumed}, '
                f'{self.failed} failed, elapsed {elapsed:.0f} s, left ~{eta}'
                + (f' [{last}]' if last else ''))

    def cell_done(self, row: dict[str, Any]) -> None:
        self.done += 1
        if row.get('error'):
            self.failed += 1
        if self.quiet:
            return
        if row.get('error'):
            print(f"biped-sweep: cell {row['cell']} failed: {row['error']}", file=sys.stderr,
                  flush=True)
        print(self.line(row['cell']), file=sys.stderr, flush=True)


class SweepStopped(Exception):
    """SIGINT or SIGTERM during a sweep (``args[0]``: the signal)."""


def _stop(signum: int, _frame: Any) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):   # a second signal must not cut the shutdown
        signal.signal(sig, signal.SIG_IGN)
    raise SweepStopped(signum)


def connect(scheduler: str | None, workers: int, timeout: float):
    """A Dask client: on a new LocalCluster of ``workers`` processes with one thread each, or
    on the cluster at ``scheduler`` (ConnectionError, one line, if it cannot be reached
    within ``timeout`` seconds). Returns (client, cluster or None)."""
    import dask
    from distributed import Client, LocalCluster
    dask.config.set({'distributed.comm.timeouts.connect': f'{timeout}s',
                     'distributed.scheduler.worker-ttl': None})
    if scheduler:
        try:
            return Client(scheduler, timeout=f'{timeout}s'), None
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(f'--scheduler {scheduler}: no Dask scheduler reached within '
                                  f'{timeout:g} s ({type(exc).__name__})') from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address='127.0.0.1:0', silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_sweep(cells: Sequence[CellSpec], spec: Spec, out: Path, workers: int,
              step_x: float, progress: bool = True, scheduler: str | None = None,
              resume: bool = False, retries: int = 2, pin: Sequence[int] = (),
              connect_timeout: float = 5.0, client_cluster: tuple | None = None
              ) -> dict[str, Any]:
    """Run the cells not in the store yet on Dask, each row stored as its cell ends; then
    write the summary files from the store. Returns the summary. SweepStopped on a signal
    (after the summary files of the cells done are written)."""
    from distributed import as_completed

    from biped_bringup.sweep_cell import cell_seed, code_version, run_cell
    store = ResultStore(out)
    have = store.finished() if resume else {}
    todo = [c for c in cells if c.key not in have]
    version = code_version()
    t0 = time.monotonic()
    prog = Progress(len(cells), len(cells) - len(todo), not progress)
    client, cluster = client_cluster or (None, None)
    stopped: SweepStopped | None = None
    n_workers = workers
    try:
        if todo:
            if client is None:
                client, cluster = connect(scheduler, workers, connect_timeout)
            n_workers = len(client.scheduler_info().get('workers', {})) or workers
            if pin:
                addrs = sorted(client.scheduler_info()['workers'])
                for addr, cpu in zip(addrs, pin):
                    client.run(os.sched_setaffinity, 0, {cpu}, workers=[addr])
            if progress:
                print(prog.line(), file=sys.stderr, flush=True)
            prog.submitted = time.monotonic()
            futures = []
            for cell in todo:
                payload = {'key': cell.key, 'cell': cell.name, 'axes': cell.values,
                           'overrides': cell.overrides, 'scenario': spec.scenario,
                           'duration_s': float(spec.duration), 'backend': spec.backend,
                           'seed': cell_seed(spec.seed, cell.draw), 'code_version': version,
                           'out': str(out.resolve()), 'extra_sets': list(spec.extra_sets),
                           'pin': bool(pin), 'alone': n_workers == 1}
                futures.append(client.submit(run_cell, payload, key=f'biped-cell-{cell.key}',
                                             retries=retries, pure=False))
            by_key = {f.key: c for f, c in zip(futures, todo)}
            for fut in as_completed(futures):
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 -- e.g. KilledWorker after retries
                    cell = by_key[fut.key]
                    row = {'key': cell.key, 'cell': cell.name, 'axes': cell.values,
                           'overrides': cell.overrides, 'scenario': spec.scenario,
                           'duration_s': float(spec.duration), 'backend': spec.backend,
                           'seed': cell_seed(spec.seed, cell.draw), 'code_version': version,
                           'metrics': None, 'error': f'{type(exc).__name__}: {exc}'}
                store.append(row)
                prog.cell_done(row)
    except SweepStopped as exc:
        stopped = exc
    finally:
        if client is not None and client_cluster is None:
            try:
                client.close(timeout=5)
            except Exception:  # noqa: BLE001 -- closing after a signal: best effort
                pass
            if cluster is not None:
                try:
                    cluster.close(timeout=10)
                except Exception:  # noqa: BLE001
                    pass
    have = store.finished()
    axes = list(spec.axes)
    # the summary covers every cell; one not run (the sweep was stopped) says so, but only
    # the store's rows are results (--resume runs the others)
    rows = [summarize_row(have[c.key] if c.key in have else
                          {'key': c.key, 'cell': c.name, 'axes': c.values,
                           'backend': spec.backend, 'metrics': None,
                           'error': 'not run: the sweep was stopped'}, axes)
            for c in cells if c.key in have or stopped is not None]
    summary = {'scenario': spec.scenario, 'duration_s': spec.duration, 'step_x_m': step_x,
               'backend': spec.backend, 'seed': spec.seed, 'axes': spec.axes,
               'workers': n_workers, 'scheduler': scheduler, 'pinned_cpus': list(pin) or None,
               'code_version': version, 'wall_s': round(time.monotonic() - t0, 2),
               'cells_total': len(cells), 'cells': rows}
    write_outputs(summary, out)
    if stopped is not None:
        raise stopped
    return summary


def write_outputs(summary: dict[str, Any], out: Path) -> None:
    """summary.csv, summary.md, sweep.json and sweep.png in ``out``."""
    from biped_bringup.sweep_plot import plot_summary
    rows = summary['cells']
    axes = list(summary['axes'])
    columns = ('cell', *axes, *METRIC_COLUMNS, 'error')
    with open(out / 'summary.csv', 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in columns})
    where = ('' if 'ground_offset_m' not in axes
             else f", ground step at x = {summary['step_x_m']:.3f} m")
    lines = [f"# Sweep: scenario {summary['scenario']}, {summary['duration_s']} s per cell, "
             f"backend {summary['backend']}{where}",
             '', f"{len(rows)} of {summary['cells_total']} cells, "
             + (f"{summary['workers']} worker(s), {summary['wall_s']} s wall"
                if summary['wall_s'] is not None else
                f"from the result store ({summary.get('cell_wall_s_total')} s of cell time)")
             + f", code {summary['code_version']}", '',
             '| ' + ' | '.join(columns[1:-1]) + ' |',
             '|' + '---|' * (len(columns) - 2)]
    for r in rows:
        lines.append('| ' + ' | '.join('' if r.get(k) is None else str(r.get(k))
                                       for k in columns[1:-1]) + ' |')
    failed = [r for r in rows if r.get('error')]
    if failed:
        lines += ['', 'Errors:'] + [f"- {r['cell']}: {r['error']}" for r in failed]
    (out / 'summary.md').write_text('\n'.join(lines) + '\n')
    (out / 'sweep.json').write_text(json.dumps(summary, indent=1) + '\n')
    if rows:
        plot_summary(rows, axes, out / 'sweep.png')


def _values_key(values: dict[str, Any]) -> str:
    return json.dumps(values, sort_keys=True)


def summary_from_store(cells: Sequence[CellSpec], spec: Spec, out: Path,
                       step_x: float) -> dict[str, Any]:
    """The summary of ``cells`` from the result store in ``out`` without running anything:
    each cell from the latest row with its axis values, scenario, duration and backend, of
    any code version (``--plot-only``: a store made by an earlier version of the code, whose
    keys the current code does not reproduce). Cells without a row are left out."""
    want = {_values_key(c.values): c for c in cells}
    latest: dict[str, dict[str, Any]] = {}
    for row in ResultStore(out).rows():
        if (row.get('scenario'), row.get('backend')) != (spec.scenario, spec.backend) or \
                float(row.get('duration_s', -1.0)) != float(spec.duration):
            continue
        k = _values_key(row.get('axes') or {})
        if k in want:
            latest[k] = row
    axes = list(spec.axes)
    rows = [summarize_row(latest[k], axes) for k in want if k in latest]
    versions = sorted({str(r.get('code_version')) for r in latest.values()})
    walls = [float(r['wall_s']) for r in latest.values() if r.get('wall_s') is not None]
    return {'scenario': spec.scenario, 'duration_s': spec.duration, 'step_x_m': step_x,
            'backend': spec.backend, 'seed': spec.seed, 'axes': spec.axes,
            'workers': None, 'scheduler': None, 'pinned_cpus': None,
            'code_version': ', '.join(versions), 'wall_s': None,
            'cell_wall_s_total': round(sum(walls), 1), 'cells_total': len(cells),
            'cells': rows}


def write_plots(summary: dict[str, Any], spec: Spec, out: Path,
                args: argparse.Namespace) -> list[str]:
    """The figures asked for by ``--plot-map``, ``--plot-footing``, ``--plot-curve``; their
    paths."""
    from biped_bringup.sweep_plot import plot_curves, plot_footing_map, plot_map
    rows, axes, paths = summary['cells'], list(spec.axes), []
    if not rows:
        return paths
    for x, y, metric in args.plot_map:
        path = out / f'map_{metric}_{x}_{y}.png'
        plot_map(rows, axes, x, y, metric, path)
        paths.append(path)
    for x, y in args.plot_footing:
        path = out / f'footing_{x}_{y}.png'
        plot_footing_map(rows, axes, x, y, path)
        paths.append(path)
    for x in args.plot_curve:
        path = out / f'curve_{x}.png'
        plot_curves(rows, axes, x, path)
        paths.append(path)
    return [str(p) for p in paths]


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``biped-sweep``."""
    p = argparse.ArgumentParser(prog='biped-sweep', description=description(__doc__))
    p.add_argument('--spec', type=Path, metavar='FILE',
                   help='YAML sweep spec: axes (name -> list or range), scenario, duration, '
                        f'backend, seed, step_x (docs/sweeps.md). Axes: {", ".join(AXES)}')
    p.add_argument('--scenario', choices=sorted(SCENARIOS),
                   help='gait of every cell (default uneven: its feet leave a gap for a step)')
    p.add_argument('--controllers', nargs='+', choices=tuple(CONTROLLERS),
                   help='controller axis (default impedance computed_torque; paper_literal: '
                        'impedance with only the damping ratio modulated)')
    p.add_argument('--ground-offsets', nargs='+', type=finite_float, metavar='M',
                   help='height of the ground step under the second gait [m] (default 0)')
    p.add_argument('--step-x', type=finite_float,
                   help='x of the ground step [m] (default: between the first and second '
                        'footholds)')
    p.add_argument('--pad-k-v', nargs='+', type=finite_float, metavar='N_PER_M',
                   help='pad k_v axis [N/m] (default 20000)')
    p.add_argument('--pad-alpha', nargs='+', type=finite_float, metavar='S_PER_M',
                   help='pad alpha axis [s/m] (default 0.5)')
    p.add_argument('--duration', type=finite_float, help='simulated s per cell (default 4)')
    p.add_argument('--backend', choices=BACKENDS,
                   help='core (default): the pure closed loop, no ROS; ros: the full '
                        'three-process biped-walk with its bag per cell')
    p.add_argument('--seed', type=int, help='sweep seed; each cell\'s random inputs are '
                                            'seeded from it and the cell\'s parameters, '
                                            'whatever the code version (default 0)')
    p.add_argument('--workers', type=int, default=len(os.sched_getaffinity(0)),
                   help='worker processes of the local Dask cluster (default: the CPUs this '
                        'process may use)')
    p.add_argument('--scheduler', metavar='tcp://HOST:8786',
                   help='run on this existing Dask cluster instead of a local one')
    p.add_argument('--connect-timeout', type=finite_float, default=5.0, metavar='S',
                   help='give up on --scheduler after this long (default 5 s)')
    p.add_argument('--retries', type=int, default=2,
                   help='times a cell whose task failed is tried again (default 2); a cell '
                        'whose worker died is rescheduled by Dask')
    p.add_argument('--resume', action='store_true',
                   help='continue the sweep in --out: skip the cells its results.jsonl holds')
    p.add_argument('--pin', action='store_true',
                   help='local cluster: each worker process (and its walk) on a CPU of its '
                        'own; needs --workers <= the CPUs available')
    p.add_argument('--out', type=Path, help='output directory (default sweeps/<time>)')
    p.add_argument('--set', action='append', default=[], metavar='NODE:PARAM:=VALUE',
                   help='extra biped-walk --set for every cell (ros backend)')
    p.add_argument('--plot-map', nargs=3, action='append', default=[],
                   metavar=('X', 'Y', 'METRIC'),
                   help='also write map_METRIC_X_Y.png: METRIC over axes X and Y, one panel '
                        f'per value of the other axes (metrics: {", ".join(MAP_METRICS)}); '
                        'with --resume on a finished sweep it only plots')
    p.add_argument('--plot-footing', nargs=2, action='append', default=[],
                   metavar=('X', 'Y'),
                   help='also write footing_X_Y.png: each cell walks / bounces / falls '
                        '(colour) with its peak pad load [N], over axes X and Y, one panel '
                        'per value of the other axes')
    p.add_argument('--plot-curve', action='append', default=[], metavar='X',
                   help='also write curve_X.png: liftoffs, peak pad load and time to accept '
                        '80 %% of the weight over axis X, one line per value of the other axes')
    p.add_argument('--plot-only', action='store_true',
                   help='run nothing: summary and plots from the results.jsonl in --out, '
                        'each cell of the spec from its latest row (any code version)')
    p.add_argument('--quiet', action='store_true')
    return p


def make_spec(args: argparse.Namespace) -> Spec:
    """The sweep's spec from ``--spec`` and the options (SpecError, one line)."""
    raw: dict[str, Any] = load_spec_file(args.spec) if args.spec else {}
    raw_axes = dict(raw.get('axes') or {})
    if not args.spec:
        raw_axes = {k: list(v) for k, v in OPTION_DEFAULTS.items()}
    for axis, option in zip(LEGACY_AXES, ('controllers', 'ground_offsets', 'pad_k_v',
                                          'pad_alpha')):
        given = getattr(args, option)
        if given is not None:
            seen: list[Any] = []
            for v in given:
                if v in seen:   # == also equates 0.0 and -0.0, which name different cells
                    raise SpecError(f'{OPTION_OF_AXIS[axis]}: {v!r} given twice')
                seen.append(v)
            raw_axes[axis] = list(given)
    axes = build_axes(raw_axes)

    def pick(name: str, default: Any) -> Any:
        value = getattr(args, name)
        return value if value is not None else raw.get(name, default)
    spec = Spec(axes=axes, scenario=pick('scenario', 'uneven'),
                duration=pick('duration', 4.0), backend=pick('backend', 'core'),
                seed=pick('seed', 0), step_x=pick('step_x', None), extra_sets=list(args.set))
    if spec.scenario not in SCENARIOS:
        raise SpecError(f"scenario {spec.scenario!r}: expected one of {', '.join(SCENARIOS)}")
    if spec.backend not in BACKENDS:
        raise SpecError(f"backend {spec.backend!r}: expected one of {', '.join(BACKENDS)}")
    if isinstance(spec.duration, bool) or not isinstance(spec.duration, (int, float)) or \
            not 0.0 < spec.duration <= 3600.0:
        raise SpecError(f'--duration {spec.duration}: must be in (0, 3600] s')
    if isinstance(spec.seed, bool) or not isinstance(spec.seed, int) or spec.seed < 0:
        raise SpecError(f'seed {spec.seed!r}: must be an integer >= 0')
    if spec.extra_sets and spec.backend != 'ros':
        raise SpecError('--set applies to the ros backend (biped-walk --set); with the core '
                        'backend use a spec axis')
    return spec


def _check_plot_axes(option: str, names: tuple[str, ...], spec: Spec) -> None:
    """SpecError when a plot option names something that is not an axis of ``spec``, or the
    same axis twice."""
    for name in names:
        if name not in spec.axes:
            raise SpecError(f'{option}: {name!r} is not an axis of this sweep '
                            f"({', '.join(spec.axes)})")
    if len(set(names)) < len(names):
        raise SpecError(f'{option}: two different axes needed')


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-sweep``."""
    args = build_parser().parse_args(argv)

    def usage(message: str) -> int:
        print(f'biped-sweep: error: {message}', file=sys.stderr)
        return 2
    if args.workers < 1:
        return usage(f'--workers {args.workers}: must be >= 1')
    if args.retries < 0:
        return usage(f'--retries {args.retries}: must be >= 0')
    if not 0.0 < args.connect_timeout <= 600.0:
        return usage(f'--connect-timeout {args.connect_timeout}: must be in (0, 600] s')
    cpus = sorted(os.sched_getaffinity(0))[:args.workers] if args.pin else []
    if args.pin and len(cpus) < args.workers:
        return usage(f'--pin with --workers {args.workers}: only {len(cpus)} CPU(s) '
                     f'available ({",".join(map(str, cpus))})')
    if args.pin and args.scheduler:
        return usage('--pin places the local cluster\'s workers; a --scheduler cluster '
                     'places its own')
    out = args.out or Path('sweeps') / time.strftime('%Y%m%d_%H%M%S')
    # everything checkable is checked before anything is created or started: a bad option
    # found by the first cell would leave a sweep directory of failed cells behind
    try:
        spec = make_spec(args)
        for x, y, metric in args.plot_map:
            _check_plot_axes(f'--plot-map {x} {y} {metric}', (x, y), spec)
            if metric not in MAP_METRICS:
                raise SpecError(f'--plot-map {x} {y} {metric}: unknown metric {metric!r} '
                                f"(expected one of {', '.join(MAP_METRICS)})")
        for x, y in args.plot_footing:
            _check_plot_axes(f'--plot-footing {x} {y}', (x, y), spec)
        for x in args.plot_curve:
            _check_plot_axes(f'--plot-curve {x}', (x,), spec)
        if args.plot_only and args.resume:
            raise SpecError('--plot-only runs nothing: --resume does not apply')
        if args.plot_only and not (out / 'results.jsonl').is_file():
            raise SpecError(f'--plot-only: {out / "results.jsonl"}: no result store')
        from biped_bringup.sweep_cell import code_version
        step_x = default_step_x(spec.scenario) if spec.step_x is None else float(spec.step_x)
        cells = grid(spec, step_x, code_version())
        check_cells(cells, spec)
        if spec.backend == 'ros':
            check_sets(cells, spec)
        if not args.plot_only:
            check_out(out, cells, args.resume)
    except ValueError as exc:
        return usage(str(exc))
    if args.plot_only:
        summary = summary_from_store(cells, spec, out, step_x)
        write_outputs(summary, out)
        maps = write_plots(summary, spec, out, args)
        found = len(summary['cells'])
        print(f"biped-sweep: {found}/{len(cells)} cells from {out / 'results.jsonl'} "
              f"(code {summary['code_version']}); {out / 'summary.md'}"
              + ''.join(f', {m}' for m in maps))
        return 0 if found == len(cells) else 1
    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        summary = run_sweep(cells, spec, out, args.workers, step_x, progress=not args.quiet,
                            scheduler=args.scheduler, resume=args.resume,
                            retries=args.retries, pin=cpus,
                            connect_timeout=args.connect_timeout)
    except ConnectionError as exc:
        print(f'biped-sweep: error: {exc}', file=sys.stderr)
        return 1
    except SweepStopped as exc:
        signum = exc.args[0]
        done = len(ResultStore(out).finished())
        print(f'biped-sweep: stopped ({signal.Signals(signum).name}): {done} cell(s) in '
              f"{out / 'results.jsonl'}; rerun with --resume to finish", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    maps = write_plots(summary, spec, out, args)
    ok = sum(bool(r['success']) for r in summary['cells'])
    print(f"biped-sweep: {ok}/{len(cells)} cells succeeded ({spec.backend} backend) in "
          f"{summary['wall_s']} s wall with {summary['workers']} worker(s); "
          f"{out / 'summary.md'}, {out / 'sweep.png'}" + ''.join(f', {m}' for m in maps))
    return 0 if all(not r['error'] for r in summary['cells']) else 1


if __name__ == '__main__':
    raise SystemExit(main())
