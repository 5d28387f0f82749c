"""``biped-sweep``: many walks (controller mode x ground offset x pad stiffness x pad alpha) in
parallel, one ``biped-walk`` process tree per cell, and a summary table and plot.

Every cell is an independent ``biped-walk`` run (lockstep, its own DDS domain from
:func:`biped_common.dds.allocate_domain_id`, its own bag under ``OUT/cells/<cell>/bag``), so the
cells cannot hear each other and each result is the deterministic lockstep result whatever the
number of workers. ``--workers`` walks run at a time (default: the number of cores); ``--pin``
gives each running walk a CPU of its own.

The ground offset is one step of the ground, ``offset`` metres high, at ``--step-x`` (default:
midway in the gap between the soles of the first and second footholds, so the second gait lands
on it; the gait spacing of the ``uneven`` scenario leaves that gap, the ``flat`` one does not).
Pad parameters are the simulator's ``pad.k_v`` [N/m] and ``pad.alpha`` [s/m].

Outputs in ``OUT``: ``summary.csv`` and ``summary.md`` (one row per cell: success, steps,
liftoffs during weight acceptance, peak pad force, share of commands clipped at the torque
limit, messages the recorder missed (``biped-walk``'s ``recorder_missed``: 0 for a complete
bag), wall time), ``sweep.json`` (the same plus the sweep's wall time and workers) and
``sweep.png`` (success, liftoffs, peak force per cell).

Example::

    biped-sweep --scenario uneven --controllers impedance computed_torque \\
        --ground-offsets -0.01 0.0 0.01 --pad-k-v 20000 40000 --pad-alpha 0.5 \\
        --duration 4 --workers 2 --out sweeps/demo
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

from biped_common.cli import EXIT_INCOMPLETE, description, dir_location_error, finite_float
from biped_bringup.scenarios import SCENARIOS, get_scenario
from biped_impedance_controller.controller import MODES
from biped_model.params import RobotParams

COLUMNS = ('cell', 'controller', 'ground_offset_m', 'pad_k_v', 'pad_alpha', 'success', 'fallen',
           'steps', 'liftoffs', 'max_liftoffs', 'peak_force_n', 'impact_peak_force_n',
           'clipped_fraction', 'recorder_missed', 'wall_s', 'rtf', 'error')


@dataclass(frozen=True)
class Cell:
    """One point of the sweep grid (SI units)."""

    controller: str
    ground_offset_m: float
    pad_k_v: float
    pad_alpha: float

    def __post_init__(self) -> None:
        if self.controller not in MODES:
            raise ValueError(f"controller {self.controller!r}: expected one of "
                             f"{', '.join(MODES)}")
        if not abs(self.ground_offset_m) <= 0.1:
            raise ValueError(f'ground offset {self.ground_offset_m!r} m: beyond +-0.1 m')
        if not self.pad_k_v > 0.0:
            raise ValueError(f'pad k_v {self.pad_k_v!r} N/m: must be > 0')
        if not self.pad_alpha > 0.0:
            raise ValueError(f'pad alpha {self.pad_alpha!r} s/m: must be > 0')

    @property
    def name(self) -> str:
        """Directory-safe id, e.g. ``impedance_off-0.010_kv20000_a0.50``."""
        return (f'{self.controller}_off{self.ground_offset_m:+.3f}_kv{self.pad_k_v:g}'
                f'_a{self.pad_alpha:g}')


def grid(controllers: Sequence[str], offsets: Sequence[float], k_vs: Sequence[float],
         alphas: Sequence[float]) -> list[Cell]:
    """All combinations, in the order controller, offset, k_v, alpha."""
    return [Cell(c, float(o), float(k), float(a))
            for c, o, k, a in itertools.product(controllers, offsets, k_vs, alphas)]


def check_grid(cells: Sequence[Cell], axes: dict[str, Sequence[Any]]) -> None:
    """ValueError naming a value given twice on one axis (``axes``: option -> values, in the
    order of the Cell fields), or two cells whose directory names coincide (values closer than
    the name's rounding): both would write one ``cells/<name>`` directory and one walk would
    find the other's bag."""
    for option, values in axes.items():
        seen: list[Any] = []
        for v in values:
            if v in seen:   # == also equates 0.0 and -0.0, which name different directories
                raise ValueError(f'{option}: {v!r} given twice')
            seen.append(v)
    options = dict(zip(('controller', 'ground_offset_m', 'pad_k_v', 'pad_alpha'), axes))
    names: dict[str, Cell] = {}
    for cell in cells:
        other = names.setdefault(cell.name, cell)
        if other is not cell:
            a, b = asdict(other), asdict(cell)
            clash = ', '.join(f'{options.get(k, k)} {a[k]!r} and {b[k]!r}' for k in a
                              if a[k] != b[k])
            raise ValueError(f'{clash} both name the cell directory cells/{cell.name}; '
                             'make them differ more')


def check_sets(cells: Sequence[Cell], scenario: str, duration: float, step_x: float,
               extra_sets: Sequence[str]) -> None:
    """ValueError naming a ``--set`` that biped-walk would reject as a usage error (syntax,
    unknown node, a group set as a value); checked with biped-walk's own rules on every cell's
    full set list (the sweep's pad and ground settings included) before any cell starts."""
    from biped_bringup.scenarios import scenario_params
    from biped_bringup.walk import WalkError, apply_sets
    for cell in cells:
        argv = walk_argv(cell, scenario, duration, Path('bag'), step_x, extra_sets)
        sets = [argv[i + 1] for i, a in enumerate(argv) if a == '--set']
        params = scenario_params(get_scenario(scenario), cell.controller, duration, 'lockstep')
        try:
            apply_sets(params, sets)
        except WalkError as err:
            raise ValueError(str(err)) from None


def check_out(out: Path, cells: Sequence[Cell]) -> None:
    """ValueError unless ``out`` can hold a new sweep: not a file, no sweep or cell of an
    earlier one in it (a cell's biped-walk would refuse its existing bag), and creatable and
    writable. Creates ``out`` (the one thing made before the walks)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f'--out {out}: exists and is not a directory')
    if (out / 'sweep.json').exists():
        raise ValueError(f'--out {out}: holds a sweep already; choose another --out')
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


def default_step_x(scenario: str) -> float:
    """Ground edge [m] in the middle of the gap between the first and second footholds."""
    gait = get_scenario(scenario).gait
    half = 0.5 * RobotParams().foot_length
    spacing = gait.first_step_length_m
    return spacing + half + 0.5 * (spacing - 2.0 * half)


def walk_argv(cell: Cell, scenario: str, duration: float, bag: Path, step_x: float,
              extra_sets: Sequence[str] = (), cpu: int | None = None,
              alone: bool = False) -> list[str]:
    """``biped-walk`` command line of one cell (on CPU ``cpu`` only, if given).

    ``alone``: no other walk runs beside it (one worker); otherwise the walks are not paired
    onto CPUs (``--placement none``), which would put every walk's simulator on one CPU.
    """
    exe = Path(sys.executable).parent / 'biped-walk'
    sets = [f'sim:pad.k_v:={cell.pad_k_v!r}', f'sim:pad.alpha:={cell.pad_alpha!r}',
            f'sim:ground_step_x:=[{step_x!r}]',
            f'sim:ground_step_height:=[{cell.ground_offset_m!r}]', *extra_sets]
    argv = [str(exe), '--scenario', scenario, '--controller', cell.controller,
            '--duration', repr(float(duration)), '--bag', str(bag), '--json', '--quiet']
    if cpu is not None:
        argv += ['--cpus', str(cpu)]
    elif not alone:
        argv += ['--placement', 'none']
    for s in sets:
        argv += ['--set', s]
    return argv


def summarize_metrics(cell: Cell, metrics: dict[str, Any] | None, error: str = '') -> dict:
    """One summary row from ``biped-walk --json`` metrics (None: the run failed)."""
    row: dict[str, Any] = {'cell': cell.name, **asdict(cell)}
    if metrics is None:
        row.update(success=False, fallen=None, steps=0, liftoffs=None, max_liftoffs=None,
                   peak_force_n=None, impact_peak_force_n=None, clipped_fraction=None,
                   recorder_missed=None, wall_s=None, rtf=None, error=error)
        return row
    strikes = metrics.get('strikes', [])
    # a strike cut by the end of the run or by a gap in the bag is no footing figure
    whole = [s for s in strikes if s.get('complete', True)]
    lift = [int(s['liftoffs']) for s in whole if s.get('liftoffs') is not None]
    peaks = [float(s['peak_force_n']) for s in whole if s.get('peak_force_n') is not None]
    impacts = [float(s['impact_peak_force_n']) for s in whole
               if s.get('impact_peak_force_n') is not None]
    fallen = metrics.get('fallen', False)   # None: unknown (an incomplete bag)
    if not error and not metrics.get('complete', True):
        error = 'incomplete bag: ' + '; '.join(metrics.get('warnings') or [])[:300]
    row.update(success=fallen is False and len(strikes) > 0, fallen=fallen,
               steps=int(metrics.get('steps', 0)), liftoffs=sum(lift),
               max_liftoffs=max(lift) if lift else 0,
               peak_force_n=round(max(peaks), 2) if peaks else None,
               impact_peak_force_n=round(max(impacts), 2) if impacts else None,
               clipped_fraction=metrics.get('torque_at_limit_fraction'),
               recorder_missed=metrics.get('recorder_missed'), wall_s=metrics.get('wall_s'),
               rtf=metrics.get('real_time_factor'), error=error)
    return row


class _Walks:
    """The cells' running ``biped-walk`` processes, so that a stopped sweep stops them too."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.running: set[subprocess.Popen] = set()
        self.stopped: int | None = None   # the signal that stopped the sweep

    def stop(self, signum: int, _frame: Any = None) -> None:
        """Signal handler: start no more cells, SIGTERM the running walks (each then stops
        its nodes and closes its bag)."""
        with self.lock:
            self.stopped = signum
            for proc in self.running:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGTERM)


