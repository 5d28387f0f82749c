"""Floating-base planar dynamics of the biped: mass matrix, bias forces, frame Jacobians.

The equations of motion of the 9-DOF planar biped (Eqs. 5-7 of the paper, written as one
floating-base system) are::

    M(q) qdd + h(q, qd) = S^T tau + sum_i J_i(q)^T f_i

with ``M`` the (9, 9) mass matrix, ``h`` the Coriolis, centripetal and gravity terms, ``S`` the
(6, 9) joint selection, ``tau`` the 6 joint torques and ``f_i`` the forces at the pad points.
The paper's leg-chain blocks are partitions of these: for a leg with joint indices ``j`` and base
indices ``b``, ``H = M[j][:, j]``, ``G = M[j][:, b]``, ``Q = M[b][:, j]``, ``R = M[b][:, b]``.

``M`` and ``h`` are assembled with Kane's method from body Jacobians,
``M = sum_b m_b Jv_b^T Jv_b + I_b jw_b^T jw_b`` and ``h = sum_b m_b Jv_b^T (Jdv_b - g)``;
``biped_model.rnea`` computes the same quantities with the recursive Newton-Euler algorithm
and the tests check one against the other.

All kinematics are plain float algebra (faster than numpy for 2-vectors on this machine); only the
(9, 9) assembly uses numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

import numpy as np

from biped_model.params import LEGS, NQ, RobotParams

#: foot points carried by the pad model, in the order used everywhere (l_heel, l_toe, r_heel, r_toe)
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
        inertia = np.array([p.base_inertia] + [p.thigh_inertia, p.shank_inertia,
                                               p.foot_inertia] * 2)
        jw = np.zeros((7, NQ))
        jw[:, 2] = 1.0
        for k, first in ((1, 3), (4, 6)):
            for depth in range(3):
                jw[k + depth, first:first + depth + 1] = 1.0
        self.angular_jacobian = jw  # (7, 9): constant in the plane
        self._rotational_mass = jw.T @ (inertia[:, None] * jw)
        self._mass_col = self.body_mass[:, None]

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

    def terms(self, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
        """Mass matrix, bias forces and pad-point / sole kinematics at ``(q, v)``.

        Parameters
        ----------
        q, v : array_like, shape (9,)
            Generalized positions [m, m, rad, rad...] and velocities.
        """
        p = self.params
        q = [float(x) for x in q]
        v = [float(x) for x in v]
        xb, zb = q[0], q[1]
        wb = v[2]
        cb, sb = cos(q[2]), sin(q[2])
        g = p.gravity

        jx = [[0.0] * NQ for _ in range(7)]
        jz = [[0.0] * NQ for _ in range(7)]
        ax = [0.0] * 7
        az = [0.0] * 7
        for k in range(7):
            jx[k][0] = 1.0
            jz[k][1] = 1.0

        def fill(k: int, px: float, pz: float, pivots) -> None:
            # pivots: sequence of (column, pivot_x, pivot_z)
            rowx, rowz = jx[k], jz[k]
            for col, ox, oz in pivots:
                rowx[col] = pz - oz
                rowz[col] = ox - px

        # base centre of mass
        bx, bz = _rot(cb, sb, 0.0, p.base_com_height)
        fill(0, xb + bx, zb + bz, ((2, xb, zb),))
        ax[0] = -wb * wb * bx
        az[0] = -wb * wb * bz

        pts_pos = np.empty((4, 2))
        pts_vel = np.empty((4, 2))
        pts_jac = np.zeros((4, 2, NQ))
        feet: dict[str, FootFrame] = {}
        half = 0.5 * p.foot_length
        ha = p.ankle_height
        for leg_i, first in enumerate((3, 6)):
            knee, ankle, (c1, s1, c2, s2, c3, s3), (w1, w2, w3) = self._leg(q, v, first)
            hip_piv = ((2, xb, zb), (first, xb, zb))
            knee_piv = hip_piv + ((first + 1, knee[0], knee[1]),)
            ankle_piv = knee_piv + ((first + 2, ankle[0], ankle[1]),)
            k0 = 1 + 3 * leg_i
            # segment vectors (world) from each pivot to the next
            thigh_seg = (knee[0] - xb, knee[1] - zb)
            shank_seg = (ankle[0] - knee[0], ankle[1] - knee[1])
            b1 = (-w1 * w1 * thigh_seg[0], -w1 * w1 * thigh_seg[1])
            b2 = (b1[0] - w2 * w2 * shank_seg[0], b1[1] - w2 * w2 * shank_seg[1])
            # thigh COM
            fill(k0, xb + 0.5 * thigh_seg[0], zb + 0.5 * thigh_seg[1], hip_piv)
            ax[k0] = 0.5 * b1[0]
            az[k0] = 0.5 * b1[1]
            # shank COM
            fill(k0 + 1, knee[0] + 0.5 * shank_seg[0], knee[1] + 0.5 * shank_seg[1], knee_piv)
            ax[k0 + 1] = b1[0] - w2 * w2 * 0.5 * shank_seg[0]
            az[k0 + 1] = b1[1] - w2 * w2 * 0.5 * shank_seg[1]
            # foot COM
            fx, fz = _rot(c3, s3, 0.0, -p.foot_com_depth)
            fill(k0 + 2, ankle[0] + fx, ankle[1] + fz, ankle_piv)
            ax[k0 + 2] = b2[0] - w3 * w3 * fx
            az[k0 + 2] = b2[1] - w3 * w3 * fz

            # sole centre, heel and toe
            sole = []
            for local_x in (0.0, -half, half):
                ox, oz = _rot(c3, s3, local_x, -ha)
                px, pz = ankle[0] + ox, ankle[1] + oz
                row_x = [1.0, 0.0] + [0.0] * 7
                row_z = [0.0, 1.0] + [0.0] * 7
                for col, pvx, pvz in ankle_piv:
                    row_x[col] = pz - pvz
                    row_z[col] = pvx - px
                vx = sum(a * b for a, b in zip(row_x, v))
                vz = sum(a * b for a, b in zip(row_z, v))
                sole.append(((px, pz), (vx, vz), (row_x, row_z),
                             (b2[0] - w3 * w3 * ox, b2[1] - w3 * w3 * oz)))
            for idx, which in ((0, 1), (1, 2)):
                n = 2 * leg_i + idx
                pts_pos[n] = sole[which][0]
                pts_vel[n] = sole[which][1]
                pts_jac[n, 0] = sole[which][2][0]
                pts_jac[n, 1] = sole[which][2][1]
            centre = sole[0]
            jac = np.zeros((3, NQ))
            jac[0] = centre[2][0]
            jac[1] = centre[2][1]
            jac[2] = self.angular_jacobian[k0 + 2]
            feet[LEGS[leg_i]] = FootFrame(
                pose=np.array([centre[0][0], centre[0][1], q[2] + q[first] + q[first + 1]
                               + q[first + 2]]),
                velocity=np.array([centre[1][0], centre[1][1], w3]),
                jacobian=jac,
                bias_acceleration=np.array([centre[3][0], centre[3][1], 0.0]),
                heel=pts_pos[2 * leg_i].copy(),
                toe=pts_pos[2 * leg_i + 1].copy(),
            )

        jx_a = np.array(jx)
        jz_a = np.array(jz)
        m = self._mass_col
        mass_matrix = jx_a.T @ (m * jx_a) + jz_a.T @ (m * jz_a) + self._rotational_mass
        bias = jx_a.T @ (self.body_mass * np.array(ax)) + jz_a.T @ (
            self.body_mass * (np.array(az) + g))
        return DynamicsTerms(mass_matrix, bias, pts_pos, pts_vel, pts_jac, feet)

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
