"""The footing margins of a step map: per controller, the largest unexpected step-down and
step-up it takes with no bounce and no fall, at one touchdown speed. No rclpy import.

A cell *holds* when it has metrics, did not fall, made a strike, and no strike bounced (a
liftoff in weight acceptance, :func:`biped_analysis.strikes.summary`'s ``bounces``). The
margin is contiguous from level ground: the step-down margin is the lowest height ``h <= 0``
such that every cell from 0 down to ``h`` holds (likewise up), so an isolated lucky cell past
a failure does not count. ``None``: even level ground (0) does not hold, or the map has no
cell at 0. The same margins with bounces allowed (only no fall) are the second pair of the
table: an unmodulated foot bounces on level ground already, so only they compare it.

Rows are summary rows of :mod:`biped_bringup.sweep` (keys ``controller``, ``step_height_m``,
``touchdown_speed_m_s``, ``fallen``, ``steps``, ``bounces``, ``error``).

    python -m biped_bringup.sweep_margins docs/results/step_speed [--speed 0.25]

prints the table (markdown) from that sweep's ``summary.csv``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

DEFAULT_SPEED_M_S = 0.25   #: GaitParams.touchdown_speed_m_s


@dataclass(frozen=True)
class Margin:
    """One controller's margins [m] (``None``: none, level ground fails or is missing) and the
    first failing heights beyond them (``None``: the map's end holds)."""

    controller: str
    down_m: float | None
    up_m: float | None
    first_fail_down_m: float | None
    first_fail_up_m: float | None
    cells: int


def holds(row: dict[str, Any], allow_bounce: bool = False) -> bool:
    """A cell with metrics, no fall, a strike (``steps`` > 0: a cell that never struck shows
    nothing of its footing) and (unless ``allow_bounce``) no bounce."""
    if row.get('error') or row.get('fallen') is None or row.get('steps') == 0:
        return False
    return not bool(row['fallen']) and (allow_bounce or int(row.get('bounces') or 0) == 0)


def _walk(heights: Sequence[float], ok: dict[float, bool]) -> tuple[float | None, float | None]:
    """Last holding height from 0 along ``heights`` (sorted away from 0) and the first that
    fails."""
    last = 0.0
    for h in heights:
        if not ok[h]:
            return last, h
        last = h
    return last, None


def step_margins(rows: Sequence[dict[str, Any]], speed: float = DEFAULT_SPEED_M_S,
                 controller_axis: str = 'controller', step_axis: str = 'step_height_m',
                 speed_axis: str = 'touchdown_speed_m_s',
                 allow_bounce: bool = False) -> list[Margin]:
    """The margins of each controller (in the order of first appearance) at touchdown speed
    ``speed`` (rows without the speed axis count as that speed); ``allow_bounce``: a cell
    holds without a fall alone. ValueError when no row has that speed."""
    chosen = [r for r in rows
              if r.get(speed_axis) is None or math.isclose(float(r[speed_axis]), speed,
                                                           abs_tol=1e-9)]
    if not chosen:
        raise ValueError(f'no cell at touchdown speed {speed!r} m/s')
    by_ctl: dict[str, dict[float, bool]] = {}
    for r in chosen:
        by_ctl.setdefault(str(r[controller_axis]), {})[round(float(r[step_axis]), 9)] = holds(
            r, allow_bounce)
    out = []
    for ctl, ok in by_ctl.items():
        if not ok.get(0.0, False):
            out.append(Margin(ctl, None, None, None, None, len(ok)))
            continue
        down, fail_down = _walk(sorted((h for h in ok if h < 0), reverse=True), ok)
        up, fail_up = _walk(sorted(h for h in ok if h > 0), ok)
        out.append(Margin(ctl, down, up, fail_down, fail_up, len(ok)))
    return out


def _cm(value: float | None) -> str:
    return '–' if value is None else f'{value * 100:+.1f} cm'


def _pair(m: Margin) -> str:
    if m.down_m is None:
        return 'none (level ground fails) | none'
    return (f'{_cm(m.down_m)} (next {_cm(m.first_fail_down_m)}) | '
            f'{_cm(m.up_m)} (next {_cm(m.first_fail_up_m)})')


def margins_table(margins: Sequence[Margin], speed: float,
                  no_fall: Sequence[Margin] = ()) -> str:
    """Markdown table of :func:`step_margins` (``next``: the first failing height, '–' when
    the map's end holds), with the no-fall margins (bounces allowed) if given."""
    head = (f'| controller (touchdown {speed:g} m/s) | largest step-down, no bounce, no fall '
            '| largest step-up, no bounce, no fall |')
    rule = '|---|---|---|'
    if no_fall:
        head += ' step-down, no fall | step-up, no fall |'
        rule += '---|---|'
    lines = [head, rule]
    other = {m.controller: m for m in no_fall}
    for m in margins:
        line = f'| {m.controller} | {_pair(m)} |'
        if no_fall:
            line += f' {_pair(other[m.controller])} |'
        lines.append(line)
    return '\n'.join(lines)


def read_summary_csv(path: Path) -> list[dict[str, Any]]:
    """The rows of a sweep's ``summary.csv`` with the types :func:`step_margins` reads."""
    def num(v: str) -> float | None:
        return None if v in ('', 'None') else float(v)
    rows = []
    with open(path, newline='') as fh:
        for r in csv.DictReader(fh):
            rows.append({**r, 'step_height_m': num(r.get('step_height_m', '')),
                         'touchdown_speed_m_s': num(r.get('touchdown_speed_m_s', '')),
                         'fallen': {'True': True, 'False': False}.get(r.get('fallen', '')),
                         'steps': num(r.get('steps', '')),
                         'bounces': num(r.get('bounces', ''))})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the margins table of the step map in a sweep directory."""
    p = argparse.ArgumentParser(prog='python -m biped_bringup.sweep_margins',
                                description='footing margins of a step map (summary.csv)')
    p.add_argument('sweep', type=Path, help='sweep directory (holds summary.csv)')
    p.add_argument('--speed', type=float, default=DEFAULT_SPEED_M_S,
                   help=f'touchdown speed [m/s] (default {DEFAULT_SPEED_M_S})')
    args = p.parse_args(argv)
    try:
        rows = read_summary_csv(args.sweep / 'summary.csv')
        margins = step_margins(rows, args.speed)
        no_fall = step_margins(rows, args.speed, allow_bounce=True)
    except (OSError, ValueError, KeyError) as exc:
        print(f'sweep_margins: error: {args.sweep}: {exc}', file=sys.stderr)
        return 2
    print(margins_table(margins, args.speed, no_fall))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