_WALKS = _Walks()


def run_cell(cell: Cell, scenario: str, duration: float, out: Path, step_x: float,
             extra_sets: Sequence[str] = (), env: dict[str, str] | None = None,
             cpu: int | None = None, alone: bool = False) -> dict:
    """Run one cell with ``biped-walk`` (on CPU ``cpu`` only, if given; ``alone``: no other
    cell runs beside it) and return its summary row (never raises)."""
    if _WALKS.stopped is not None:
        return summarize_metrics(cell, None, 'not run: the sweep was stopped')
    cell_dir = out / 'cells' / cell.name
    cell_dir.mkdir(parents=True, exist_ok=True)
    argv = walk_argv(cell, scenario, duration, cell_dir / 'bag', step_x, extra_sets, cpu,
                     alone)
    log = cell_dir / 'walk.log'
    with open(log, 'w') as fh:
        fh.write(' '.join(argv) + '\n')
        fh.flush()
        with _WALKS.lock:
            if _WALKS.stopped is not None:
                return summarize_metrics(cell, None, 'not run: the sweep was stopped')
            proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=fh, text=True,
                                    env=env, stdin=subprocess.DEVNULL)
            _WALKS.running.add(proc)
        try:
            stdout, _ = proc.communicate()
        finally:
            with _WALKS.lock:
                _WALKS.running.discard(proc)
    if proc.returncode not in (0, EXIT_INCOMPLETE):   # 3: metrics of an incomplete bag
        tail = log.read_text(errors='replace').strip().splitlines()[-1:]
        return summarize_metrics(cell, None, f'exit {proc.returncode}: {" ".join(tail)}')
    try:
        metrics = json.loads(stdout)
    except ValueError:
        return summarize_metrics(cell, None, 'biped-walk printed no JSON metrics')
    (cell_dir / 'metrics.json').write_text(json.dumps(metrics, indent=1) + '\n')
    return summarize_metrics(cell, metrics)


