"""Robot state -> marker geometry for RViz / Foxglove (pure: no rclpy, no message classes).

The planar robot lives in the x-z plane of ``odom``; for a readable 3-D view the left leg is
drawn at ``y = +leg_offset_y_m`` and the right leg at ``-leg_offset_y_m`` (REP 103: y to the left),
the torso at y = 0. :func:`robot_markers` returns :class:`MarkerSpec` records that
``markers_node`` turns into ``visualization_msgs/Marker`` one to one:

========== ============ ===========================================================
namespace  type         content
========== ============ ===========================================================
torso      LINE_STRIP   hip axis -> top of the base link
hips       LINE_STRIP   left hip -> right hip (the shared hip axis, across y)
left_leg   LINE_STRIP   hip, knee, ankle, heel, toe, ankle (id 0) ...
right_leg  LINE_STRIP   ... the same for the right leg
feet       SPHERE_LIST  l_heel, l_toe, r_heel, r_toe; green in contact, grey free
forces     ARROW        one per pad point (ids 0-3), length = force_scale * f_v,i
                        (Eq. 1), upwards from the point; DELETE when the point is free
ground     LINE_STRIP   the ground profile with its steps, at y = 0
========== ============ ===========================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from math import isfinite
from typing import Mapping, Sequence

import numpy as np

from biped_analysis.figures import POINTS, ground_polyline

Point3 = tuple[float, float, float]
RGBA = tuple[float, float, float, float]

LEFT_RGBA: RGBA = (0.12, 0.37, 0.66, 1.0)
RIGHT_RGBA: RGBA = (0.75, 0.22, 0.17, 1.0)
TORSO_RGBA: RGBA = (0.1, 0.1, 0.1, 1.0)
CONTACT_RGBA: RGBA = (0.16, 0.62, 0.23, 1.0)
FREE_RGBA: RGBA = (0.6, 0.6, 0.6, 1.0)
FORCE_RGBA: RGBA = (0.16, 0.62, 0.23, 0.9)
GROUND_RGBA: RGBA = (0.3, 0.3, 0.3, 1.0)


@dataclass(frozen=True)
class MarkerParams:
    """Parameters of the marker publisher (ROS parameters of ``biped_markers_node``).

    Attributes
    ----------
    publish_every : int
        Publish one MarkerArray per this many states (20 -> 50 Hz at the 1 kHz control rate).
    force_scale_m_per_n : float
        Arrow length per newton of vertical pad force [m/N].
    leg_offset_y_m : float
        Lateral offset of each leg's drawing from the sagittal plane [m] (display only).
    line_width_m : float
        Width of the link lines [m].
    ground_x_min_m, ground_x_max_m : float
        Extent of the drawn ground [m].
    ground_step_x, ground_step_height : tuple of float
        The ground profile as the simulator's parameters of the same name (starts [m],
        heights [m]; empty = flat).
    """

    publish_every: int = 20
    force_scale_m_per_n: float = 0.0005
    leg_offset_y_m: float = 0.06
    line_width_m: float = 0.015
    ground_x_min_m: float = -1.0
    ground_x_max_m: float = 6.0
    ground_step_x: tuple[float, ...] = ()
    ground_step_height: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.publish_every, int) and 1 <= self.publish_every <= 100000):
            raise ValueError(f'MarkerParams.publish_every = {self.publish_every!r}: must be an '
                             'integer in [1, 100000]')
        for name in ('force_scale_m_per_n', 'line_width_m'):
            value = getattr(self, name)
            if not (isfinite(value) and 0.0 < value < 10.0):
                raise ValueError(f'MarkerParams.{name} = {value!r}: must be in (0, 10)')
        if not (isfinite(self.leg_offset_y_m) and 0.0 <= self.leg_offset_y_m < 1.0):
            raise ValueError(f'MarkerParams.leg_offset_y_m = {self.leg_offset_y_m!r}: must be '
                             'in [0, 1) m')
        if not (isfinite(self.ground_x_min_m) and isfinite(self.ground_x_max_m)
                and self.ground_x_min_m < self.ground_x_max_m):
            raise ValueError(f'MarkerParams.ground_x_max_m = {self.ground_x_max_m!r}: must be '
                             f'finite and > ground_x_min_m = {self.ground_x_min_m!r}')
        if len(self.ground_step_x) != len(self.ground_step_height):
            raise ValueError(f'MarkerParams.ground_step_height has {len(self.ground_step_height)}'
                             f' values for {len(self.ground_step_x)} ground_step_x')
        xs = list(self.ground_step_x)
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise ValueError(f'MarkerParams.ground_step_x = {xs}: must increase strictly')

    @property
    def ground_steps(self) -> tuple[tuple[float, float], ...]:
        """``((x_start, height), ...)`` [m]."""
        return tuple(zip(self.ground_step_x, self.ground_step_height))


@dataclass(frozen=True)
class MarkerSpec:
    """Geometry of one marker (the fields of visualization_msgs/Marker that vary here).

    ``kind`` is ``'line_strip'``, ``'sphere_list'`` or ``'arrow'``; ``points`` are in ``odom``
    [m]; ``scale`` follows the Marker convention (line strip: x = width; sphere list: diameters;
    arrow with two points: x = shaft diameter, y = head diameter, z = head length); ``colors``
    (one per point) overrides ``rgba`` where given; ``delete`` asks the viewer to drop it.
    """

    ns: str
    id: int
    kind: str
    points: tuple[Point3, ...]
    rgba: RGBA
    scale: Point3
    colors: tuple[RGBA, ...] = ()
    delete: bool = False


def _p(xz: Sequence[float], y: float) -> Point3:
    return (float(xz[0]), float(y), float(xz[1]))


def leg_chain(points: Mapping[str, Sequence[float]], prefix: str, y: float) -> tuple[Point3, ...]:
    """Hip, knee, ankle, heel, toe, ankle of leg ``prefix`` ('l' or 'r') at lateral ``y``."""
    names = ('hip', f'{prefix}_knee', f'{prefix}_ankle', f'{prefix}_heel', f'{prefix}_toe',
             f'{prefix}_ankle')
    return tuple(_p(points[n], y) for n in names)


def robot_markers(points: Mapping[str, Sequence[float]], force_n: Sequence[float],
                  compression_m: Sequence[float], params: MarkerParams | None = None,
                  with_ground: bool = True) -> list[MarkerSpec]:
    """Markers of one robot state.

    Parameters
    ----------
    points
        World ``(x, z)`` [m] of the kinematic points (``BipedModel.joint_positions(q)``).
    force_n
        Vertical pad force f_v,i [N] of l_heel, l_toe, r_heel, r_toe (Eq. 1).
    compression_m
        Pad compression [m] of the same points (> 0: in contact).
    params
        Drawing parameters (defaults if None).
    with_ground
        Include the ground line strip (static: a viewer keeps it, so it may be sent once).
    """
    prm = params or MarkerParams()
    w = prm.line_width_m
    off = prm.leg_offset_y_m
    out = [
        MarkerSpec('torso', 0, 'line_strip', (_p(points['hip'], 0.0), _p(points['base_top'], 0.0)),
                   TORSO_RGBA, (2.0 * w, 0.0, 0.0)),
        MarkerSpec('hips', 0, 'line_strip', (_p(points['hip'], off), _p(points['hip'], -off)),
                   TORSO_RGBA, (w, 0.0, 0.0)),
        MarkerSpec('left_leg', 0, 'line_strip', leg_chain(points, 'l', off), LEFT_RGBA,
                   (w, 0.0, 0.0)),
        MarkerSpec('right_leg', 0, 'line_strip', leg_chain(points, 'r', -off), RIGHT_RGBA,
                   (w, 0.0, 0.0)),
    ]
    ys = {'l': off, 'r': -off}
    feet = tuple(_p(points[name], ys[name[0]]) for name in POINTS)
    touching = [float(c) > 0.0 for c in compression_m]
    out.append(MarkerSpec('feet', 0, 'sphere_list', feet, FREE_RGBA, (1.6 * w,) * 3,
                          tuple(CONTACT_RGBA if c else FREE_RGBA for c in touching)))
    for i, (start, f) in enumerate(zip(feet, force_n)):
        f = float(f)
        length = f * prm.force_scale_m_per_n if isfinite(f) else 0.0
        end = (start[0], start[1], start[2] + length)
        out.append(MarkerSpec('forces', i, 'arrow', (start, end), FORCE_RGBA,
                              (0.8 * w, 1.6 * w, 2.0 * w), delete=length <= 1e-4))
    if with_ground:
        gx, gz = ground_polyline(prm.ground_steps, prm.ground_x_min_m, prm.ground_x_max_m)
        out.append(MarkerSpec('ground', 0, 'line_strip',
                              tuple((float(x), 0.0, float(z)) for x, z in zip(gx, gz)),
                              GROUND_RGBA, (w, 0.0, 0.0)))
    return out


def foot_point_heights(points: Mapping[str, Sequence[float]],
                       ground_steps: Sequence[tuple[float, float]] = ()) -> np.ndarray:
    """Height [m] of l_heel, l_toe, r_heel, r_toe (rigid sole) above the ground below them."""
    from biped_analysis.figures import ground_height
    xz = np.array([points[name] for name in POINTS], dtype=float)
    return xz[:, 1] - ground_height(ground_steps, xz[:, 0])


class StatePairer:
    """Pairs the three inputs of one state by stamp and decimates the paired states.

    ``offer(topic, stamp_ns, value)`` returns the complete ``{topic: value}`` of a state once
    all ``topics`` have delivered that stamp and the state is the ``publish_every``-th one (the
    first complete state is always published); each stamp counts once, so a state re-published
    at start-up does not count twice. Inputs may arrive in any order within a state.
    """

    def __init__(self, topics: Sequence[str], publish_every: int) -> None:
        self.topics = tuple(topics)
        self.publish_every = int(publish_every)
        self._pending: dict[int, dict[str, object]] = {}
        self._done_ns: int | None = None
        self.paired = 0

    def offer(self, topic: str, stamp_ns: int, value: object) -> dict[str, object] | None:
        if self._done_ns is not None and stamp_ns <= self._done_ns:
            return None
        slot = self._pending.setdefault(stamp_ns, {})
        slot[topic] = value
        if len(slot) < len(self.topics):
            if len(self._pending) > 64:  # an input that never completes must not pile up
                for key in sorted(self._pending)[:-32]:
                    del self._pending[key]
            return None
        del self._pending[stamp_ns]
        for key in [k for k in self._pending if k < stamp_ns]:
            del self._pending[key]
        self._done_ns = stamp_ns
        self.paired += 1
        return slot if (self.paired - 1) % self.publish_every == 0 else None
