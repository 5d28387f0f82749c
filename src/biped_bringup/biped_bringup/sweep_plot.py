"""Plots of a sweep's summary rows (matplotlib, Agg): the overview ``sweep.png`` and 2-D maps
of one metric over two axes, one panel per combination of the other axes. No rclpy import.

A row is a summary row of :mod:`biped_bringup.sweep` (``cell``, one key per axis, the metric
columns); ``axes`` names the sweep's axes in order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

#: metric column -> (title, colour map, fixed range or None)
METRIC_STYLE: dict[str, tuple[str, str, tuple[float, float] | None]] = {
    'success': ('success (1 = walked, no fall)', 'RdYlGn', (0.0, 1.0)),
    'fallen': ('fallen (1 = fell)', 'RdYlGn_r', (0.0, 1.0)),
    'steps': ('steps (strikes before any fall)', 'viridis', None),
    'liftoffs': ('liftoffs in weight acceptance (all strikes)', 'Reds', None),
    'bounces': ('strikes that bounced (a liftoff in weight acceptance)', 'Reds', None),
    'accept_80_s': ('time to accept 80 % of the weight [s]', 'viridis', None),
    'max_liftoffs': ('most liftoffs of one strike', 'Reds', None),
    'peak_force_n': ('peak pad load in weight acceptance [N]', 'magma_r', None),
    'impact_peak_force_n': ('peak pad load in the first 30 ms [N]', 'magma_r', None),
    'clipped_fraction': ('share of commands at the torque limit', 'Oranges', (0.0, 1.0)),
    'fall_time_s': ('time of the fall [s]', 'viridis', None),
}


def _axis_text(name: str, value: Any) -> str:
    if isinstance(value, float):
        if name == 'ground_offset_m':
            return f'{value * 100:+.1f} cm'
        return f'{value:g}'
    return str(value)


def _number(value: Any) -> float:
    if value is None or value == '':
        return float('nan')
    if isinstance(value, str):
        return {'True': 1.0, 'False': 0.0}.get(value, float('nan'))
    return float(value)


def plot_summary(rows: Sequence[dict], axes: Sequence[str], path: Path) -> None:
    """Three heat maps (success, liftoffs, peak force): rows = the first half of the axes'
    combinations, columns = the rest."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    axes = list(axes)
    split = max(1, (len(axes) + 1) // 2) if len(axes) > 1 else 1
    ynames, xnames = axes[:split], axes[split:]
    ykeys = sorted({tuple(r[a] for a in ynames) for r in rows}, key=_sort_key)
    xkeys = sorted({tuple(r[a] for a in xnames) for r in rows}, key=_sort_key)
    panels = ('success', 'liftoffs', 'peak_force_n')
    fig, grid = plt.subplots(1, 3, figsize=(4.0 + 2.2 * max(len(xkeys), 1) * 3,
                                            1.6 + 0.45 * len(ykeys)), squeeze=False)
    for ax, key in zip(grid[0], panels):
        title, cmap, fixed = METRIC_STYLE[key]
        data = np.full((len(ykeys), len(xkeys)), np.nan)
        for r in rows:
            data[ykeys.index(tuple(r[a] for a in ynames)),
                 xkeys.index(tuple(r[a] for a in xnames))] = _number(r.get(key))
        finite = data[np.isfinite(data)]
        top = float(finite.max()) if len(finite) else 1.0
        vmin, vmax = fixed if fixed else (0.0, max(top, 1.0))
        im = ax.imshow(data, cmap=cmap, aspect='auto', vmin=vmin, vmax=vmax)
        for (i, j), v in np.ndenumerate(data):
            ax.text(j, i, '-' if np.isnan(v) else f'{v:.0f}', ha='center', va='center',
                    fontsize=8, color='black',
                    bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none', alpha=0.7))
        ax.set_xticks(range(len(xkeys)), ['\n'.join(_axis_text(n, v) for n, v in zip(xnames, k))
                                          for k in xkeys], fontsize=7)
        ax.set_yticks(range(len(ykeys)), ['\n'.join(_axis_text(n, v) for n, v in zip(ynames, k))
                                          for k in ykeys], fontsize=7)
        ax.set_xlabel(' / '.join(xnames), fontsize=8)
        ax.set_ylabel(' / '.join(ynames), fontsize=8)
        ax.set_title(title, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sort_key(key: tuple) -> tuple:
    return tuple((0, v, '') if isinstance(v, (int, float)) else (1, 0, str(v)) for v in key)


def map_facets(rows: Sequence[dict], axes: Sequence[str], x: str, y: str
               ) -> list[tuple[tuple[tuple[str, Any], ...], list[dict]]]:
    """The panels of a map: one per combination of the axes other than ``x`` and ``y`` that
    take more than one value, each with its rows (in the order of their first appearance)."""
    others = [a for a in axes if a not in (x, y) and len({repr(r[a]) for r in rows}) > 1]
    panels: dict[tuple, list[dict]] = {}
    for r in rows:
        panels.setdefault(tuple((a, r[a]) for a in others), []).append(r)
    return list(panels.items())


def plot_map(rows: Sequence[dict], axes: Sequence[str], x: str, y: str, metric: str,
             path: Path, title: str | None = None) -> None:
    """Heat map of ``metric`` over axes ``x`` (horizontal) and ``y`` (vertical), one panel per
    combination of the other varying axes (e.g. the controller), one shared colour scale.
    Cells not run or failed are grey with a cross; every cell shows its value."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    label, cmap_name, fixed = METRIC_STYLE.get(metric, (metric, 'viridis', None))
    facets = map_facets(rows, axes, x, y)
    xs = sorted({r[x] for r in rows}, key=lambda v: _sort_key((v,)))
    ys = sorted({r[y] for r in rows}, key=lambda v: _sort_key((v,)))
    values = np.array([_number(r.get(metric)) for r in rows])
    finite = values[np.isfinite(values)]
    if fixed:
        vmin, vmax = fixed
    elif len(finite):
        vmin, vmax = float(finite.min()), float(finite.max())
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
    else:
        vmin, vmax = 0.0, 1.0
    cmap = plt.get_cmap(cmap_name).with_extremes(bad='#d9d9d9')
    n = len(facets)
    cols = min(n, 4)
    nrows = int(np.ceil(n / cols))
    cell_w = 0.55 if len(xs) > 8 else 0.75
    cell_h = 0.34 if len(ys) > 8 else 0.5
    width = max(6.0, 1.6 + cols * (1.2 + cell_w * len(xs)))
    height = 1.3 + nrows * (1.0 + cell_h * len(ys))
    fig, grid = plt.subplots(nrows, cols, figsize=(width, height), squeeze=False,
                             constrained_layout=True)
    im = None
    for idx, (facet, facet_rows) in enumerate(facets):
        ax = grid[idx // cols][idx % cols]
        data = np.full((len(ys), len(xs)), np.nan)
        for r in facet_rows:
            data[ys.index(r[y]), xs.index(r[x])] = _number(r.get(metric))
        im = ax.imshow(np.ma.masked_invalid(data), cmap=cmap, vmin=vmin, vmax=vmax,
                       origin='lower', aspect='auto', interpolation='nearest')
        small = len(xs) * len(ys) <= 400
        for (i, j), v in np.ndenumerate(data):
            if np.isnan(v):
                ax.plot(j, i, marker='x', color='#7f7f7f', markersize=5)
            elif small:
                frac = (v - vmin) / (vmax - vmin) if vmax > vmin else 0.5
                rgba = cmap(min(max(frac, 0.0), 1.0))
                dark = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2] < 0.5
                ax.text(j, i, f'{v:.3g}', ha='center', va='center', fontsize=6.5,
                        color='white' if dark else 'black')
        step_x = max(1, len(xs) // 10)
        step_y = max(1, len(ys) // 12)
        ax.set_xticks(range(0, len(xs), step_x),
                      [_axis_text(x, v) for v in xs[::step_x]], fontsize=7, rotation=45,
                      ha='right')
        ax.set_yticks(range(0, len(ys), step_y), [_axis_text(y, v) for v in ys[::step_y]],
                      fontsize=7)
        ax.set_xlabel(x, fontsize=8)
        ax.set_ylabel(y, fontsize=8)
        if facet:
            ax.set_title(', '.join(f'{a} {_axis_text(a, v)}' for a, v in facet), fontsize=9)
        for spine in ax.spines.values():
            spine.set_visible(False)
    for idx in range(n, nrows * cols):
        grid[idx // cols][idx % cols].set_visible(False)
    if im is not None:
        bar = fig.colorbar(im, ax=grid.ravel().tolist(), shrink=0.85, pad=0.02)
        bar.set_label(label, fontsize=8)
        bar.ax.tick_params(labelsize=7)
    import textwrap
    heading = textwrap.wrap(title or f'{label} over {x} x {y}', int(width * 11))
    fig.suptitle('\n'.join(heading), fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


__all__ = ['METRIC_STYLE', 'map_facets', 'plot_map', 'plot_summary']