def run_sweep(cells: Sequence[Cell], scenario: str, duration: float, out: Path,
              workers: int, step_x: float | None = None, extra_sets: Sequence[str] = (),
              progress: bool = True, env: dict[str, str] | None = None,
              cpus: Sequence[int] = ()) -> dict[str, Any]:
    """Run every cell (``workers`` at a time), write the summary files, return the summary.

    With ``cpus`` (at least ``workers`` of them) every running walk has a CPU of its own: a
    cell takes a free one from the pool and gives it back when it ends.
    """
    if cpus and len(cpus) < workers:
        raise ValueError(f'{workers} workers need as many CPUs, got {list(cpus)}')
    out.mkdir(parents=True, exist_ok=True)
    x = default_step_x(scenario) if step_x is None else step_x
    t0 = time.monotonic()
    rows: list[dict | None] = [None] * len(cells)
    free: queue.SimpleQueue[int] = queue.SimpleQueue()
    for cpu in cpus:
        free.put(cpu)

    def job(i: int) -> None:
        cpu = free.get() if cpus else None
        try:
            rows[i] = run_cell(cells[i], scenario, duration, out, x, extra_sets, env, cpu,
                               alone=workers == 1)
        finally:
            if cpu is not None:
                free.put(cpu)
        if progress:
            r = rows[i]
            done = sum(r is not None for r in rows)
            print(f'biped-sweep: [{done}/{len(cells)}] {r["cell"]}: '
                  f'{"ok" if r["success"] else "FAILED"} liftoffs {r["liftoffs"]} peak '
                  f'{r["peak_force_n"]} N {r["error"]}', file=sys.stderr, flush=True)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(job, range(len(cells))))
    summary = {'scenario': scenario, 'duration_s': duration, 'step_x_m': x,
               'workers': workers, 'pinned_cpus': list(cpus) or None,
               'wall_s': round(time.monotonic() - t0, 2), 'cells': rows}
    write_outputs(summary, out)
    return summary


