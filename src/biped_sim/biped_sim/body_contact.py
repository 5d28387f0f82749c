"""Ground contact of the body: knees, hip and torso top touch the ground too (no ROS).

The paper's contact model (Eqs. 1-4, :mod:`biped_sim.contact`) is the feet's pads, the only
contact a walking robot has. A robot that falls reaches the ground with its knees, hip or torso;
without contact there it sank through the floor. Each of those points gets a penalty contact:

    f_z = max(0, k_b p - d_b dp/dt),   p = ground(x) - z > 0   (vertical, one-sided)
    f_x = -b_x xdot,   b_x = min(b_s, mu f_z / |xdot|)           (friction, |f_x| <= mu f_z)

entering the step as directions of :func:`biped_sim.integrator.implicit_velocity` like the pads:
the vertical spring symplectic, its damper implicit; friction an implicit viscous drag capped at
Coulomb's ``mu f_z`` (a sliding body slows down, a resting one stays). A standing or walking robot
is far above that range (hip 0.58 m, reach 0.3 m) and the check costs one comparison a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, isfinite, sin
from typing import Callable, Sequence

from biped_model.params import RobotParams

#: the body points, each with the generalized coordinates that move it (besides x_b, z_b)
BODY_POINTS = ('l_knee', 'r_knee', 'hip', 'base_top')


@dataclass(frozen=True)
class BodyContactParams:
    """Penalty contact of the body points.

    Attributes
    ----------
    stiffness : float
        ``k_b`` [N/m]; 0 switches body contact off. 5e4: the whole 16 kg robot lying on one
        point sinks ~3 mm.
    damping : float
        ``d_b`` [N s/m].
    friction : float
        Coulomb coefficient ``mu`` [-].
    slip_damping : float
        ``b_s`` [N s/m]: viscous friction below the Coulomb bound.
    """

    stiffness: float = 5.0e4
    damping: float = 500.0
    friction: float = 0.8
    slip_damping: float = 500.0

    def __post_init__(self) -> None:
        for name in ('stiffness', 'damping', 'friction', 'slip_damping'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and isfinite(value) and value >= 0.0):
                raise ValueError(f'BodyContactParams.{name} must be >= 0 and finite, '
                                 f'got {value!r}')

    @property
    def enabled(self) -> bool:
        return self.stiffness > 0.0


#: a body point: position (x, z) [m], the rotating columns that move it, their levers
BodyPoint = tuple[tuple[float, float], tuple[int, ...], tuple[float, ...]]


def body_points(robot: RobotParams, q: Sequence[float]) -> list[BodyPoint]:
    """Position, rotating columns and their lever rows of each body point.

    Returns
    -------
    list of ``((x, z), cols, (dx/dq_c, dz/dq_c) pairs flattened)`` per point of
    :data:`BODY_POINTS`. A rotation about +y by ``dq`` at pivot ``o`` moves a point ``p`` by
    ``dq (p_z - o_z, -(p_x - o_x))``; every rotating column here pivots at the hip axis.
    """
    xb, zb, th = q[0], q[1], q[2]
    out = []
    for first in (3, 6):
        f1 = th + q[first]
        kx, kz = xb - robot.thigh_length * sin(f1), zb - robot.thigh_length * cos(f1)
        lever = (kz - zb, -(kx - xb))
        out.append(((kx, kz), (2, first), lever + lever))
    out.append(((xb, zb), (), ()))
    tx, tz = xb + robot.base_length * sin(th), zb + robot.base_length * cos(th)
    out.append(((tx, tz), (2,), (tz - zb, -(tx - xb))))
    return out


def _rows(cols: tuple[int, ...], levers: tuple[float, ...], n: int
          ) -> tuple[list[float], tuple[int, ...], list[float], tuple[int, ...]]:
    """Jacobian rows (x, z) of a point and their nonzero columns (increasing)."""
    jx, jz = [0.0] * n, [0.0] * n
    jx[0], jz[1] = 1.0, 1.0
    for i, c in enumerate(cols):
        jx[c], jz[c] = levers[2 * i], levers[2 * i + 1]
    return jx, (0,) + cols, jz, (1,) + cols


def body_contact_directions(params: BodyContactParams, robot: RobotParams,
                            ground: Callable[[float], float], q: Sequence[float],
                            v: Sequence[float]) -> tuple[list[tuple], list[float], list[tuple]]:
    """The body points below the ground, as step directions.

    Parameters
    ----------
    params : BodyContactParams
    robot : RobotParams
    ground : callable
        Ground height ``z = ground(x)`` [m].
    q, v : sequence of float, (9,)

    Returns
    -------
    vertical : list of ``(row, cols, force, stiffness, damping)``
        One-sided (a step that would make one pull is solved again without it).
    vertical_rates : list of float
        ``row . v`` of each vertical direction (the point's vertical velocity).
    friction : list of ``(row, cols, force, 0, damping)``
        Horizontal drag of the same points.
    """
    vertical: list[tuple] = []
    rates: list[float] = []
    friction: list[tuple] = []
    n = len(q)
    for (x, z), cols, levers in body_points(robot, q):
        pen = ground(x) - z
        if pen <= 0.0:
            continue
        jx, cx, jz, cz = _rows(cols, levers, n)
        zdot = sum(jz[c] * v[c] for c in cz)
        fz = params.stiffness * pen - params.damping * zdot
        if fz <= 0.0:
            continue
        vertical.append((jz, cz, fz, params.stiffness, params.damping))
        rates.append(zdot)
        xdot = sum(jx[c] * v[c] for c in cx)
        drag = params.slip_damping
        if abs(xdot) * drag > params.friction * fz:
            drag = params.friction * fz / abs(xdot)
        if drag > 0.0:
            friction.append((jx, cx, -drag * xdot, 0.0, drag))
    return vertical, rates, friction
