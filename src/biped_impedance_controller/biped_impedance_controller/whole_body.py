"""Joint torques of the impedance controller: Eq. 13 (free/weight-accepting leg), Eq. 17 (stance).

The paper writes the biped as three coupled equations (5)-(7): constrained leg ``c``, unconstrained
leg ``u`` and base ``0``. They are the row blocks of the floating-base equation
``M qdd + h = S^T tau + J_c^T f_c + J_u^T f_u`` (``biped_model.dynamics``)::

    leg c : G_c a_0 + H_c qdd_c           + n_c = tau_c + J_cc^T f_c    (5), D_c h_c = -J_cc^T f_c
    leg u : G_u a_0 + H_u qdd_u           + n_u = tau_u + J_uu^T f_u    (6) + external force
    base  : R a_0 + Q_c qdd_c + Q_u qdd_u + g = J_c0^T f_c + J_u0^T f_u (7), P_c h_c = -J_c0^T f_c

with ``H = M[leg, leg]``, ``G = M[leg, base]``, ``Q = M[base, leg]``, ``R = M[base, base]`` and
``n``, ``g`` the matching rows of ``h``. ``f_c``, ``f_u`` are the measured pad wrenches (force x,
force z, moment about +y at the sole centre, world frame).

Typos resolved (docs/controller.md): under Eq. 16, ``P~ = P_c - Q_c H_c^-1 D_c`` (the text has
``H_u^-1``), and ``g~ = g + Q_u H_u^-1 (tau_u - L_u) - Q_c H_c^-1 n_c`` with the text's undefined
``L_u = n_u``: Eq. 6 gives ``qdd_u = H_u^-1 (tau_u - G_u a_0 - n_u)`` and its ``G_u a_0`` part is
already in ``R~ = Q_c H_c^-1 G_c + Q_u H_u^-1 G_u - R`` (``L_u = G_u a_0 + n_u`` would count it
twice). With the external force of the weight-accepting leg ``g~`` also carries
``+ Q_u H_u^-1 J_uu^T f_u - J_u0^T f_u``. Solving the base row for ``qdd_c`` instead of forming
``(Q_c H_c^-1)^-1`` is algebraically identical and better conditioned.

Plain float algebra: these run every control tick on 3-vectors and 3x3 blocks, where each small
numpy call (1-2.5 us on the target machine) costs more than the arithmetic. ``terms`` is a
:class:`biped_model.dynamics.FloatTerms` (or a :class:`~biped_model.dynamics.DynamicsTerms`:
both are indexed ``mass_matrix[i][j]``, ``bias[i]``, ``feet[leg].jacobian[row][col]``).
"""

from __future__ import annotations

from math import cos, sin
from typing import Sequence

from numpy.linalg import LinAlgError

from biped_model.params import leg_joint_indices

Vec3 = tuple[float, float, float]
_LEG = {leg: tuple(leg_joint_indices(leg)) for leg in ('left', 'right')}


def solve3(a: Sequence[Sequence[float]], b: Sequence[float]) -> Vec3:
    """Solve the 3x3 system ``a x = b`` (Gaussian elimination with partial pivoting).

    Parameters
    ----------
    a : 3 rows of 3 float
    b : 3 float

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``a`` is singular to working precision (a stretched leg, a pivot of exactly 0).
    """
    r0, r1, r2 = [a[0][0], a[0][1], a[0][2], b[0]], [a[1][0], a[1][1], a[1][2], b[1]], \
        [a[2][0], a[2][1], a[2][2], b[2]]
    # pivot column 0
    if abs(r1[0]) > abs(r0[0]):
        r0, r1 = r1, r0
    if abs(r2[0]) > abs(r0[0]):
        r0, r2 = r2, r0
    p = r0[0]
    if p == 0.0:
        raise LinAlgError('singular 3x3 matrix')
    f1, f2 = r1[0] / p, r2[0] / p
    r1 = [0.0, r1[1] - f1 * r0[1], r1[2] - f1 * r0[2], r1[3] - f1 * r0[3]]
    r2 = [0.0, r2[1] - f2 * r0[1], r2[2] - f2 * r0[2], r2[3] - f2 * r0[3]]
    # pivot column 1
    if abs(r2[1]) > abs(r1[1]):
        r1, r2 = r2, r1
    p = r1[1]
    if p == 0.0:
        raise LinAlgError('singular 3x3 matrix')
    f2 = r2[1] / p
    a22 = r2[2] - f2 * r1[2]
    if a22 == 0.0:
        raise LinAlgError('singular 3x3 matrix')
    x2 = (r2[3] - f2 * r1[3]) / a22
    x1 = (r1[3] - r1[2] * x2) / p
    x0 = (r0[3] - r0[1] * x1 - r0[2] * x2) / r0[0]
    return x0, x1, x2


