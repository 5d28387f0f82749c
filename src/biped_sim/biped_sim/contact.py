"""The paper's 3-DOF pad contact model (Eqs. 1-4, Table 2), plain floats.

Each foot carries a pad of thickness ``t_pad`` below the rigid sole. Vertically, the heel and the
toe each hold a nonlinear spring-damper (Eq. 1/2, the Hunt-Crossley / Marhefka-Orin law of the
paper's ref. [5]); horizontally, one linear spring-damper at the toe is anchored at the toe
position ``x_org`` of the first contact (Eq. 3); the moment about the sole centre follows from the
two vertical forces (Eq. 4). Signs and typos of the printed equations are resolved as follows
(details in ``docs/model.md``):

* compression ``p_i = t_pad - (z_i - ground(x_i))`` and ``pdot_i = -zdot_i``; the upward force
  is ``f_v,i = k_v p_i (1 + 1.5 alpha pdot_i)`` (Eq. 1 is written for the force on the ground,
  Eq. 2 mixes the two sign conventions);
* the force never pulls: ``f_v,i = max(0, ...)`` (Hunt-Crossley practice; the printed law pulls
  when the pad extends faster than ``1 / (1.5 alpha)`` = 1.33 m/s);
* Eq. 4 writes ``r_c`` for ``r_t``.

References
----------
J. H. Park, H. Chung, "Impedance control and modulation for stable footing in locomotion of
biped robots", IROS 1999, Eqs. 1-4 and Table 2. D. W. Marhefka, D. E. Orin, "A compliant contact
model with nonlinear damping for simulation of robotic systems", IEEE T-SMC A 29(6), 1999.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import isfinite


@dataclass(frozen=True)
class PadParams:
    """Pad (environment model) parameters, Table 2 of the paper plus the 1 cm pad thickness.

    Attributes
    ----------
    alpha : float
        Restitution constant of the nonlinear damper [s/m] (``e ~ 1 - alpha v_in``).
    k_v : float
        Vertical spring at the heel and at the toe [N/m].
    k_h : float
        Horizontal spring at the toe [N/m].
    b_h : float
        Horizontal damper at the toe [N s/m].
    t_pad : float
        Undeformed pad thickness [m].
    """

    alpha: float = 0.5
    k_v: float = 2.0e4
    k_h: float = 1.5e5
    b_h: float = 1000.0
    t_pad: float = 0.01

    def __post_init__(self) -> None:
        for name in ('alpha', 'k_v', 'k_h', 'b_h', 't_pad'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'PadParams.{name} must be a number, got {value!r}')
            if not (isfinite(value) and value > 0.0):
                raise ValueError(f'PadParams.{name} must be positive and finite, got {value!r}')
        if self.t_pad > 0.1:
            raise ValueError(f'PadParams.t_pad = {self.t_pad!r} m is implausible (> 0.1 m)')

    @property
    def dissipation(self) -> float:
        """``c = 1.5 alpha`` [s/m], the Hunt-Crossley dissipation of Eq. 1."""
        return 1.5 * self.alpha


def compression(z: float, ground_height: float, t_pad: float) -> float:
    """Pad compression ``p = t_pad - (z - ground)`` [m]; positive means in contact."""
    return t_pad - (z - ground_height)


def vertical_force(p: float, pdot: float, pad: PadParams) -> float:
    """Vertical pad force at one point, Eqs. 1/2, clamped so that it never pulls.

    Parameters
    ----------
    p : float
        Compression [m] (``<= 0``: no contact).
    pdot : float
        Compression rate [m/s] (``-zdot``).
    pad : PadParams

    Returns
    -------
    float
        Upward force on the foot [N], ``max(0, k_v p (1 + 1.5 alpha pdot))``, 0 if ``p <= 0``.
    """
    if p <= 0.0:
        return 0.0
    f = pad.k_v * p * (1.0 + 1.5 * pad.alpha * pdot)
    return f if f > 0.0 else 0.0


def vertical_force_linearized(p: float, pdot: float, pad: PadParams
                              ) -> tuple[float, float, float]:
    """Eq. 1/2 force with its stiffness ``df/dp`` and damping ``df/dpdot`` (0 where clamped).

    Returns
    -------
    (f, stiffness, damping) : tuple of float
        [N], [N/m], [N s/m]. In terms of the point height ``z``: ``-df/dz = stiffness``,
        ``-df/dzdot = damping``.
    """
    if p <= 0.0:
        return 0.0, 0.0, 0.0
    c = 1.5 * pad.alpha
    k = pad.k_v
    gain = 1.0 + c * pdot
    if gain <= 0.0:
        return 0.0, 0.0, 0.0
    return k * p * gain, k * gain, k * c * p


def horizontal_force(x: float, xdot: float, x_org: float, pad: PadParams) -> float:
    """Horizontal pad force at the toe, Eq. 3: ``f_h = -b_h xdot - k_h (x - x_org)`` [N].

    Parameters
    ----------
    x, xdot : float
        Toe position [m] and velocity [m/s] along the ground (world x).
    x_org : float
        Toe position at the first contact of this foot [m].
    """
    return -pad.b_h * xdot - pad.k_h * (x - x_org)


def pad_moment(r_heel_x: float, f_v_heel: float, r_toe_x: float, f_v_toe: float) -> float:
    """Moment of the vertical pad forces about the sole centre, Eq. 4 (``r_c`` read as ``r_t``).

    ``m_c = r_h x f_v,h + r_t x f_v,t`` with the planar cross product about +y (REP 103):
    ``(r x f)_y = r_z f_x - r_x f_z``, so for vertical forces ``m_c = -(r_h,x f_v,h +
    r_t,x f_v,t)``. A heel load (``r_h,x < 0``) gives a positive (toe-down) moment.

    Parameters
    ----------
    r_heel_x, r_toe_x : float
        World x of the heel and the toe relative to the sole centre [m].
    f_v_heel, f_v_toe : float
        Vertical forces [N].
    """
    return -(r_heel_x * f_v_heel + r_toe_x * f_v_toe)


@dataclass
class PadForces:
    """Pad forces of both feet at one state (what the integrator applies, plain floats).

    Attributes
    ----------
    compression, compression_rate : list of 4 float
        ``p_i`` clipped at 0 [m] and ``dp_i/dt`` (0 where not in contact) [m/s].
    vertical : list of 4 (f, stiffness, damping)
        Eq. 1/2 per point (l_heel, l_toe, r_heel, r_toe).
    horizontal : list of 2 (f, stiffness, damping) or None
        Eq. 3 per foot (left, right) at its toe, None while the foot does not touch.
    x_org : list of 2 (float or None)
        Anchors after this evaluation (set at first contact, None after the contact ends).
    """

    compression: list
    compression_rate: list
    vertical: list
    horizontal: list
    x_org: list


def evaluate_pads(points, ground_height, pad: PadParams, x_org) -> PadForces:
    """Eqs. 1-3 for both feet at one state.

    Parameters
    ----------
    points : sequence of 4 tuples ``(x, z, vx, vz, ...)``
        World position [m] and velocity [m/s] of l_heel, l_toe, r_heel, r_toe.
    ground_height : callable
        ``x -> z`` of the ground [m] (:meth:`biped_sim.ground.GroundProfile.height`).
    pad : PadParams
    x_org : sequence of 2 (float or None)
        Current horizontal anchors of the left and right toe.

    Returns
    -------
    PadForces
        A foot touches while its heel or toe is compressed; its anchor is the toe x at the
        first evaluation that finds it touching and is cleared when it no longer does.
    """
    t_pad = pad.t_pad
    comp = [0.0] * 4
    rate = [0.0] * 4
    vert = [(0.0, 0.0, 0.0)] * 4
    horiz = [None, None]
    anchors = list(x_org)
    for i in range(4):
        pt = points[i]
        p = t_pad - (pt[1] - ground_height(pt[0]))
        if p > 0.0:
            comp[i] = p
            rate[i] = -pt[3]
            vert[i] = vertical_force_linearized(p, -pt[3], pad)
    for leg in (0, 1):
        if comp[2 * leg] > 0.0 or comp[2 * leg + 1] > 0.0:
            toe = points[2 * leg + 1]
            if anchors[leg] is None:
                anchors[leg] = toe[0]
            horiz[leg] = (horizontal_force(toe[0], toe[2], anchors[leg], pad), pad.k_h, pad.b_h)
        else:
            anchors[leg] = None
    return PadForces(comp, rate, vert, horiz, anchors)
