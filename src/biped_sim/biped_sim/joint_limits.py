"""Joint stops: the URDF's joint limits enforced as stiff one-sided spring-dampers (no ROS).

The paper gives no joint limits; ``biped_model.params.JOINT_LIMITS`` holds the ranges the URDF
declares. Beyond a limit the joint meets a stop that pushes it back with the torque

    tau_s = max(0, k_s p - d_s dp/dt),    p = q_lo - q  (lower)  or  q - q_hi  (upper) > 0,

a compliant contact in joint space, clamped like the pad's Eq. 1 so that a stop never pulls.
Inside the limits nothing is added, so a walk that keeps its joints in range steps exactly as
without stops. The stop enters the step as one more direction of
:func:`biped_sim.integrator.implicit_velocity` (row ``+e_j`` for a lower stop, ``-e_j`` for an
upper one), implicit in both spring and damper: a stiff stop on a light foot (the ankle's
effective inertia is ~1e-3 kg m^2) is then stable at any ``dt``, where the explicit spring of
the pads would need ``k_s dt^2 < 4 I + 2 d_s dt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import isfinite
from typing import Callable, Sequence

from biped_model.params import NJ, NQ, joint_limit_bounds

JOINT_OFFSET = NQ - NJ   #: index in ``q`` of the first joint


@dataclass(frozen=True)
class JointStops:
    """Joint stops of the six joints.

    Attributes
    ----------
    lower, upper : tuple of float, (6,)
        Limits in ``JOINT_NAMES`` order [rad].
    stiffness : float
        ``k_s`` [N m/rad]; 0 switches the stops off.
    damping : float
        ``d_s`` [N m s/rad].
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    stiffness: float
    damping: float
    _inside: Callable[[Sequence[float]], bool] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.lower) != NJ or len(self.upper) != NJ:
            raise ValueError(f'JointStops: lower and upper need {NJ} values each')
        for j, (lo, hi) in enumerate(zip(self.lower, self.upper)):
            if not (isfinite(lo) and isfinite(hi) and lo < hi):
                raise ValueError(f'JointStops: joint {j} limits [{lo!r}, {hi!r}] must be '
                                 'finite with lower < upper')
        for name in ('stiffness', 'damping'):
            value = getattr(self, name)
            if not (isfinite(value) and value >= 0.0):
                raise ValueError(f'JointStops.{name} must be >= 0 and finite, got {value!r}')
        object.__setattr__(self, '_inside', _compile_inside(self.lower, self.upper))

    @classmethod
    def urdf(cls, stiffness: float, damping: float) -> 'JointStops':
        """The URDF's limits (``biped_model.params.JOINT_LIMITS``) with these stops."""
        lower, upper = joint_limit_bounds()
        return cls(lower, upper, stiffness, damping)

    @property
    def enabled(self) -> bool:
        return self.stiffness > 0.0

    def all_inside(self, q: Sequence[float]) -> bool:
        """Whether every joint of ``q`` (9,) is within its limits (the common case: a walk)."""
        return self._inside(q)


def _compile_inside(lower: Sequence[float], upper: Sequence[float]):
    """Straight-line ``q -> all(lower_j <= q_j <= upper_j)``: a step asks it every time, and
    a loop over the six joints cost ~0.5 us of a ~25 us step."""
    terms = ' and '.join(f'{lo!r} <= q[{JOINT_OFFSET + j}] <= {hi!r}'
                         for j, (lo, hi) in enumerate(zip(lower, upper)))
    namespace: dict = {}
    exec(compile(f'def inside(q):\n    return {terms}\n', '<biped_sim.joint_limits>', 'exec'),
         namespace)
    return namespace['inside']


#: Jacobian rows of the stops: (+e_j for the lower stop, -e_j for the upper one), cols (j,)
_ROWS = tuple((tuple(1.0 if i == JOINT_OFFSET + j else 0.0 for i in range(NQ)),
               tuple(-1.0 if i == JOINT_OFFSET + j else 0.0 for i in range(NQ)))
              for j in range(NJ))
_COLS = tuple((JOINT_OFFSET + j,) for j in range(NJ))


def stop_directions(stops: JointStops, q: Sequence[float], v: Sequence[float],
                    dt: float) -> tuple[list[tuple], list[float]]:
    """The stops a state presses on, as step directions.

    Parameters
    ----------
    stops : JointStops
    q, v : sequence of float, (9,)
        Generalized coordinates and velocities.
    dt : float
        Step [s].

    Returns
    -------
    directions : list of ``(row, cols, force, stiffness, damping)``
        In the form of :func:`biped_sim.integrator.implicit_velocity`, spring folded into the
        damper so the stop is implicit whatever the integrator's ``theta``: with ``jv`` the
        row's velocity, ``force = tau_s - k_s dt jv``, ``stiffness = 0``, ``damping = d_s +
        k_s dt``, which linearises ``tau_s`` at the end of the step (``p+ = p - dt jv+``).
        Empty when no joint is beyond a limit or the stops are off.
    rates : list of float
        ``jv`` of each direction (one-sided: the step checks the end-of-step torque with it).
    """
    out: list[tuple] = []
    rates: list[float] = []
    k, d = stops.stiffness, stops.damping
    if not k > 0.0 or stops.all_inside(q):
        return out, rates
    kdt = k * dt
    for j in range(NJ):
        qj, vj = q[JOINT_OFFSET + j], v[JOINT_OFFSET + j]
        lo, hi = stops.lower[j], stops.upper[j]
        if qj < lo:
            pen, jv, row = lo - qj, vj, _ROWS[j][0]
        elif qj > hi:
            pen, jv, row = qj - hi, -vj, _ROWS[j][1]
        else:
            continue
        torque = k * pen - d * jv
        if torque > 0.0:
            out.append((row, _COLS[j], torque - kdt * jv, 0.0, d + kdt))
            rates.append(jv)
    return out, rates


def stop_torques(stops: JointStops, q: Sequence[float], v: Sequence[float]) -> list[float]:
    """Torque of each stop on its joint at a state, (6,) [N m] (positive = towards +q)."""
    out = [0.0] * NJ
    if not stops.enabled:
        return out
    for j in range(NJ):
        qj, vj = q[JOINT_OFFSET + j], v[JOINT_OFFSET + j]
        if qj < stops.lower[j]:
            out[j] = max(0.0, stops.stiffness * (stops.lower[j] - qj) - stops.damping * vj)
        elif qj > stops.upper[j]:
            out[j] = -max(0.0, stops.stiffness * (qj - stops.upper[j]) + stops.damping * vj)
    return out
