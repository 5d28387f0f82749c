"""Floating-base planar dynamics of the biped: mass matrix, bias forces, frame Jacobians.

The equations of motion of the 9-DOF planar biped (Eqs. 5-7 of the paper, written as one
floating-base system) are::

    M(q) qdd + h(q, qd) = S^T tau + sum_i J_i(q)^T f_i

with ``M`` the (9, 9) mass matrix, ``h`` the Coriolis, centripetal and gravity terms, ``S`` the
(6, 9) joint selection, ``tau`` the 6 joint torques and ``f_i`` the forces at the pad points.
The paper's leg-chain blocks are partitions of these: for a leg with joint indices ``j`` and base
indices ``b``, ``H = M[j][:, j]``, ``G = M[j][:, b]``, ``Q = M[b][:, j]``, ``R = M[b][:, b]``.

``M`` and ``h`` follow from Kane's method, ``M = sum_b m_b Jv_b^T Jv_b + I_b jw_b^T jw_b`` and
``h = sum_b m_b Jv_b^T (Jdv_b - g)``, evaluated in closed form per subtree (a composite-body
form): in the plane a revolute column ``j`` with pivot ``o_j`` has ``Jv_b[:, j] = R90 (p_b - o_j)``
for every body ``b`` below it, so for columns ``i``, ``j`` whose deeper subtree is ``D``::

    M_ij = sum_{b in D} m_b (p_b - o_i).(p_b - o_j) + I_b
         = s_D - (o_i + o_j).c_D + m_D o_i.o_j

with the subtree mass ``m_D``, first moment ``c_D = sum m_b p_b`` and second moment
``s_D = sum m_b |p_b|^2 + I_b`` (positions relative to the hip axis, which keeps the numbers
small while walking far). ``biped_model.rnea`` computes ``M qdd + h`` independently with the
recursive Newton-Euler algorithm and the tests check one against the other.

Everything is plain float algebra (every small numpy call costs 1-2.5 us on the target
machine, more than the whole planar algebra); :meth:`BipedModel.kernel` returns Python lists for
the simulator's inner loop and :meth:`BipedModel.terms` wraps them in numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin
from typing import Sequence

import numpy as np

from biped_model.params import LEGS, NQ, RobotParams

#: foot points carried by the pad model, in the order used everywhere
CONTACT_POINTS: tuple[str, ...] = ('l_heel', 'l_toe', 'r_heel', 'r_toe')


@dataclass
class FootFrame:
    """Kinematics of one foot's sole frame (centre of the rigid sole, axes along the sole).

    Attributes
    ----------
    pose : ndarray, shape (3,)
        ``(x_c, z_c, pitch)`` of the sole centre in the world [m, m, rad].
    velocity : ndarray, shape (3,)
        Time derivative of ``pose``.
    jacobian : ndarray, shape (3, 9)
        ``d pose / d q``; ``velocity = jacobian @ qd``.
    bias_acceleration : ndarray, shape (3,)
        ``Jdot @ qd``: the pose acceleration when ``qdd = 0``.
    heel, toe : ndarray, shape (2,)
        World positions of the heel and toe ends of the rigid sole [m].
    """

    pose: np.ndarray
    velocity: np.ndarray
    jacobian: np.ndarray
    bias_acceleration: np.ndarray
    heel: np.ndarray
    toe: np.ndarray


@dataclass
class DynamicsTerms:
    """Everything the simulator and the controller need at one state.

    Attributes
    ----------
    mass_matrix : ndarray, shape (9, 9)
        Symmetric positive definite ``M(q)``.
    bias : ndarray, shape (9,)
        ``h(q, qd)``: Coriolis, centripetal and gravity generalized forces.
    point_position : ndarray, shape (4, 2)
        World ``(x, z)`` of l_heel, l_toe, r_heel, r_toe [m].
    point_velocity : ndarray, shape (4, 2)
        Their velocities [m/s].
    point_jacobian : ndarray, shape (4, 2, 9)
        ``d point_position / d q``.
    feet : dict[str, FootFrame]
        Sole frames keyed by leg ('left', 'right').
    """

    mass_matrix: np.ndarray
    bias: np.ndarray
    point_position: np.ndarray
    point_velocity: np.ndarray
    point_jacobian: np.ndarray
    feet: dict[str, FootFrame]


@dataclass(slots=True)
class SoleKinematics:
    """:class:`FootFrame` as plain floats (the controller's hot path; no numpy calls).

    Attributes
    ----------
    pose, velocity, bias_acceleration : tuple of 3 float
        As in :class:`FootFrame`.
    jacobian : tuple of 3 sequences of 9 float
        Rows ``d x / d q``, ``d z / d q``, ``d pitch / d q``.
    """

    pose: tuple[float, float, float]
    velocity: tuple[float, float, float]
    jacobian: tuple[Sequence[float], Sequence[float], Sequence[float]]
    bias_acceleration: tuple[float, float, float]


@dataclass(slots=True)
class FloatTerms:
    """:class:`DynamicsTerms` without the pad points, as plain Python lists.

    Attributes
    ----------
    mass_matrix : list of 9 lists of 9 float
        ``M(q)``, indexed ``mass_matrix[i][j]``.
    bias : list of 9 float
        ``h(q, qd)``.
    feet : dict[str, SoleKinematics]
        Sole frames keyed by leg.
    """

    mass_matrix: list[list[float]]
    bias: list[float]
    feet: dict[str, SoleKinematics]


#: parent of each generalized coordinate in the kinematic tree (x_b -> z_b -> theta_b -> legs);
#: ``M`` (and ``M`` plus pad terms of one foot) is nonzero only between a coordinate and its
#: ancestors, which the sparse LTDL factorisation in ``biped_sim.integrator`` exploits.
TREE_PARENT: tuple[int, ...] = (-1, 0, 1, 2, 3, 4, 2, 6, 7)

#: generalized coordinates moving each contact point (l_heel, l_toe, r_heel, r_toe)
POINT_COLUMNS: tuple[tuple[int, ...], ...] = ((0, 1, 2, 3, 4, 5), (0, 1, 2, 3, 4, 5),
                                              (0, 1, 2, 6, 7, 8), (0, 1, 2, 6, 7, 8))


def _rot(phi_c: float, phi_s: float, a: float, b: float) -> tuple[float, float]:
    """Rotate the body-frame vector ``(a, b)`` by a pitch with cosine/sine ``phi_c``/``phi_s``."""
    return a * phi_c + b * phi_s, -a * phi_s + b * phi_c


class BipedModel:
    """Constant model of the planar biped; evaluate its dynamics with :meth:`terms`.

    Parameters
    ----------
    params : RobotParams
        Geometry and inertia; default is the paper's robot.
    """

    def __init__(self, params: RobotParams | None = None) -> None:
        self.params = params if params is not None else RobotParams()
        p = self.params
        # Body order: base, l_thigh, l_shank, l_foot, r_thigh, r_shank, r_foot.
        self.body_mass = np.array([p.base_mass] + [p.thigh_mass, p.shank_mass, p.foot_mass] * 2)
        jw = np.zeros((7, NQ))
        jw[:, 2] = 1.0
        for k, first in ((1, 3), (4, 6)):
            for depth in range(3):
                jw[k + depth, first:first + depth + 1] = 1.0
        self.angular_jacobian = jw  # (7, 9): constant in the plane
        # sole pitch rows of the left and right foot, as tuples for float_terms
        self._angular_rows = (tuple(jw[3].tolist()), tuple(jw[6].tolist()))
        # plain floats for the kernel (attribute look-ups on a frozen dataclass are slow)
        self._c = (p.thigh_length, p.shank_length, 0.5 * p.foot_length, p.ankle_height,
                   p.base_com_height, p.foot_com_depth,
                   p.base_mass, p.thigh_mass, p.shank_mass, p.foot_mass,
                   p.base_inertia, p.thigh_inertia, p.shank_inertia, p.foot_inertia,
                   p.total_mass)

    # ------------------------------------------------------------------ kinematics
    def _leg(self, q, v, first: int):
        """Pivot points, segment angles and rates of one leg (plain floats)."""
        p = self.params
        xb, zb, th = q[0], q[1], q[2]
        f1 = th + q[first]
        f2 = f1 + q[first + 1]
        f3 = f2 + q[first + 2]
        w1 = v[2] + v[first]
        w2 = w1 + v[first + 1]
        w3 = w2 + v[first + 2]
        c1, s1, c2, s2, c3, s3 = cos(f1), sin(f1), cos(f2), sin(f2), cos(f3), sin(f3)
        knee = (xb - p.thigh_length * s1, zb - p.thigh_length * c1)
        ankle = (knee[0] - p.shank_length * s2, knee[1] - p.shank_length * c2)
        return knee, ankle, (c1, s1, c2, s2, c3, s3), (w1, w2, w3)

    def kernel(self, q, v, gravity: float | None = None, with_feet: bool = False):
        """Mass matrix, bias and pad-point kinematics as plain Python lists (the fast path).

        Parameters
        ----------
        q, v : sequence of float, length 9
            Generalized positions and velocities.
        gravity : float, optional
            Gravitational acceleration [m/s^2]; default ``params.gravity``.
        with_feet : bool
            Also return the sole-centre frames.

        Returns
        -------
        mass_matrix : list of 9 lists of 9 floats
        bias : list of 9 floats
            ``h(q, qd)`` (Coriolis, centripetal, gravity).
        points : list of 4 tuples ``(x, z, vx, vz, jx, jz, ax, az)``
            Position [m], velocity [m/s], Jacobian rows (lists of 9) and bias acceleration
            ``Jdot qd`` [m/s^2] of l_heel, l_toe, r_heel, r_toe.
        feet : list of 2 tuples ``(x, z, phi, vx, vz, w, jx, jz, ax, az)`` or None
            Sole centre of the left and right foot (``phi`` the absolute sole pitch).
        """
        g = self.params.gravity if gravity is None else gravity
        th, wb = q[2], v[2]
        hb, mb, ib = self._c[4], self._c[6], self._c[10]
        sb, cb = sin(th), cos(th)
        # base body: COM relative to the hip axis O and its velocity-product acceleration
        bx, bz = hb * sb, hb * cb
        abx, abz = -wb * wb * bx, -wb * wb * bz
        fx_b = mb * abx
        fz_b = mb * (abz + g)
        left = self._leg_kernel(q, v, 3, g, with_feet)
        right = self._leg_kernel(q, v, 6, g, with_feet)
        (lmh, lmk, lma, lmkk, lmka, lmaa, l0h, l1h, l0k, l1k, l0a, l1a, lhh, lhk, lha,
         lfx, lfz, ln, lcx, lcz, ls, lpts, lfoot) = left
        (rmh, rmk, rma, rmkk, rmka, rmaa, r0h, r1h, r0k, r1k, r0a, r1a, rhh, rhk, rha,
         rfx, rfz, rn, rcx, rcz, rs, rpts, rfoot) = right
        mtot = self._c[14]
        m02 = mb * bz + lcz + rcz
        m12 = -(mb * bx + lcx + rcx)
        m22 = mb * (bx * bx + bz * bz) + ib + ls + rs
        mm = [
            [mtot, 0.0, m02, l0h, l0k, l0a, r0h, r0k, r0a],
            [0.0, mtot, m12, l1h, l1k, l1a, r1h, r1k, r1a],
            [m02, m12, m22, lmh, lmk, lma, rmh, rmk, rma],
            [l0h, l1h, lmh, lmh, lmk, lma, 0.0, 0.0, 0.0],
            [l0k, l1k, lmk, lmk, lmkk, lmka, 0.0, 0.0, 0.0],
            [l0a, l1a, lma, lma, lmka, lmaa, 0.0, 0.0, 0.0],
            [r0h, r1h, rmh, 0.0, 0.0, 0.0, rmh, rmk, rma],
            [r0k, r1k, rmk, 0.0, 0.0, 0.0, rmk, rmkk, rmka],
            [r0a, r1a, rma, 0.0, 0.0, 0.0, rma, rmka, rmaa],
        ]
        h = [fx_b + lfx + rfx, fz_b + lfz + rfz, bz * fx_b - bx * fz_b + ln + rn,
             lhh, lhk, lha, rhh, rhk, rha]
        feet = [lfoot, rfoot] if with_feet else None
        return mm, h, lpts + rpts, feet

    def _leg_kernel(self, q, v, first: int, g: float, with_feet: bool):
        """Composite-body terms and pad-point kinematics of one leg (see :meth:`kernel`)."""
        (l1, l2, half, ha, _, df, _, mt, ms, mf, _, it, is_, if_, _) = self._c
        xb, zb = q[0], q[1]
        vxb, vzb, wb = v[0], v[1], v[2]
        ih, ik, ia = first, first + 1, first + 2
        f1 = q[2] + q[ih]
        f2 = f1 + q[ik]
        f3 = f2 + q[ia]
        vh, vk, va = v[ih], v[ik], v[ia]
        w1 = wb + vh
        w2 = w1 + vk
        w3 = w2 + va
        s1, c1, s2, c2, s3, c3 = sin(f1), cos(f1), sin(f2), cos(f2), sin(f3), cos(f3)
        # pivots relative to O
        kx, kz = -l1 * s1, -l1 * c1
        ax_, az_ = kx - l2 * s2, kz - l2 * c2
        # COMs relative to O
        tx, tz = 0.5 * kx, 0.5 * kz
        shx, shz = 0.5 * (kx + ax_), 0.5 * (kz + az_)
        fcx, fcz = ax_ - df * s3, az_ - df * c3
        # velocity-product accelerations: each rotating segment r adds -w^2 r
        w1s, w2s, w3s = w1 * w1, w2 * w2, w3 * w3
        bkx, bkz = -w1s * kx, -w1s * kz
        bax, baz = bkx - w2s * (ax_ - kx), bkz - w2s * (az_ - kz)
        # subtree F (foot)
        cfx, cfz = mf * fcx, mf * fcz
        s_f = mf * (fcx * fcx + fcz * fcz) + if_
        fx_f = mf * (bax + w3s * df * s3)
        fz_f = mf * (baz + w3s * df * c3 + g)
        n_f = fcz * fx_f - fcx * fz_f
        # subtree SF (shank + foot)
        m_sf = ms + mf
        csx, csz = cfx + ms * shx, cfz + ms * shz
        s_sf = s_f + ms * (shx * shx + shz * shz) + is_
        fx_s = ms * (0.5 * (bkx + bax))
        fz_s = ms * (0.5 * (bkz + baz) + g)
        fx_sf = fx_f + fx_s
        fz_sf = fz_f + fz_s
        n_sf = n_f + shz * fx_s - shx * fz_s
        # subtree TSF (whole leg)
        clx, clz = csx + mt * tx, csz + mt * tz
        s_l = s_sf + mt * (tx * tx + tz * tz) + it
        fx_t = mt * 0.5 * bkx
        fz_t = mt * (0.5 * bkz + g)
        n_l = n_sf + tz * fx_t - tx * fz_t
        # mass matrix (hip and theta_b share the pivot O); M_0j = c_z - m o_z, M_1j = m o_x - c_x
        k_c = kx * csx + kz * csz
        a_c = ax_ * cfx + az_ * cfz
        out = [
            s_l, s_sf - k_c, s_f - a_c,
            s_sf - 2.0 * k_c + m_sf * (kx * kx + kz * kz),
            s_f - ((kx + ax_) * cfx + (kz + az_) * cfz) + mf * (kx * ax_ + kz * az_),
            s_f - 2.0 * a_c + mf * (ax_ * ax_ + az_ * az_),
            clz, -clx, csz - m_sf * kz, m_sf * kx - csx, cfz - mf * az_, mf * ax_ - cfx,
            # bias: h_j = N_D - o_z Fx_D + o_x Fz_D
            n_l, n_sf - kz * fx_sf + kx * fz_sf, n_f - az_ * fx_f + ax_ * fz_f,
            fx_sf + fx_t, fz_sf + fz_t, n_l, clx, clz, s_l,
        ]
        # heel, toe (and sole centre): ankle + R(phi3) (lx, -ha)
        wh = wb + vh
        pts = []
        for lx in ((-half, half, 0.0) if with_feet else (-half, half)):
            px = ax_ + lx * c3 - ha * s3
            pz = az_ - lx * s3 - ha * c3
            jk, ja, jzk, jza = pz - kz, pz - az_, kx - px, ax_ - px
            if first == 3:
                jx = [1.0, 0.0, pz, pz, jk, ja, 0.0, 0.0, 0.0]
                jz = [0.0, 1.0, -px, -px, jzk, jza, 0.0, 0.0, 0.0]
            else:
                jx = [1.0, 0.0, pz, 0.0, 0.0, 0.0, pz, jk, ja]
                jz = [0.0, 1.0, -px, 0.0, 0.0, 0.0, -px, jzk, jza]
            pts.append((xb + px, zb + pz, vxb + pz * wh + jk * vk + ja * va,
                        vzb - px * wh + jzk * vk + jza * va, jx, jz,
                        bax - w3s * (px - ax_), baz - w3s * (pz - az_)))
        foot = None
        if with_feet:
            x, z, vx, vz, jx, jz, bx_, bz_ = pts.pop()
            foot = (x, z, f3, vx, vz, w3, jx, jz, bx_, bz_)
        out.append(pts)
        out.append(foot)
        return out

    def terms(self, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
        """Mass matrix, bias forces and pad-point / sole kinematics at ``(q, v)``.

        Parameters
        ----------
        q, v : array_like, shape (9,)
            Generalized positions [m, m, rad, rad...] and velocities.
        """
        mm, h, points, feet = self.kernel([float(x) for x in q], [float(x) for x in v],
                                          with_feet=True)
        pts = np.array([pt[:4] for pt in points])
        pts_jac = np.array([(pt[4], pt[5]) for pt in points])
        frames: dict[str, FootFrame] = {}
        for leg_i, (leg, foot) in enumerate(zip(LEGS, feet)):
            x, z, phi, vx, vz, w, jx, jz, ax, az = foot
            jac = np.array([jx, jz, self.angular_jacobian[3 + 3 * leg_i]])
            frames[leg] = FootFrame(
                pose=np.array([x, z, phi]), velocity=np.array([vx, vz, w]), jacobian=jac,
                bias_acceleration=np.array([ax, az, 0.0]),
                heel=pts[2 * leg_i, :2].copy(), toe=pts[2 * leg_i + 1, :2].copy())
        return DynamicsTerms(np.array(mm), np.array(h), pts[:, :2].copy(), pts[:, 2:].copy(),
                             pts_jac, frames)

    def float_terms(self, q: Sequence[float], v: Sequence[float]) -> FloatTerms:
        """Mass matrix, bias and sole kinematics at ``(q, v)`` as plain floats.

        The same numbers as :meth:`terms` (one kernel), without building ~20 small numpy arrays:
        for callers that do a few dozen multiply-adds with them per control tick.

        Parameters
        ----------
        q, v : sequence of float, length 9
        """
        mm, h, _, feet = self.kernel(q, v, with_feet=True)
        frames = {}
        for leg_i, (leg, foot) in enumerate(zip(LEGS, feet)):
            x, z, phi, vx, vz, w, jx, jz, ax, az = foot
            frames[leg] = SoleKinematics((x, z, phi), (vx, vz, w),
                                         (jx, jz, self._angular_rows[leg_i]), (ax, az, 0.0))
        return FloatTerms(mm, h, frames)

    def static_joint_torques(self, q: np.ndarray, point_forces: np.ndarray) -> np.ndarray:
        """Joint torques holding the robot still under gravity and given pad forces.

        From ``M qdd + h = S^T tau + J^T f`` with ``qdd = qd = 0``:
        ``tau = (h(q, 0) - J^T f)[3:]``. The base rows ``(h(q, 0) - J^T f)[:3]`` must vanish for
        the state to be an equilibrium (the forces must carry the weight and its moment); they
        are not checked here.

        Parameters
        ----------
        q : array_like, shape (9,)
        point_forces : array_like, shape (4, 2)
            World ``(f_x, f_z)`` [N] at l_heel, l_toe, r_heel, r_toe.

        Returns
        -------
        ndarray, shape (6,)
            [N m]
        """
        t = self.terms(q, np.zeros(NQ))
        gen = t.bias - np.einsum('ikn,ik->n', t.point_jacobian, np.asarray(point_forces, float))
        return gen[3:]

    # ------------------------------------------------------------------ energy / COM
    def body_com_positions(self, q: np.ndarray) -> np.ndarray:
        """World centres of mass of base, l_thigh, l_shank, l_foot, r_thigh, r_shank, r_foot.

        Returns
        -------
        ndarray, shape (7, 2)
        """
        p = self.params
        q = [float(x) for x in q]
        zero = [0.0] * NQ
        cb, sb = cos(q[2]), sin(q[2])
        bx, bz = _rot(cb, sb, 0.0, p.base_com_height)
        out = [(q[0] + bx, q[1] + bz)]
        for first in (3, 6):
            knee, ankle, (_, _, _, _, c3, s3), _ = self._leg(q, zero, first)
            fx, fz = _rot(c3, s3, 0.0, -p.foot_com_depth)
            out.append((0.5 * (q[0] + knee[0]), 0.5 * (q[1] + knee[1])))
            out.append((0.5 * (knee[0] + ankle[0]), 0.5 * (knee[1] + ankle[1])))
            out.append((ankle[0] + fx, ankle[1] + fz))
        return np.array(out)

    def center_of_mass(self, q: np.ndarray) -> np.ndarray:
        """Whole-robot centre of mass ``(x, z)`` [m], shape (2,)."""
        com = self.body_com_positions(q)
        return self.body_mass @ com / self.body_mass.sum()

    def joint_positions(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World positions (2,) of hip, knees, ankles, heels, toes, sole centres and base top."""
        p = self.params
        q = [float(x) for x in q]
        zero = [0.0] * NQ
        cb, sb = cos(q[2]), sin(q[2])
        tx, tz = _rot(cb, sb, 0.0, p.base_length)
        out = {'hip': np.array([q[0], q[1]]), 'base_top': np.array([q[0] + tx, q[1] + tz])}
        for prefix, first in (('l', 3), ('r', 6)):
            knee, ankle, (_, _, _, _, c3, s3), _ = self._leg(q, zero, first)
            out[f'{prefix}_knee'] = np.array(knee)
            out[f'{prefix}_ankle'] = np.array(ankle)
            for name, local_x in (('sole', 0.0), ('heel', -0.5 * p.foot_length),
                                  ('toe', 0.5 * p.foot_length)):
                ox, oz = _rot(c3, s3, local_x, -p.ankle_height)
                out[f'{prefix}_{name}'] = np.array([ankle[0] + ox, ankle[1] + oz])
        return out

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """``0.5 qd^T M qd`` [J]."""
        v = np.asarray(v, dtype=float)
        return 0.5 * float(v @ self.terms(q, v).mass_matrix @ v)

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy relative to z = 0 [J]."""
        com = self.body_com_positions(q)
        return float(self.params.gravity * (self.body_mass @ com[:, 1]))
