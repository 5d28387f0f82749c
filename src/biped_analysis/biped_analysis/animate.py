"""Animated GIF of a recorded walk: stick figure, ground profile, pad forces as arrows (no ROS).

The frames sample the run at ``fps / speed`` per simulated second (nearest recorded state), the
view follows the hip, and each pad point (heel, toe of both feet) carries an upward arrow of
length ``force_scale_m_per_n * f_v,i`` (Eq. 1) drawn from the point on the sole. Rendering is
matplotlib's Agg canvas with ``PillowWriter``; at the defaults (20 fps, 480 x 300 px) a 12 s walk
is about 1-2 MB.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.figure import Figure

from biped_analysis.figures import LEG_COLORS, POINTS, RunSeries, ground_polyline

#: arrow length per newton of pad force [m/N] (the standing load of ~80 N per point -> 4 cm)
DEFAULT_FORCE_SCALE_M_PER_N = 0.0005


def frame_indices(t: np.ndarray, fps: float, speed: float = 1.0,
                  max_frames: int = 600) -> np.ndarray:
    """Indices into the state stamps ``t`` [s] of the frames: one every ``speed / fps`` s of
    simulation time (nearest state), at most ``max_frames`` (then spread evenly)."""
    if not (math.isfinite(fps) and math.isfinite(speed) and fps > 0 and speed > 0):
        raise ValueError(f'fps = {fps}, speed = {speed}: both must be positive and finite')
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    # count the frames before making them: a tiny step (huge fps, tiny speed) would ask
    # np.arange for more samples than memory holds ("Maximum allowed size exceeded")
    step = speed / fps
    span = float(t[-1] - t[0])
    times = None
    if step > 0.0 and span / step < max_frames:
        times = np.arange(t[0], t[-1] + 1e-12, step)
    if times is None or len(times) > max_frames:
        times = np.linspace(t[0], t[-1], max_frames)
    idx = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    return np.unique(idx)


def _leg_chain(run: RunSeries, prefix: str, i: int) -> tuple[list[float], list[float]]:
    names = ('hip', f'{prefix}_knee', f'{prefix}_ankle', f'{prefix}_heel', f'{prefix}_toe',
             f'{prefix}_ankle')
    pts = [run.points[n][i] for n in names]
    return [p[0] for p in pts], [p[1] for p in pts]


def write_gif(run: RunSeries, path: Path | str, fps: float = 20.0, speed: float = 1.0,
              width_px: int = 440, height_px: int = 380,
              force_scale_m_per_n: float = DEFAULT_FORCE_SCALE_M_PER_N,
              view_height_m: float = 1.0) -> int:
    """Write the animation of ``run`` to ``path`` (GIF); return the number of frames."""
    idx = frame_indices(run.t, fps, speed)
    dpi = 80
    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    box = (0.12, 0.11, 0.85, 0.8)
    ax = fig.add_axes(box)
    # equal scales in x and z: the view width follows from the axes' pixel aspect
    view_width_m = view_height_m * (box[2] * width_px) / (box[3] * height_px)
    xs = np.concatenate([run.points[p][:, 0] for p in ('l_toe', 'r_toe', 'l_heel', 'r_heel')])
    gx, gz = ground_polyline(run.ground_steps, float(xs.min()) - view_width_m,
                             float(xs.max()) + view_width_m)
    ax.fill_between(gx, gz, -1.0, color='0.85', linewidth=0)
    ax.plot(gx, gz, color='0.3', linewidth=1.2)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]', fontsize=8)
    ax.set_ylabel('z [m]', fontsize=8)
    ax.tick_params(labelsize=7)
    torso, = ax.plot([], [], color='k', linewidth=3)
    legs = {p: ax.plot([], [], color=LEG_COLORS[leg], linewidth=2, marker='o', markersize=2.5)[0]
            for p, leg in (('l', 'left'), ('r', 'right'))}
    quiver = ax.quiver(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4), angles='xy',
                       scale_units='xy', scale=1.0, color='#2a9d3a', width=0.012,
                       headwidth=3.0, headlength=3.5, headaxislength=3.0)
    text = ax.text(0.02, 0.97, '', transform=ax.transAxes, va='top', fontsize=7,
                   family='monospace')
    ax.set_title(f'{run.label}\npad forces: green arrows, '
                 f'{force_scale_m_per_n * 1000 * 100:.0f} mm per 100 N', fontsize=8)
    z_low = float(np.min(gz)) - 0.06
    t_force = run.t_contact

    def draw(i: int) -> tuple:
        hip = run.points['hip'][i]
        top = run.points['base_top'][i]
        torso.set_data([hip[0], top[0]], [hip[1], top[1]])
        for p, line in legs.items():
            line.set_data(*_leg_chain(run, p, i))
        j = min(int(np.searchsorted(t_force, run.t[i])), len(t_force) - 1)
        f = run.force[j] if len(t_force) else np.zeros(4)
        base = np.array([run.points[name][i] for name in POINTS])
        quiver.set_offsets(base)
        quiver.set_UVC(np.zeros(4), np.maximum(f, 0.0) * force_scale_m_per_n)
        ax.set_xlim(hip[0] - 0.45 * view_width_m, hip[0] + 0.55 * view_width_m)
        ax.set_ylim(z_low, z_low + view_height_m)
        text.set_text(f't = {run.t[i]:5.2f} s\nheel, toe force [N]\n'
                      f'left  {f[0]:4.0f} {f[1]:4.0f}\nright {f[2]:4.0f} {f[3]:4.0f}')
        return torso, quiver, text, *legs.values()

    anim = FuncAnimation(fig, draw, frames=[int(i) for i in idx], blit=False)
    # render beside the target and rename: a failure leaves no truncated GIF behind
    path = Path(path)
    tmp = path.with_name(f'.{path.stem}.partial{path.suffix or ".gif"}')
    try:
        anim.save(str(tmp), writer=PillowWriter(fps=fps), dpi=dpi)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return len(idx)