def write_outputs(summary: dict[str, Any], out: Path) -> None:
    """summary.csv, summary.md, sweep.json and sweep.png in ``out``."""
    rows = summary['cells']
    with open(out / 'summary.csv', 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in COLUMNS})
    lines = [f"# Sweep: scenario {summary['scenario']}, {summary['duration_s']} s per cell, "
             f"ground step at x = {summary['step_x_m']:.3f} m",
             '', f"{len(rows)} cells, {summary['workers']} worker(s), "
             f"{summary['wall_s']} s wall", '',
             '| ' + ' | '.join(COLUMNS[1:-1]) + ' |',
             '|' + '---|' * (len(COLUMNS) - 2)]
    for r in rows:
        lines.append('| ' + ' | '.join('' if r.get(k) is None else str(r.get(k))
                                       for k in COLUMNS[1:-1]) + ' |')
    failed = [r for r in rows if r.get('error')]
    if failed:
        lines += ['', 'Errors:'] + [f"- {r['cell']}: {r['error']}" for r in failed]
    (out / 'summary.md').write_text('\n'.join(lines) + '\n')
    (out / 'sweep.json').write_text(json.dumps(summary, indent=1) + '\n')
    plot_summary(rows, out / 'sweep.png')


def plot_summary(rows: Sequence[dict], path: Path) -> None:
    """Three heat maps: rows = controller x ground offset, columns = (k_v, alpha)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    ykeys = sorted({(r['controller'], r['ground_offset_m']) for r in rows})
    xkeys = sorted({(r['pad_k_v'], r['pad_alpha']) for r in rows})
    panels = (('success', 'success (1 = no fall)', 'RdYlGn'),
              ('liftoffs', 'liftoffs in weight acceptance', 'Reds'),
              ('peak_force_n', 'peak pad force [N]', 'viridis'))
    fig, axes = plt.subplots(1, 3, figsize=(4.0 + 2.2 * len(xkeys) * 3,
                                            1.6 + 0.45 * len(ykeys)), squeeze=False)
    for ax, (key, title, cmap) in zip(axes[0], panels):
        data = np.full((len(ykeys), len(xkeys)), np.nan)
        for r in rows:
            v = r.get(key)
            if v is not None:
                data[ykeys.index((r['controller'], r['ground_offset_m'])),
                     xkeys.index((r['pad_k_v'], r['pad_alpha']))] = float(v)
        finite = data[np.isfinite(data)]
        top = float(finite.max()) if len(finite) else 1.0
        vmax = 1.0 if key == 'success' else max(top, 1.0)
        im = ax.imshow(data, cmap=cmap, aspect='auto', vmin=0.0, vmax=vmax)
        for (i, j), v in np.ndenumerate(data):
            ax.text(j, i, '-' if np.isnan(v) else f'{v:.0f}', ha='center', va='center',
                    fontsize=8, color='black',
                    bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none', alpha=0.7))
        ax.set_xticks(range(len(xkeys)), [f'k {k:g}\nα {a:g}' for k, a in xkeys], fontsize=7)
        ax.set_yticks(range(len(ykeys)), [f'{c}\n{o * 100:+.1f} cm' for c, o in ykeys],
                      fontsize=7)
        ax.set_title(title, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``biped-sweep``."""
    p = argparse.ArgumentParser(prog='biped-sweep', description=description(__doc__))
    p.add_argument('--scenario', default='uneven', choices=sorted(SCENARIOS),
                   help='gait of every cell (default uneven: its feet leave a gap for a step)')
    p.add_argument('--controllers', nargs='+', default=['impedance', 'computed_torque'],
                   choices=MODES)
    p.add_argument('--ground-offsets', nargs='+', type=finite_float, default=[0.0], metavar='M',
                   help='height of the ground step under the second gait [m]')
    p.add_argument('--step-x', type=finite_float,
                   help='x of the ground step [m] (default: between the first and second '
                        'footholds)')
    p.add_argument('--pad-k-v', nargs='+', type=finite_float, default=[20000.0], metavar='N_PER_M')
    p.add_argument('--pad-alpha', nargs='+', type=finite_float, default=[0.5], metavar='S_PER_M')
    p.add_argument('--duration', type=finite_float, default=4.0, help='simulated s per cell')
    p.add_argument('--workers', type=int, default=len(os.sched_getaffinity(0)),
                   help='walks at a time (default: the CPUs this process may use)')
    p.add_argument('--pin', action='store_true',
                   help='give every running walk a CPU of its own (biped-walk --cpus N): '
                        'its three nodes hand over on one core and the walks do not compete; '
                        'needs --workers <= the CPUs available')
    p.add_argument('--out', type=Path, help='output directory (default sweeps/<time>)')
    p.add_argument('--set', action='append', default=[], metavar='NODE:PARAM:=VALUE',
                   help='extra biped-walk --set for every cell')
    p.add_argument('--quiet', action='store_true')
    return p


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-sweep``."""
    args = build_parser().parse_args(argv)
    if args.workers < 1:
        print(f'biped-sweep: error: --workers {args.workers}: must be >= 1', file=sys.stderr)
        return 2
    if not 0.0 < args.duration <= 3600.0:
        print(f'biped-sweep: error: --duration {args.duration}: must be in (0, 3600] s',
              file=sys.stderr)
        return 2
    cpus = sorted(os.sched_getaffinity(0))[:args.workers] if args.pin else []
    if args.pin and len(cpus) < args.workers:
        print(f'biped-sweep: error: --pin with --workers {args.workers}: only {len(cpus)} '
              f'CPU(s) available ({",".join(map(str, cpus))})', file=sys.stderr)
        return 2
    out = args.out or Path('sweeps') / time.strftime('%Y%m%d_%H%M%S')
    # everything checkable is checked before anything is created: a bad option found by the
    # first walk would leave a sweep directory of failed cells behind
    try:
        cells = grid(args.controllers, args.ground_offsets, args.pad_k_v, args.pad_alpha)
        check_grid(cells, {'--controllers': args.controllers,
                           '--ground-offsets': args.ground_offsets,
                           '--pad-k-v': args.pad_k_v, '--pad-alpha': args.pad_alpha})
        step_x = default_step_x(args.scenario) if args.step_x is None else args.step_x
        check_sets(cells, args.scenario, args.duration, step_x, args.set)
        check_out(out, cells)
    except ValueError as exc:
        print(f'biped-sweep: error: {exc}', file=sys.stderr)
        return 2
    # Ctrl-C reaches the walks through the terminal's process group; kill/timeout send
    # SIGTERM to the sweep alone, which passes it on (the summary still covers every cell)
    _WALKS.stopped = None   # (a new sweep in this process: main may be called again)
    previous = {sig: signal.signal(sig, _WALKS.stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        summary = run_sweep(cells, args.scenario, args.duration, out, args.workers, step_x,
                            args.set, progress=not args.quiet, cpus=cpus)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    ok = sum(bool(r['success']) for r in summary['cells'])
    if _WALKS.stopped is not None:
        print(f'biped-sweep: stopped ({signal.Signals(_WALKS.stopped).name}): {ok}/'
              f"{len(cells)} cells succeeded; {out / 'summary.md'}", file=sys.stderr)
        return 128 + _WALKS.stopped
    print(f"biped-sweep: {ok}/{len(cells)} cells succeeded in {summary['wall_s']} s wall "
          f"with {args.workers} worker(s); {out / 'summary.md'}, {out / 'sweep.png'}")
    return 0 if all(not r['error'] for r in summary['cells']) else 1


if __name__ == '__main__':
    raise SystemExit(main())
