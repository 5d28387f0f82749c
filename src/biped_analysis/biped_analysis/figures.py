"""The paper's figures (Section 4, Figs. 3-6) drawn from arrays: no bag reading, no ROS.

:class:`RunSeries` holds one recorded walk as plain arrays (``biped_analysis.plot`` fills it from a
bag); every ``figure_*`` function turns it into a :class:`matplotlib.figure.Figure` built without
pyplot, so nothing here needs a display (the Agg canvas renders it on ``savefig``).

Figures and what they show (SI units on every axis; times in s, heights in mm, forces in N):

* :func:`figure_foot_heights` -- Fig. 3, vertical motion of both feet (sole-centre height z_c
  from the kinematics of the recorded joint states and base pose) with gait phases and strikes.
* :func:`figure_impact` -- Fig. 4 (impedance) / Fig. 5 (computed torque): close view of one
  strike during weight acceptance, heel and toe heights above the ground and pad forces.
* :func:`figure_uneven_walk` -- Fig. 6, walk over the stepped ground: foot heights with the
  ground height under each foot, and the sole paths in the sagittal plane over the profile.
* :func:`figure_strike_forces` -- vertical pad forces (heel, toe, total: Eq. 2) around every
  strike.
* :func:`figure_compare` -- two runs side by side at the same strike, plus peak forces.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from biped_analysis.strikes import wa_end

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn: markers_node needs none
    from matplotlib.figure import Figure

#: gait phases as published on /gait_phase, in code order (code = index, -1 = unknown)
PHASES: tuple[str, ...] = ('swing', 'weight_acceptance', 'single_support')
PHASE_COLORS = {'swing': '#ffffff', 'weight_acceptance': '#f4a259', 'single_support': '#8cb8e0'}
PHASE_LABELS = {'swing': 'swing', 'weight_acceptance': 'weight acceptance',
                'single_support': 'single support'}
LEGS: tuple[str, ...] = ('left', 'right')
LEG_COLORS = {'left': '#1f5fa8', 'right': '#c0392b'}
#: contact points in /foot_contacts order and their leg / part
POINTS: tuple[str, ...] = ('l_heel', 'l_toe', 'r_heel', 'r_toe')
MM_PER_M = 1000.0


@dataclass(frozen=True)
class Strike:
    """One heel strike reported on /heel_strike."""

    leg: str          #: 'left' or 'right'
    t: float          #: time of the strike [s]
    load_n: float     #: foot load when it was confirmed [N]
    #: False if its window overlaps a gap or the end of the bag (biped-analyze's rule)
    complete: bool = True
    incomplete: str = ''   #: why not complete


@dataclass(frozen=True, eq=False)
class RunSeries:
    """One recorded walk as arrays (time stamps in s of simulation time).

    Attributes
    ----------
    t : ndarray (N,)
        Stamps of the states (joint states paired with odometry by stamp).
    q : ndarray (N, 9)
        Generalized coordinates ``[x_b, z_b, theta_b, 6 joints]`` [m, rad].
    points : dict of str -> ndarray (N, 2)
        World ``(x, z)`` [m] of hip, base_top, knees, ankles, heels, toes, soles (the names of
        ``BipedModel.joint_positions``, e.g. ``l_heel``), one row per state.
    t_contact : ndarray (M,)
        Stamps of /foot_contacts.
    compression, force : ndarray (M, 4)
        Pad compression p [m] and vertical pad force f_v,i [N] (Eq. 1) of l_heel, l_toe, r_heel,
        r_toe.
    t_phase : ndarray (P,)
        Stamps of /gait_phase.
    phase : ndarray (P, 2) of int
        Phase code (index in :data:`PHASES`, -1 unknown) of the left and right leg.
    strikes : tuple of Strike
        Heel strikes in time order.
    ground_steps : tuple of (x_start [m], height [m])
        Piecewise-constant ground (0 before the first step).
    pad_thickness_m : float
        Undeformed pad thickness t_pad: a sole point touches the ground below this height.
    fall_time_s : float or None
        When the robot fell (hip too low or base pitched over), if it did.
    gaps : tuple of (t_from [s], t_to [s])
        Time ranges in which the bag lacks messages of a topic read (shaded on time axes).
    complete : bool
        False if the bag lacks data the figures need (a topic recomputed, gaps, a cut-off end).
    """

    t: np.ndarray
    q: np.ndarray
    points: dict[str, np.ndarray]
    t_contact: np.ndarray
    compression: np.ndarray
    force: np.ndarray
    t_phase: np.ndarray
    phase: np.ndarray
    strikes: tuple[Strike, ...] = ()
    ground_steps: tuple[tuple[float, float], ...] = ()
    pad_thickness_m: float = 0.01
    fall_time_s: float | None = None
    scenario: str = ''
    controller: str = ''
    name: str = ''
    gaps: tuple[tuple[float, float], ...] = ()
    complete: bool = True

    @property
    def label(self) -> str:
        """``scenario / controller`` (or the bag name)."""
        if self.scenario or self.controller:
            return f'{self.scenario or "?"} / {self.controller or "?"}'
        return self.name or 'run'

    def height_above_ground(self, point: str) -> np.ndarray:
        """Height [m] of a kinematic point above the ground directly below it, shape (N,)."""
        xz = self.points[point]
        return xz[:, 1] - ground_height(self.ground_steps, xz[:, 0])


# ------------------------------------------------------------------ pure helpers


def ground_height(steps: Sequence[tuple[float, float]], x: np.ndarray | float) -> np.ndarray:
    """Height [m] of the piecewise-constant ground at ``x`` [m] (same rule as GroundProfile)."""
    x = np.asarray(x, dtype=float)
    if not steps:
        return np.zeros_like(x)
    starts = np.array([s[0] for s in steps])
    heights = np.concatenate([[0.0], [s[1] for s in steps]])
    return heights[np.searchsorted(starts, x, side='right')]


def ground_polyline(steps: Sequence[tuple[float, float]], x_min: float, x_max: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Corner points ``(x, z)`` [m] of the ground profile between ``x_min`` and ``x_max``.

    Each step edge appears twice (old height, new height) so a line through the points draws
    vertical risers.
    """
    xs, zs = [x_min], [float(ground_height(steps, x_min))]
    for x0, _z in steps:
        if x_min < x0 < x_max:
            xs += [x0, x0]
            zs += [zs[-1], float(ground_height(steps, x0))]
    xs.append(x_max)
    zs.append(float(ground_height(steps, x_max)))
    return np.array(xs), np.array(zs)


