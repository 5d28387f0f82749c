"""Robot parameters: the single source of truth for the planar biped (Table 1 of the paper).

Generalized coordinates, shape (9,), SI units, REP 103 (x forward, z up, pitch about +y)::

    q = [x_b, z_b, theta_b, q_lh, q_lk, q_la, q_rh, q_rk, q_ra]

``(x_b, z_b)`` is the hip axis (the base link origin) in the world, ``theta_b`` the base pitch and
``q_*`` the hip, knee and ankle pitch angles of the left and right legs. A positive hip angle
swings the thigh backwards, a positive knee angle flexes the knee (shank backwards), a positive
ankle angle tips the toe down: all are right-handed rotations about +y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

JOINT_NAMES: tuple[str, ...] = (
    'l_hip_pitch', 'l_knee_pitch', 'l_ankle_pitch',
    'r_hip_pitch', 'r_knee_pitch', 'r_ankle_pitch',
)
LEGS: tuple[str, ...] = ('left', 'right')
NQ = 9  #: number of generalized coordinates (3 floating base + 6 joints)
NJ = 6  #: number of actuated joints
#: joint limits by joint kind [rad] (the paper gives none; wide human-like ranges, the knee only
#: flexes): the URDF declares them and the simulator enforces them (``biped_sim.joint_limits``)
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    'hip': (-math.pi / 2, math.pi / 2),
    'knee': (-0.05, 2.6),
    'ankle': (-math.pi / 3, math.pi / 3),
}


def joint_limit_bounds() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Lower and upper limit of each joint in ``JOINT_NAMES`` order, (6,) each [rad]."""
    kinds = [name.split('_')[1] for name in JOINT_NAMES]
    return (tuple(JOINT_LIMITS[k][0] for k in kinds), tuple(JOINT_LIMITS[k][1] for k in kinds))


def leg_joint_indices(leg: str) -> tuple[int, int, int]:
    """Indices in ``q`` of the hip, knee and ankle of ``leg`` ('left' or 'right')."""
    if leg == 'left':
        return (3, 4, 5)
    if leg == 'right':
        return (6, 7, 8)
    raise ValueError(f"unknown leg '{leg}' (expected 'left' or 'right')")


def base_index() -> tuple[int, int, int]:
    """Indices in ``q`` of the floating base (x, z, pitch)."""
    return (0, 1, 2)


@dataclass(frozen=True)
class RobotParams:
    """Geometry and inertia of the planar biped.

    Lengths and masses of Table 1; what the paper leaves open is chosen here and documented in
    ``docs/model.md``: links are uniform bars with the centre of mass at mid length, both hips
    attach at the base origin, the base is an upright 0.3 m torso standing on the hip axis, the
    ankle sits ``ankle_height`` above the centre of a ``foot_length`` sole.
    """

    thigh_length: float = 0.3    #: link 1 [m]
    shank_length: float = 0.3    #: link 2 [m]
    foot_length: float = 0.1     #: link 3, heel to toe along the sole [m]
    base_length: float = 0.3     #: base link (torso) [m]
    thigh_mass: float = 1.0      #: [kg]
    shank_mass: float = 1.0      #: [kg]
    foot_mass: float = 1.0       #: [kg]
    base_mass: float = 10.0      #: [kg]
    ankle_height: float = 0.04   #: ankle axis above the rigid sole [m]
    gravity: float = 9.81        #: [m/s^2]

    def __post_init__(self) -> None:
        for name in ('thigh_length', 'shank_length', 'foot_length', 'base_length',
                     'thigh_mass', 'shank_mass', 'foot_mass', 'base_mass', 'ankle_height'):
            value = getattr(self, name)
            if not (value > 0.0 and value < 1e6):
                raise ValueError(f'RobotParams.{name} must be positive and finite, got {value!r}')
        if not (self.gravity >= 0.0 and self.gravity < 1e3):
            raise ValueError(f'RobotParams.gravity must be >= 0 and finite, got {self.gravity!r}')

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot [kg]."""
        return self.base_mass + 2.0 * (self.thigh_mass + self.shank_mass + self.foot_mass)

    @property
    def base_com_height(self) -> float:
        """Base centre of mass above the hip axis [m] (mid torso)."""
        return 0.5 * self.base_length

    @property
    def base_inertia(self) -> float:
        """Base pitch inertia about its centre of mass [kg m^2] (uniform 0.3 m bar)."""
        return self.base_mass * self.base_length ** 2 / 12.0

    @property
    def thigh_inertia(self) -> float:
        """Thigh pitch inertia about its centre of mass [kg m^2]."""
        return self.thigh_mass * self.thigh_length ** 2 / 12.0

    @property
    def shank_inertia(self) -> float:
        """Shank pitch inertia about its centre of mass [kg m^2]."""
        return self.shank_mass * self.shank_length ** 2 / 12.0

    @property
    def foot_com_depth(self) -> float:
        """Foot centre of mass below the ankle axis [m] (half way to the sole)."""
        return 0.5 * self.ankle_height

    @property
    def foot_inertia(self) -> float:
        """Foot pitch inertia about its centre of mass [kg m^2] (uniform block)."""
        return self.foot_mass * (self.foot_length ** 2 + self.ankle_height ** 2) / 12.0
