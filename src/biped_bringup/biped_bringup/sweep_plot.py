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


#: axis -> its label with the unit, as the figures print it
AXIS_LABEL: dict[str, str] = {
    'controller': 'controller',
    'ground_offset_m': 'ground step [cm]',
    'step_height_m': 'unexpected step height [cm] (- down, + up)',
    'step_strike': 'footfall with the step',
    'touchdown_speed_m_s': 'planned touchdown speed [m/s]',
    'pad_k_v': 'pad stiffness k_v [N/m]',
    'pad_alpha': 'pad damping alpha [s/m]',
    'pad_k_h': 'pad k_h [N/m]',
    'pad_b_h': 'pad b_h [N s/m]',
    'modulation_damping_ratio': 'modulation damping ratio zeta',
    'sensor_noise_n': 'force sensor noise sigma [N]',
    'sensor_delay_ms': 'force sensor delay [ms]',
    'base_mass_error_pct': 'model base mass error [%]',
    'ct_stance_wn': 'CT stance hip/knee natural frequency [rad/s]',
    'ct_swing_wn': 'CT swing hip/knee natural frequency [rad/s]',
}
#: the categories of a footing map: (name, colour), in code order 0, 1, 2, 3
FOOTING_CLASSES = (('walks', '#4daf4a'), ('bounces', '#ff9f1c'), ('falls', '#d7191c'),
                   ('no strike', '#80b1d3'))


def axis_label(name: str) -> str:
    """The axis' label with its unit (the axis name if unknown)."""
    return AXIS_LABEL.get(name, name)


def _axis_text(name: str, value: Any) -> str:
    if isinstance(value, float):
        if name in ('ground_offset_m', 'step_height_m'):
            return f'{value * 100:+.1f}'
        return f'{value:g}'
    return str(value)