def phase_code(name: str) -> int:
    """Index of a phase name in :data:`PHASES`, -1 if unknown."""
    try:
        return PHASES.index(name)
    except ValueError:
        return -1


def phase_intervals(t: np.ndarray, codes: np.ndarray) -> list[tuple[float, float, int]]:
    """Runs of constant phase: ``[(t_start, t_end, code), ...]`` [s].

    A run ends where the next one starts (the last one at the last stamp), so the intervals
    tile ``[t[0], t[-1]]`` without gaps.
    """
    t = np.asarray(t, dtype=float)
    codes = np.asarray(codes)
    if len(t) == 0:
        return []
    change = np.flatnonzero(codes[1:] != codes[:-1]) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(t) - 1]])
    return [(float(t[s]), float(t[e]), int(codes[s])) for s, e in zip(starts, ends)]


def window_mask(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Boolean mask of ``t0 <= t <= t1``."""
    return (t >= t0) & (t <= t1)


class _PhaseNames:
    """``run.phase`` (codes) as the (left, right) phase names :mod:`biped_analysis.strikes`
    reads, one sample at a time (it reads a few after each strike)."""

    def __init__(self, codes: np.ndarray) -> None:
        self.codes = codes

    def __len__(self) -> int:
        return len(self.codes)

    def __getitem__(self, i: int) -> tuple[str, str]:
        left, right = (PHASES[c] if c >= 0 else '' for c in self.codes[i])
        return left, right


def weight_acceptance_end(run: RunSeries, strike: Strike) -> float:
    """End [s] of the weight acceptance that ``strike`` starts, by biped-analyze's rule
    (:func:`biped_analysis.strikes.wa_end`: where /gait_phase takes the leg out of weight
    acceptance, unless that is a bounce of the supporting foot; at most 0.3 s)."""
    series = {'phase_t': run.t_phase, 'phase': _PhaseNames(run.phase),
              'contacts_t': run.t_contact, 'compression': run.compression, 'force': run.force}
    return wa_end(series, strike.leg, strike.t)


def _acceptance_window(run: RunSeries, strike: Strike) -> np.ndarray:
    return (run.t_contact >= strike.t) & (run.t_contact < weight_acceptance_end(run, strike))


def peak_load(run: RunSeries, strike: Strike) -> float:
    """Peak vertical load f_v [N] (heel + toe, Eq. 2) of the striking foot during the weight
    acceptance the strike starts."""
    k = LEGS.index(strike.leg)
    w = _acceptance_window(run, strike)
    load = run.force[w, 2 * k] + run.force[w, 2 * k + 1]
    return float(load.max()) if load.size else 0.0


def strike_peak_forces(run: RunSeries) -> list[float]:
    """:func:`peak_load` of every strike [N]."""
    return [peak_load(run, s) for s in run.strikes]


def count_liftoffs(run: RunSeries, strike: Strike) -> int:
    """Contact losses (both pad points of the foot free again) of the striking foot during its
    weight acceptance: every bounce counts."""
    k = LEGS.index(strike.leg)
    w = _acceptance_window(run, strike)
    touching = run.compression[w, 2 * k:2 * k + 2].max(axis=1) > 0.0
    return int(np.sum(touching[:-1] & ~touching[1:])) if touching.size > 1 else 0


# ------------------------------------------------------------------ drawing helpers


def _phase_strip(ax: Any, run: RunSeries, t0: float | None = None,
                 t1: float | None = None) -> None:
    """Two rows (left, right) of colored bars: the gait phase of each leg over time."""
    for row, leg in enumerate(LEGS):
        for a, b, code in phase_intervals(run.t_phase, run.phase[:, row]):
            if code < 0 or (t1 is not None and a > t1) or (t0 is not None and b < t0):
                continue
            name = PHASES[code]
            ax.broken_barh([(a, max(b - a, 1e-9))], (1 - row - 0.4, 0.8),
                           facecolors=PHASE_COLORS[name], edgecolor='0.6', linewidth=0.3)
    ax.set_yticks([1, 0], ['left', 'right'])
    ax.set_ylim(-0.6, 1.6)
    ax.set_ylabel('phase')
    ax.grid(False)


def _phase_legend(fig: Figure) -> None:
    handles = [_patch(PHASE_COLORS[p], PHASE_LABELS[p]) for p in PHASES]
    fig.legend(handles=handles, loc='outside lower center', ncol=4, fontsize=7,
               title='gait phase (/gait_phase); light background: weight acceptance of the '
                     'leg of that colour', title_fontsize=7)


def _patch(color: str, label: str) -> Any:
    from matplotlib.patches import Patch
    return Patch(facecolor=color, edgecolor='0.5', label=label)


def _shade_weight_acceptance(ax: Any, run: RunSeries, t0: float | None = None,
                             t1: float | None = None) -> None:
    """Light background spans over each leg's weight acceptance phases."""
    wa = PHASES.index('weight_acceptance')
    for row, leg in enumerate(LEGS):
        for a, b, code in phase_intervals(run.t_phase, run.phase[:, row]):
            if code != wa or (t1 is not None and a > t1) or (t0 is not None and b < t0):
                continue
            ax.axvspan(a, b, color=LEG_COLORS[leg], alpha=0.10, linewidth=0)


def _mark_strikes(ax: Any, run: RunSeries, t0: float | None = None,
                  t1: float | None = None, numbered: bool = True) -> None:
    for i, s in enumerate(run.strikes, 1):
        if (t0 is not None and s.t < t0) or (t1 is not None and s.t > t1):
            continue
        ax.axvline(s.t, color=LEG_COLORS[s.leg], linestyle=':', linewidth=0.9)
        if numbered:
            ax.annotate(f'{i}', (s.t, 1.0), xycoords=('data', 'axes fraction'),
                        xytext=(2, -10), textcoords='offset points', fontsize=7,
                        color=LEG_COLORS[s.leg])


GAP_STYLE = dict(facecolor='0.55', alpha=0.35, hatch='///', edgecolor='0.35', linewidth=0)


def _shade_gaps(ax: Any, run: RunSeries, t0: float | None = None, t1: float | None = None,
                origin: float = 0.0, scale: float = 1.0) -> None:
    """Grey hatched spans where the bag has no data (x = (t - origin) * scale)."""
    for i, (a, b) in enumerate(run.gaps):
        if (t1 is not None and a > t1) or (t0 is not None and b < t0):
            continue
        ax.axvspan((a - origin) * scale, (b - origin) * scale, **GAP_STYLE,
                   label='no data in the bag' if i == 0 else None)


def _gapped(run: RunSeries, t: np.ndarray, y: np.ndarray, origin: float = 0.0,
            scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """``t``, ``y`` (n,) with a NaN in each of the run's gaps, so that a line is not drawn
    across a time range the bag has no data for (``t`` in units of ``(t_s - origin) *
    scale``)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if not run.gaps or not len(t):
        return t, y
    mids = [(0.5 * (a + b) - origin) * scale for a, b in run.gaps]
    mids = [m for m in mids if t[0] < m < t[-1]]
    idx = np.searchsorted(t, mids)
    return np.insert(t, idx, mids), np.insert(y, idx, np.nan)


def _mark_fall(ax: Any, run: RunSeries) -> None:
    if run.fall_time_s is not None:
        ax.axvline(run.fall_time_s, color='k', linewidth=1.2)
        ax.annotate('fallen', (run.fall_time_s, 0.5), xycoords=('data', 'axes fraction'),
                    xytext=(3, 0), textcoords='offset points', fontsize=8)


def _headroom(ax: Any, fraction: float = 0.3) -> None:
    # room above the curves for the legend
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + fraction * (hi - lo))


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), dpi=100, layout='constrained')


def _pad_line(ax: Any, run: RunSeries) -> None:
    ax.axhline(run.pad_thickness_m * MM_PER_M, color='0.4', linestyle='--', linewidth=0.8,
               label=f'pad surface (t_pad = {run.pad_thickness_m * MM_PER_M:.0f} mm)')


def _nice_time_limits(run: RunSeries) -> tuple[float, float]:
    return float(run.t[0]), float(run.t[-1])


def _time_view(ax: Any, run: RunSeries, after_fall_s: float = 0.4,
               top_mm: float = 120.0) -> tuple[float, float]:
    """Time limits ``(t_start, t_end)`` [s] of a whole-walk plot: the run, or up to shortly
    after a fall with the height axis held at the footing scale (a tumbling robot flings its
    feet up by a metre, which would flatten every step into the baseline)."""
    t_lo, t_hi = _nice_time_limits(run)
    if run.fall_time_s is None:
        return t_lo, t_hi
    ax.set_ylim(-20.0, top_mm)
    return t_lo, min(t_hi, run.fall_time_s + after_fall_s)


def strikes_before_fall(run: RunSeries) -> tuple[Strike, ...]:
    """The strikes before the robot fell (all of them if it did not)."""
    if run.fall_time_s is None:
        return run.strikes
    return tuple(s for s in run.strikes if s.t < run.fall_time_s)


def select_strike(run: RunSeries, index: int) -> tuple[int, Strike]:
    """The strike number ``index`` (1-based), or the last one if there are fewer.

    Raises
    ------
    ValueError
        If the run has no strike at all or ``index`` < 1.
    """
    if index < 1:
        raise ValueError(f'strike number {index} must be >= 1')
    if not run.strikes:
        raise ValueError('the run has no heel strike')
    k = min(index, len(run.strikes))
    return k, run.strikes[k - 1]


# ------------------------------------------------------------------ figures


def figure_foot_heights(run: RunSeries, title: str | None = None) -> Figure:
    """Fig. 3: vertical motion of both feet (sole-centre height z_c [mm]) over the walk."""
    fig = _new_figure(10.0, 4.8)
    gs = fig.add_gridspec(2, 1, height_ratios=[4, 1])
    ax = fig.add_subplot(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    _shade_weight_acceptance(ax, run)
    for prefix, leg in (('l', 'left'), ('r', 'right')):
        ax.plot(*_gapped(run, run.t, run.points[f'{prefix}_sole'][:, 1] * MM_PER_M),
                color=LEG_COLORS[leg], linewidth=1.2, label=f'{leg} foot (sole centre z_c)')
    if run.ground_steps:
        for prefix, leg in (('l', 'left'), ('r', 'right')):
            g = ground_height(run.ground_steps, run.points[f'{prefix}_sole'][:, 0])
            ax.plot(*_gapped(run, run.t, g * MM_PER_M), color=LEG_COLORS[leg], linestyle='--',
                    linewidth=0.8, label=f'ground under {leg} foot')
    _pad_line(ax, run)
    _shade_gaps(ax, run)
    _shade_gaps(strip, run)
    t_lo, t_hi = _time_view(ax, run)
    _mark_strikes(ax, run, t_lo, t_hi)
    _mark_fall(ax, run)
    _headroom(ax)
    ax.set_ylabel('foot height z [mm]')
    ax.set_title(title or f'Vertical motion of the feet ({run.label})'
                 + (f' -- fell at t = {run.fall_time_s:.2f} s (shown to 0.4 s after, '
                    'z axis at footing scale)' if run.fall_time_s is not None else ''))
    ax.legend(loc='upper left', fontsize=8, ncol=2)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelbottom=False)
    _phase_strip(strip, run)
    strip.set_xlabel('time t [s]')
    strip.set_xlim(t_lo, t_hi)
    _phase_legend(fig)
    return fig


def _impact_axes(fig: Figure, spec: Any, run: RunSeries, strike_no: int, strike: Strike,
                 before_s: float, after_s: float, title: str | None,
                 ylim_force: float | None = None) -> tuple[Any, Any, Any]:
    """Heights, forces and phase strip of one strike into the sub-gridspec ``spec``."""
    gs = spec.subgridspec(3, 1, height_ratios=[3, 3, 1])
    ax_h = fig.add_subplot(gs[0])
    ax_f = fig.add_subplot(gs[1], sharex=ax_h)
    strip = fig.add_subplot(gs[2], sharex=ax_h)
    t0, t1 = strike.t - before_s, strike.t + after_s
    k = LEGS.index(strike.leg)
    other = LEGS[1 - k]
    p, po = strike.leg[0], other[0]
    w = window_mask(run.t, t0, t1)
    for ax in (ax_h, ax_f):
        _shade_weight_acceptance(ax, run, t0, t1)
    color = LEG_COLORS[strike.leg]
    ax_h.plot(*_gapped(run, run.t[w], run.height_above_ground(f'{p}_heel')[w] * MM_PER_M),
              color=color, linewidth=1.5, label=f'{strike.leg} heel')
    ax_h.plot(*_gapped(run, run.t[w], run.height_above_ground(f'{p}_toe')[w] * MM_PER_M),
              color=color, linewidth=1.2, linestyle='-.', label=f'{strike.leg} toe')
    ax_h.plot(*_gapped(run, run.t[w], run.height_above_ground(f'{po}_sole')[w] * MM_PER_M),
              color=LEG_COLORS[other], linewidth=0.8, alpha=0.7, label=f'{other} sole centre')
    _pad_line(ax_h, run)
    lo = run.pad_thickness_m * MM_PER_M
    heights = np.concatenate([line.get_ydata() for line in ax_h.get_lines()[:2]])
    if heights.size:
        # a bounce or a bottomed-out pad stays in view, a flailing fall does not squash it
        ax_h.set_ylim(min(lo - 8.0, float(np.nanmin(heights)) - 2.0),
                      max(lo + 25.0, min(float(np.nanmax(heights)) + 2.0, lo + 50.0)))
    ax_h.set_ylabel('height above\nground [mm]')
    ax_h.legend(loc='upper right', fontsize=7, ncol=2)
    wc = window_mask(run.t_contact, t0, t1)
    tc = run.t_contact[wc]
    f = run.force[wc]
    ax_f.plot(*_gapped(run, tc, f[:, 2 * k]), color=color, linewidth=1.2,
              label=f'{strike.leg} heel f_v,h')
    ax_f.plot(*_gapped(run, tc, f[:, 2 * k + 1]), color=color, linewidth=1.0, linestyle='-.',
              label=f'{strike.leg} toe f_v,t')
    ax_f.plot(*_gapped(run, tc, f[:, 2 * k] + f[:, 2 * k + 1]), color='k', linewidth=1.5,
              label=f'{strike.leg} foot f_v (Eq. 2)')
    ax_f.plot(*_gapped(run, tc, f[:, 2 * (1 - k)] + f[:, 2 * (1 - k) + 1]),
              color=LEG_COLORS[other], linewidth=0.8, alpha=0.7, label=f'{other} foot f_v')
    ax_f.set_ylabel('vertical pad\nforce [N]')
    if ylim_force is not None:
        ax_f.set_ylim(-5.0, ylim_force)
    ax_f.legend(loc='upper right', fontsize=7, ncol=2)
    if strike.complete:
        note = f'peak {peak_load(run, strike):.0f} N, liftoffs {count_liftoffs(run, strike)}'
    else:
        note = ('incomplete: the run ended during it' if 'overlaps' not in strike.incomplete
                else 'incomplete: its window overlaps missing data (hatched)')
    ax_f.annotate(note, (0.01, 0.95), xycoords='axes fraction', va='top', fontsize=8,
                  wrap=True)
    for ax in (ax_h, ax_f, strip):
        _shade_gaps(ax, run, t0, t1)
    for ax in (ax_h, ax_f):
        ax.axvline(strike.t, color=color, linestyle=':', linewidth=1.0)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelbottom=False)
        if run.fall_time_s is not None and t0 <= run.fall_time_s <= t1:
            _mark_fall(ax, run)
    _phase_strip(strip, run, t0, t1)
    strip.set_xlim(t0, t1)
    strip.set_xlabel('time t [s]')
    ax_h.set_title(title or f'Strike {strike_no} ({strike.leg} foot at t = {strike.t:.3f} s), '
                   f'{run.label}', fontsize=10)
    return ax_h, ax_f, strip


def figure_impact(run: RunSeries, strike_index: int = 2, before_s: float = 0.05,
                  after_s: float = 0.25, title: str | None = None) -> Figure:
    """Fig. 4 / Fig. 5: close view of strike ``strike_index`` (1-based) in weight acceptance.

    Heel and toe heights of the striking foot above the ground (below the dashed t_pad line the
    pad is compressed) and the vertical pad forces f_v,h, f_v,t and their sum (Eq. 2); a bounce
    shows as the heel rising above t_pad again and the force dropping to zero.
    """
    k, strike = select_strike(run, strike_index)
    fig = _new_figure(8.0, 6.4)
    _impact_axes(fig, fig.add_gridspec(1, 1)[0], run, k, strike, before_s, after_s, title)
    _phase_legend(fig)
    return fig


def figure_uneven_walk(run: RunSeries, title: str | None = None) -> Figure:
    """Fig. 6: walking on the idealised uneven surface.

    Top: sole-centre heights with the ground height under each foot; bottom: heel and toe paths
    in the sagittal plane (x, z) over the ground profile, footprints drawn at each strike.
    """
    fig = _new_figure(10.0, 7.0)
    gs = fig.add_gridspec(3, 1, height_ratios=[4, 1, 4])
    ax = fig.add_subplot(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    ax_xz = fig.add_subplot(gs[2])
    _shade_weight_acceptance(ax, run)
    for prefix, leg in (('l', 'left'), ('r', 'right')):
        sole = run.points[f'{prefix}_sole']
        ax.plot(*_gapped(run, run.t, sole[:, 1] * MM_PER_M), color=LEG_COLORS[leg], linewidth=1.2,
                label=f'{leg} foot (sole centre z_c)')
        ax.plot(*_gapped(run, run.t, ground_height(run.ground_steps, sole[:, 0]) * MM_PER_M),
                color=LEG_COLORS[leg], linestyle='--', linewidth=0.8,
                label=f'ground under {leg} foot')
    _shade_gaps(ax, run)
    _shade_gaps(strip, run)
    _mark_strikes(ax, run)
    _mark_fall(ax, run)
    _headroom(ax)
    ax.set_ylabel('foot height z [mm]')
    ax.set_title(title or f'Walking on the uneven surface ({run.label})')
    ax.legend(loc='upper left', fontsize=8, ncol=2)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelbottom=False)
    _phase_strip(strip, run)
    strip.set_xlabel('time t [s]')
    strip.set_xlim(*_nice_time_limits(run))
    _phase_legend(fig)

    xs = np.concatenate([run.points[p][:, 0] for p in ('l_heel', 'l_toe', 'r_heel', 'r_toe')])
    x_min, x_max = float(xs.min()) - 0.05, float(xs.max()) + 0.05
    gx, gz = ground_polyline(run.ground_steps, x_min, x_max)
    floor = float(gz.min()) * MM_PER_M - 15.0
    ax_xz.fill_between(gx, gz * MM_PER_M, floor, color='0.85', step=None, linewidth=0)
    ax_xz.plot(gx, gz * MM_PER_M, color='0.3', linewidth=1.5, label='ground')
    for prefix, leg in (('l', 'left'), ('r', 'right')):
        for part, style in (('heel', '-'), ('toe', ':')):
            xz = run.points[f'{prefix}_{part}']
            ax_xz.plot(xz[:, 0], xz[:, 1] * MM_PER_M, color=LEG_COLORS[leg], linestyle=style,
                       linewidth=0.9, label=f'{leg} {part} path')
    for s in run.strikes:
        # the sole as it rests at the end of the weight acceptance
        t_end = weight_acceptance_end(run, s) - 1e-3
        i = min(int(np.searchsorted(run.t, t_end)), len(run.t) - 1)
        p = s.leg[0]
        heel, toe = run.points[f'{p}_heel'][i], run.points[f'{p}_toe'][i]
        ax_xz.plot([heel[0], toe[0]], [heel[1] * MM_PER_M, toe[1] * MM_PER_M],
                   color=LEG_COLORS[s.leg], linewidth=4, alpha=0.5, solid_capstyle='butt')
    ax_xz.set_xlim(x_min, x_max)
    ax_xz.set_ylim(floor, max(float(gz.max()) * MM_PER_M + 70.0, 60.0))
    ax_xz.set_xlabel('horizontal position x [m]')
    ax_xz.set_ylabel('height z [mm]')
    ax_xz.set_title('heel and toe paths in the sagittal plane (bars: sole at weight '
                    'acceptance)', fontsize=9)
    ax_xz.legend(loc='upper left', fontsize=7, ncol=5)
    ax_xz.grid(True, alpha=0.3)
    return fig


def figure_strike_forces(run: RunSeries, before_s: float = 0.05, after_s: float = 0.3,
                         max_strikes: int = 16) -> Figure:
    """Vertical pad force of the striking foot around every strike (time relative to it)."""
    strikes = run.strikes[:max_strikes]
    n = max(len(strikes), 1)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig = _new_figure(2.6 * cols + 0.6, 2.1 * rows + 0.6)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False))
    axes = axes.ravel()
    if not strikes:
        axes[0].text(0.5, 0.5, 'no heel strike in this run', ha='center', va='center',
                     transform=axes[0].transAxes)
    peaks = strike_peak_forces(run)
    for i, (ax, s) in enumerate(zip(axes, strikes)):
        k = LEGS.index(s.leg)
        w = window_mask(run.t_contact, s.t - before_s, s.t + after_s)
        tr = (run.t_contact[w] - s.t) * MM_PER_M
        f = run.force[w]
        rel = dict(origin=s.t, scale=MM_PER_M)
        ax.plot(*_gapped(run, tr, f[:, 2 * k], **rel), color=LEG_COLORS[s.leg], linewidth=1.0,
                label='heel')
        ax.plot(*_gapped(run, tr, f[:, 2 * k + 1], **rel), color=LEG_COLORS[s.leg],
                linestyle='-.', linewidth=1.0, label='toe')
        ax.plot(*_gapped(run, tr, f[:, 2 * k] + f[:, 2 * k + 1], **rel), color='k',
                linewidth=1.3, label='foot total')
        ax.axvline(0.0, color='0.5', linestyle=':', linewidth=0.8)
        ax.axvspan(0.0, (weight_acceptance_end(run, s) - s.t) * MM_PER_M,
                   color=PHASE_COLORS['weight_acceptance'], alpha=0.25, linewidth=0)
        _shade_gaps(ax, run, s.t - before_s, s.t + after_s, s.t, MM_PER_M)
        fallen = run.fall_time_s is not None and s.t >= run.fall_time_s
        what = (f'peak {peaks[i]:.0f} N, {count_liftoffs(run, s)} liftoffs' if s.complete
                else 'incomplete')
        ax.set_title(f'#{i + 1} {s.leg}, t = {s.t:.2f} s, {what}'
                     + (' (fallen)' if fallen else ''), fontsize=7,
                     color='0.5' if fallen or not s.complete else 'k')
        ax.grid(True, alpha=0.3)
    for ax in axes[len(strikes):]:
        if strikes:
            ax.set_visible(False)
    for col in range(cols):
        # the lowest visible axes of each column carries the time labels
        last = max(r for r in range(rows) if r * cols + col < max(len(strikes), 1))
        ax = axes[last * cols + col]
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel('time after strike [ms]')
    for r in range(rows):
        axes[r * cols].set_ylabel('vertical pad force [N]')
    if strikes:   # a run without strikes has an empty panel: no curves to name
        axes[0].legend(fontsize=6, loc='upper right')
    fig.suptitle(f'Pad forces f_v,h, f_v,t (Eq. 1) and f_v (Eq. 2) at each strike '
                 f'({run.label}); shaded: weight acceptance', fontsize=10)
    return fig


def figure_compare(run_a: RunSeries, run_b: RunSeries, strike_index: int = 2,
                   before_s: float = 0.05, after_s: float = 0.25) -> Figure:
    """Two runs at the same strike, side by side (heights, forces, phases), and peak forces.

    The force axes share one scale so the impacts compare at a glance; the bottom panel shows
    the peak foot load of every strike of both runs.
    """
    fig = _new_figure(12.0, 9.0)
    gs = fig.add_gridspec(2, 2, height_ratios=[3, 1.3])
    ka, sa = select_strike(run_a, strike_index)
    kb, sb = select_strike(run_b, strike_index)
    peaks_a, peaks_b = strike_peak_forces(run_a), strike_peak_forces(run_b)
    top = 1.1 * max(peaks_a[ka - 1], peaks_b[kb - 1], 1.0)
    _impact_axes(fig, gs[0, 0], run_a, ka, sa, before_s, after_s,
                 f'{run_a.label}: strike {ka} ({sa.leg}, t = {sa.t:.3f} s)', top)
    _impact_axes(fig, gs[0, 1], run_b, kb, sb, before_s, after_s,
                 f'{run_b.label}: strike {kb} ({sb.leg}, t = {sb.t:.3f} s)', top)
    ax = fig.add_subplot(gs[1, :])
    # strikes after a fall are a robot lying on the ground, not footing (as in biped-analyze)
    notes = []
    for run in (run_a, run_b):
        dropped = len(run.strikes) - len(strikes_before_fall(run))
        if dropped:
            plural = 's' if dropped > 1 else ''
            notes.append(f'{run.label}: {dropped} strike{plural} after the fall at '
                         f't = {run.fall_time_s:.2f} s left out')
    peaks_a = peaks_a[:len(strikes_before_fall(run_a))]
    peaks_b = peaks_b[:len(strikes_before_fall(run_b))]
    # an incomplete strike (its window cut by a gap or the end) is no bar: NaN draws none
    for run, peaks in ((run_a, peaks_a), (run_b, peaks_b)):
        left_out = [i for i, s in enumerate(run.strikes[:len(peaks)], 1) if not s.complete]
        for i in left_out:
            peaks[i - 1] = float('nan')
        if left_out:
            notes.append(f"{run.label}: incomplete strike{'s' if len(left_out) > 1 else ''} "
                         f"{', '.join(map(str, left_out))} left out")
    n = max(len(peaks_a), len(peaks_b), 1)
    idx = np.arange(1, n + 1)
    width = 0.4
    ax.bar(idx[:len(peaks_a)] - width / 2, peaks_a, width, color='#4c72b0', label=run_a.label)
    ax.bar(idx[:len(peaks_b)] + width / 2, peaks_b, width, color='#dd8452', label=run_b.label)
    for run, peaks, off in ((run_a, peaks_a, -width / 2), (run_b, peaks_b, width / 2)):
        for i, (s, pk) in enumerate(zip(run.strikes, peaks), 1):
            lo = count_liftoffs(run, s) if s.complete else 0
            if lo:
                ax.annotate(f'{lo}x', (i + off, pk), xytext=(0, 2), textcoords='offset points',
                            ha='center', fontsize=7)
    if notes:
        ax.annotate('; '.join(notes), (0.99, 0.7), xycoords='axes fraction', ha='right',
                    fontsize=7, color='0.3')
    ax.set_xticks(idx)
    ax.set_xlabel('strike number')
    ax.set_ylabel('peak foot load [N]')
    ax.set_title('Peak vertical pad load during the weight acceptance of each strike '
                 '(label: number of liftoffs = bounces)', fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, axis='y', alpha=0.3)
    _phase_legend(fig)
    return fig


def save_figure(fig: Figure, path: Any, dpi: int = 110) -> None:
    """Render ``fig`` with the Agg canvas into a PNG file.

    The PNG is rendered beside ``path`` and renamed into place, so a failure (a full disk, an
    error while drawing) leaves no truncated file under the figure's name.
    """
    target = Path(path)
    tmp = target.with_name(f'.{target.name}.partial')
    try:
        fig.savefig(tmp, dpi=dpi, format='png')
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
