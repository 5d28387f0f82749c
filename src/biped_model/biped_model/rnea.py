"""Recursive Newton-Euler inverse dynamics of the planar biped (independent check of M, h).

Written from scratch, body by body, without the Jacobians of :mod:`biped_model.dynamics`, so that
the tests can compare ``M(q) qdd + h(q, qd)`` of the closed-form composite-body evaluation against
a different algorithm. Speed is not a goal here.

Planar conventions (REP 103, sagittal x-z plane, angles about +y): an angular velocity ``w``
moves a point at ``r`` from the pivot with ``w x r = w (r_z, -r_x)``; the moment of a force ``f``
applied at ``r`` is ``(r x f)_y = r_z f_x - r_x f_z``.

References
----------
R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, ch. 5 (RNEA), ch. 9
(floating base).
"""

from __future__ import annotations

from math import cos, sin

import numpy as np

from biped_model.dynamics import BipedModel


def _rotate(phi: float, a: float, b: float) -> tuple[float, float]:
    """World components of the body-frame vector ``(a, b)`` of a body pitched by ``phi``."""
    c, s = cos(phi), sin(phi)
    return a * c + b * s, -a * s + b * c


def _wcross(w: float, r: tuple[float, float]) -> tuple[float, float]:
    return w * r[1], -w * r[0]


def _moment(r: tuple[float, float], f: tuple[float, float]) -> float:
    return r[1] * f[0] - r[0] * f[1]


def inverse_dynamics(model: BipedModel, q, v, a, point_forces=None,
                     gravity: float | None = None) -> np.ndarray:
    """Generalized forces ``M qdd + h - sum_i J_i^T f_i`` by recursive Newton-Euler.

    Parameters
    ----------
    model : BipedModel
    q, v, a : array_like, shape (9,)
        Generalized positions, velocities and accelerations.
    point_forces : array_like, shape (4, 2), optional
        World forces ``(f_x, f_z)`` [N] applied at l_heel, l_toe, r_heel, r_toe.
    gravity : float, optional
        Defaults to ``model.params.gravity``.

    Returns
    -------
    ndarray, shape (9,)
        ``(F_x, F_z, N_y)`` that a virtual actuator at the hip axis would have to apply to the
        base, followed by the six joint torques [N, N, N m, N m...].
    """
    p = model.params
    g = p.gravity if gravity is None else gravity
    q = [float(x) for x in q]
    v = [float(x) for x in v]
    a = [float(x) for x in a]
    ext = np.zeros((4, 2)) if point_forces is None else np.asarray(point_forces, dtype=float)
    grav = (0.0, -g)

    # ---- forward pass: kinematics of every body (world frame) ----------------------------
    # body record: origin, origin velocity, origin acceleration, angle, omega, alpha
    origin = (q[0], q[1])
    vel_o = (v[0], v[1])
    acc_o = (a[0], a[1])
    base = dict(o=origin, vo=vel_o, ao=acc_o, phi=q[2], w=v[2], al=a[2],
                m=p.base_mass, inertia=p.base_inertia, com=(0.0, p.base_com_height))
    legs = []
    for leg_i, first in enumerate((3, 6)):
        chain = []
        parent = base
        # (joint location in the parent's body frame, COM and child-joint in own frame)
        specs = (
            ((0.0, 0.0), p.thigh_mass, p.thigh_inertia, (0.0, -0.5 * p.thigh_length)),
            ((0.0, -p.thigh_length), p.shank_mass, p.shank_inertia,
             (0.0, -0.5 * p.shank_length)),
            ((0.0, -p.shank_length), p.foot_mass, p.foot_inertia, (0.0, -p.foot_com_depth)),
        )
        for depth, (joint_local, mass, inertia, com) in enumerate(specs):
            r = _rotate(parent['phi'], *joint_local)
            o = (parent['o'][0] + r[0], parent['o'][1] + r[1])
            wr = _wcross(parent['w'], r)
            vo = (parent['vo'][0] + wr[0], parent['vo'][1] + wr[1])
            ar = _wcross(parent['al'], r)
            ao = (parent['ao'][0] + ar[0] - parent['w'] ** 2 * r[0],
                  parent['ao'][1] + ar[1] - parent['w'] ** 2 * r[1])
            j = first + depth
            body = dict(o=o, vo=vo, ao=ao, phi=parent['phi'] + q[j], w=parent['w'] + v[j],
                        al=parent['al'] + a[j], m=mass, inertia=inertia, com=com, joint=j)
            chain.append(body)
            parent = body
        legs.append(chain)

    def com_acceleration(body) -> tuple[tuple[float, float], tuple[float, float]]:
        r = _rotate(body['phi'], *body['com'])
        ar = _wcross(body['al'], r)
        return r, (body['ao'][0] + ar[0] - body['w'] ** 2 * r[0],
                   body['ao'][1] + ar[1] - body['w'] ** 2 * r[1])

    def body_wrench(body) -> tuple[tuple[float, float], float]:
        """Force and moment about the body origin needed for its motion under gravity."""
        r, acc = com_acceleration(body)
        f = (body['m'] * (acc[0] - grav[0]), body['m'] * (acc[1] - grav[1]))
        return f, body['inertia'] * body['al'] + _moment(r, f)

    # ---- backward pass: wrenches transmitted through each joint -----------------------------
    tau = np.zeros(9)
    total_f = [0.0, 0.0]
    total_n = 0.0  # about the hip axis (base origin)
    half = 0.5 * p.foot_length
    for leg_i, chain in enumerate(legs):
        f_child, n_child, o_child = (0.0, 0.0), 0.0, None
        for body in reversed(chain):
            f, n = body_wrench(body)
            if body is chain[-1]:
                for k, local_x in enumerate((-half, half)):
                    fe = ext[2 * leg_i + k]
                    r = _rotate(body['phi'], local_x, -p.ankle_height)
                    f = (f[0] - fe[0], f[1] - fe[1])
                    n -= _moment(r, (fe[0], fe[1]))
            if o_child is not None:
                r = (o_child[0] - body['o'][0], o_child[1] - body['o'][1])
                n += n_child + _moment(r, f_child)
                f = (f[0] + f_child[0], f[1] + f_child[1])
            tau[body['joint']] = n
            f_child, n_child, o_child = f, n, body['o']
        # the hip joint sits at the base origin: carry the leg wrench to the base unchanged
        total_f[0] += f_child[0]
        total_f[1] += f_child[1]
        total_n += n_child
    f, n = body_wrench(base)
    tau[0] = total_f[0] + f[0]
    tau[1] = total_f[1] + f[1]
    tau[2] = total_n + n
    return tau