def leg_acceleration_for_foot(terms, leg: str, foot_acceleration: Sequence[float],
                              base_acceleration: Sequence[float]) -> Vec3:
    """Eq. 9: ``qdd_u = J_ue^-1 (xdd_ue - a_0 - Jdot_ue qd_u)`` in floating-base form.

    Parameters
    ----------
    terms : FloatTerms or DynamicsTerms
    foot_acceleration : sequence of 3 float
        Commanded sole acceleration (x, z, pitch) in the world [m/s^2, rad/s^2].
    base_acceleration : sequence of 3 float
        ``a_0`` (x, z, pitch) of the base.

    Returns
    -------
    tuple of 3 float
        Joint accelerations of ``leg`` (hip, knee, ankle) [rad/s^2].
    """
    i, j, k = _LEG[leg]
    foot = terms.feet[leg]
    ba = foot.bias_acceleration
    a0x, a0z, a0w = base_acceleration
    rows, rhs = [], []
    for r in range(3):
        row = foot.jacobian[r]
        rows.append((row[i], row[j], row[k]))
        rhs.append(foot_acceleration[r] - ba[r] - (row[0] * a0x + row[1] * a0z + row[2] * a0w))
    return solve3(rows, rhs)


def free_leg_torque(terms, leg: str, leg_acceleration: Sequence[float],
                    base_acceleration: Sequence[float], foot_wrench: Sequence[float]) -> Vec3:
    """Eq. 10/13: ``tau_u = H_u qdd_u + G_u a_0 + n_u - J_uu^T f_u`` (3 floats, N m).

    The same rows give the stance leg's Eq. 5 with ``c`` for ``u``.
    """
    i, j, k = _LEG[leg]
    m, h = terms.mass_matrix, terms.bias
    jx, jz, jw = terms.feet[leg].jacobian
    q0, q1, q2 = leg_acceleration
    a0, a1, a2 = base_acceleration
    f0, f1, f2 = foot_wrench
    out = []
    for n in (i, j, k):
        row = m[n]
        out.append(row[i] * q0 + row[j] * q1 + row[k] * q2 + row[0] * a0 + row[1] * a1
                   + row[2] * a2 + h[n] - (jx[n] * f0 + jz[n] * f1 + jw[n] * f2))
    return out[0], out[1], out[2]


def stance_leg_torque(terms, stance: str, base_acceleration: Sequence[float],
                      stance_wrench: Sequence[float], free: str,
                      free_leg_acceleration: Sequence[float],
                      free_wrench: Sequence[float]) -> Vec3:
    """Eq. 17: stance-leg torque giving the base the acceleration ``a_0`` (3 floats, N m).

    The base row (Eq. 7) is solved for the stance-leg acceleration
    ``qdd_c = Q_c^-1 (J_c0^T f_c + J_u0^T f_u - g - R a_0 - Q_u qdd_u)``; Eq. 5 then gives
    ``tau_c = H_c qdd_c + G_c a_0 + n_c - J_cc^T f_c``.

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``Q_c`` is singular.
    """
    ci, cj, ck = _LEG[stance]
    ui, uj, uk = _LEG[free]
    m, h = terms.mass_matrix, terms.bias
    cx, cz, cw = terms.feet[stance].jacobian
    ux, uz, uw = terms.feet[free].jacobian
    a0, a1, a2 = base_acceleration
    fc0, fc1, fc2 = stance_wrench
    fu0, fu1, fu2 = free_wrench
    q0, q1, q2 = free_leg_acceleration
    rows, rhs = [], []
    for b in range(3):
        row = m[b]
        rows.append((row[ci], row[cj], row[ck]))
        rhs.append(cx[b] * fc0 + cz[b] * fc1 + cw[b] * fc2 + ux[b] * fu0 + uz[b] * fu1
                   + uw[b] * fu2 - h[b] - (row[0] * a0 + row[1] * a1 + row[2] * a2)
                   - (row[ui] * q0 + row[uj] * q1 + row[uk] * q2))
    # Eq. 5 has the form of Eq. 13: the leg's own rows with its own wrench
    return free_leg_torque(terms, stance, solve3(rows, rhs), base_acceleration, stance_wrench)


def sole_to_world_wrench(sole_wrench: Sequence[float], sole_pitch: float) -> Vec3:
    """Pad wrench (f_x, f_z, m_y) from the sole frame to world axes (moment unchanged)."""
    c, s = cos(sole_pitch), sin(sole_pitch)
    fx, fz, my = sole_wrench
    # sole axes in the world: x_s = (c, -s), z_s = (s, c) for a pitch about +y
    return c * fx + s * fz, -s * fx + c * fz, float(my)