def _number(value: Any) -> float:
    if value is None or value == '':
        return float('nan')
    if isinstance(value, str):   # a summary.csv field
        if value in ('True', 'False'):
            return 1.0 if value == 'True' else 0.0
        try:
            return float(value)
        except ValueError:
            return float('nan')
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
        # a text box per cell costs seconds per hundred cells: big grids get plain text
        boxed = data.size <= 150
        for (i, j), v in np.ndenumerate(data):
            ax.text(j, i, '-' if np.isnan(v) else f'{v:.0f}', ha='center', va='center',
                    fontsize=8 if boxed else 6, color='black',
                    bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none', alpha=0.7)
                    if boxed else None)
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
        ax.set_xlabel(axis_label(x), fontsize=8)
        ax.set_ylabel(axis_label(y), fontsize=8)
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
    heading = textwrap.wrap(title or f'{label} over {axis_label(x)} x {axis_label(y)}',
                            int(width * 11))
    fig.suptitle('\n'.join(heading), fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def footing_class(row: dict[str, Any]) -> float:
    """0 walks (no fall, a strike, none bounced), 1 bounces (no fall), 2 falls, 3 no strike
    (no fall, but not one strike to judge the footing by: ``steps`` 0); NaN: no result."""
    if row.get('error') or row.get('fallen') in (None, ''):
        return float('nan')
    if _number(row.get('fallen')) == 1.0:
        return 2.0
    if _number(row.get('steps')) == 0.0:
        return 3.0
    return 1.0 if _number(row.get('bounces')) > 0 else 0.0


def _facet_title(facet: tuple) -> str:
    return ', '.join(str(v) if a == 'controller' else f'{axis_label(a)} {_axis_text(a, v)}'
                     for a, v in facet)


def plot_footing_map(rows: Sequence[dict], axes: Sequence[str], x: str, y: str, path: Path,
                     title: str | None = None, text: str = 'peak_force_n') -> None:
    """Categorical map over axes ``x`` and ``y``: each cell walks (no fall, no bounce),
    bounces (a strike lifted off in weight acceptance, no fall), falls, or has no strike (no
    fall, no strike either: nothing to judge), coloured by
    :data:`FOOTING_CLASSES`, with the ``text`` metric (default the peak pad load [N]) printed
    in it; one panel per combination of the other varying axes (e.g. per controller). Cells
    without a result are grey with a cross."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    facets = map_facets(rows, axes, x, y)
    xs = sorted({r[x] for r in rows}, key=lambda v: _sort_key((v,)))
    ys = sorted({r[y] for r in rows}, key=lambda v: _sort_key((v,)))
    cmap = ListedColormap([c for _, c in FOOTING_CLASSES]).with_extremes(bad='#d9d9d9')
    norm = BoundaryNorm(np.arange(len(FOOTING_CLASSES) + 1) - 0.5, cmap.N)
    n = len(facets)
    cols = min(n, 2 if len(xs) > 8 else 4)   # wide panels two to a row
    nrows = int(np.ceil(n / cols))
    width = max(6.0, 1.0 + cols * (1.3 + 0.45 * len(xs)))
    height = 1.6 + nrows * (1.2 + 0.4 * len(ys))
    fig, grid = plt.subplots(nrows, cols, figsize=(width, height), squeeze=False,
                             constrained_layout=True)
    for idx, (facet, facet_rows) in enumerate(facets):
        ax = grid[idx // cols][idx % cols]
        data = np.full((len(ys), len(xs)), np.nan)
        label = np.full((len(ys), len(xs)), np.nan)
        for r in facet_rows:
            i, j = ys.index(r[y]), xs.index(r[x])
            data[i, j] = footing_class(r)
            label[i, j] = _number(r.get(text))
        ax.imshow(np.ma.masked_invalid(data), cmap=cmap, norm=norm, origin='lower',
                  aspect='auto', interpolation='nearest')
        for (i, j), v in np.ndenumerate(data):
            if np.isnan(v):
                ax.plot(j, i, marker='x', color='#7f7f7f', markersize=5)
            elif np.isfinite(label[i, j]):
                ax.text(j, i, f'{label[i, j]:.0f}', ha='center', va='center',
                        fontsize=6 if len(xs) > 12 else 7,
                        color='white' if v == 2.0 else 'black')
        ax.set_xticks(range(len(xs)), [_axis_text(x, v) for v in xs], fontsize=7,
                      rotation=90 if len(xs) > 8 else 0)
        ax.set_yticks(range(len(ys)), [_axis_text(y, v) for v in ys], fontsize=7)
        ax.set_xlabel(axis_label(x), fontsize=8)
        ax.set_ylabel(axis_label(y), fontsize=8)
        if facet:
            ax.set_title(_facet_title(facet), fontsize=9)
    for idx in range(n, nrows * cols):
        grid[idx // cols][idx % cols].set_visible(False)
    text_label = METRIC_STYLE.get(text, (text,))[0]
    handles = [Patch(color=c, label=name) for name, c in FOOTING_CLASSES]
    handles.append(Patch(color='#d9d9d9', label='no result'))
    fig.legend(handles=handles, loc='outside lower center', ncol=len(handles), fontsize=8,
               title=f'cell text: {text_label}', title_fontsize=8, frameon=False)
    import textwrap
    heading = textwrap.wrap(title or f'footing over {axis_label(x)} x {axis_label(y)}',
                            int(width * 11))
    fig.suptitle('\n'.join(heading), fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


#: the panels of a curve figure (plot_curves)
CURVE_METRICS = ('liftoffs', 'peak_force_n', 'accept_80_s')


def plot_curves(rows: Sequence[dict], axes: Sequence[str], x: str, path: Path,
                metrics: Sequence[str] = CURVE_METRICS, title: str | None = None) -> None:
    """1-D curves of ``metrics`` (one panel each) over axis ``x``, one line per combination
    of the other varying axes (e.g. per controller); a cell that fell is a red ring around
    its point; log x when ``x`` is positive and spans a factor >= 20."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    facets = map_facets(rows, axes, x, x)
    fig, grid = plt.subplots(1, len(metrics), figsize=(1.5 + 3.6 * len(metrics), 3.6),
                             squeeze=False, constrained_layout=True)
    xs_all = [float(r[x]) for r in rows]
    log = min(xs_all) > 0 and max(xs_all) >= 20 * min(xs_all)
    scale = 100.0 if x in ('ground_offset_m', 'step_height_m') else 1.0   # m -> cm
    for ax, metric in zip(grid[0], metrics):
        for facet, facet_rows in facets:
            pts = sorted(facet_rows, key=lambda r: float(r[x]))
            xv = np.array([float(r[x]) * scale for r in pts])
            yv = np.array([_number(r.get(metric)) for r in pts])
            (line,) = ax.plot(xv, yv, marker='o', markersize=4,
                              label=_facet_title(facet) or None)
            fell = np.array([_number(r.get('fallen')) == 1.0 for r in pts])
            if fell.any():
                ax.plot(xv[fell], yv[fell], linestyle='none', marker='o', markersize=9,
                        markerfacecolor='none', markeredgecolor='#d7191c')
        if log:
            ax.set_xscale('log')
        ax.set_xlabel(axis_label(x), fontsize=8)
        ax.set_ylabel(METRIC_STYLE.get(metric, (metric,))[0], fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    if any(f for f, _ in facets):
        grid[0][0].legend(fontsize=7)
    fig.suptitle(title or f'footing over {axis_label(x)} (red ring: the cell fell)',
                 fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


__all__ = ['AXIS_LABEL', 'CURVE_METRICS', 'FOOTING_CLASSES', 'METRIC_STYLE', 'axis_label',
           'footing_class', 'map_facets', 'plot_curves', 'plot_footing_map', 'plot_map',
           'plot_summary']
