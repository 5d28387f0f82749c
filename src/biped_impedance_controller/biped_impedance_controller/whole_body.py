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
``H_u^-1``), and ``g~ = g + Q_u H_u^-1 (tau_u - G_u a_0 ... - n_u) - Q_c H_c^-1 n_c`` where the
text's
undefined ``L_u`` is ``n_u`` (Eq. 15 substituted); with the external force of the weight-accepting
leg it also carries ``+ Q_u H_u^-1 J_uu^T f_u - J_u0^T f_u``. Solving the base row for ``qdd_c``
instead of forming ``(Q_c H_c^-1)^-1`` is algebraically identical and better conditioned.
"""

from __future__ import annotations

import numpy as np

from biped_model.dynamics import DynamicsTerms
from biped_model.params import leg_joint_indices

BASE = [0, 1, 2]
# np.ix_ costs ~20 us a call here: index grids are built once.
_LEG = {leg: list(leg_joint_indices(leg)) for leg in ('left', 'right')}
_IX = {leg: {'ll': np.ix_(idx, idx), 'lb': np.ix_(idx, BASE), 'bl': np.ix_(BASE, idx)}
       for leg, idx in _LEG.items()}
_BB = np.ix_(BASE, BASE)


def leg_acceleration_for_foot(terms: DynamicsTerms, leg: str, foot_acceleration: np.ndarray,
                              base_acceleration: np.ndarray) -> np.ndarray:
    """Eq. 9: ``qdd_u = J_ue^-1 (xdd_ue - a_0 - Jdot_ue qd_u)`` in floating-base form.

    Parameters
    ----------
    foot_acceleration : ndarray, shape (3,)
        Commanded sole acceleration (x, z, pitch) in the world [m/s^2, rad/s^2].
    base_acceleration : ndarray, shape (3,)
        ``a_0`` (x, z, pitch) of the base.

    Returns
    -------
    ndarray, shape (3,)
        Joint accelerations of ``leg``.
    """
    idx = _LEG[leg]
    foot = terms.feet[leg]
    rhs = foot_acceleration - foot.bias_acceleration - foot.jacobian[:, BASE] @ base_acceleration
    return np.linalg.solve(foot.jacobian[:, idx], rhs)


def free_leg_torque(terms: DynamicsTerms, leg: str, leg_acceleration: np.ndarray,
                    base_acceleration: np.ndarray, foot_wrench: np.ndarray) -> np.ndarray:
    """Eq. 10/13: ``tau_u = H_u qdd_u + G_u a_0 + n_u - J_uu^T f_u`` (shape (3,), N m)."""
    idx = _LEG[leg]
    ix = _IX[leg]
    m = terms.mass_matrix
    jac = terms.feet[leg].jacobian
    return (m[ix['ll']] @ leg_acceleration + m[ix['lb']] @ base_acceleration
            + terms.bias[idx] - jac[:, idx].T @ foot_wrench)


def stance_leg_torque(terms: DynamicsTerms, stance: str, base_acceleration: np.ndarray,
                      stance_wrench: np.ndarray, free: str, free_leg_acceleration: np.ndarray,
                      free_wrench: np.ndarray) -> np.ndarray:
    """Eq. 17: stance-leg torque giving the base the acceleration ``a_0`` (shape (3,), N m).

    The base row (Eq. 7) is solved for the stance-leg acceleration
    ``qdd_c = Q_c^-1 (J_c0^T f_c + J_u0^T f_u - g - R a_0 - Q_u qdd_u)``; Eq. 5 then gives
    ``tau_c = H_c qdd_c + G_c a_0 + n_c - J_cc^T f_c``.
    """
    c = _LEG[stance]
    ixc, ixu = _IX[stance], _IX[free]
    m = terms.mass_matrix
    h = terms.bias
    jac_c = terms.feet[stance].jacobian
    jac_u = terms.feet[free].jacobian
    rhs = (jac_c[:, :3].T @ stance_wrench + jac_u[:, :3].T @ free_wrench - h[:3]
           - m[_BB] @ base_acceleration - m[ixu['bl']] @ free_leg_acceleration)
    qdd_c = np.linalg.solve(m[ixc['bl']], rhs)
    return (m[ixc['ll']] @ qdd_c + m[ixc['lb']] @ base_acceleration + h[c]
            - jac_c[:, c].T @ stance_wrench)


def sole_to_world_wrench(sole_wrench: np.ndarray, sole_pitch: float) -> np.ndarray:
    """Pad wrench (f_x, f_z, m_y) from the sole frame to world axes (moment unchanged)."""
    from math import cos, sin
    c, s = cos(sole_pitch), sin(sole_pitch)
    fx, fz, my = sole_wrench
    # sole axes in the world: x_s = (c, -s), z_s = (s, c) for a pitch about +y
    return np.array([c * fx + s * fz, -s * fx + c * fz, my])
