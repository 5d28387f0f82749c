"""Centre-of-mass trajectory from a ZMP reference: Kajita's preview control (cart-table model).

The sagittal centre of mass follows the linear inverted pendulum ``p = x - (z_c / g) xdd`` where
``p`` is the zero-moment point. Preview control (Kajita et al., "Biped walking pattern generation
by using preview control of zero-moment point", ICRA 2003) drives the jerk of ``x`` so that ``p``
tracks a future ZMP reference, which keeps the ZMP inside the 0.1 m sole when the reference does.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are


def preview_control_com(zmp_ref: np.ndarray, dt: float, com_height: float, gravity: float,
                        x0: float, preview_s: float = 1.6, q_e: float = 1.0,
                        r: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centre-of-mass position, velocity, acceleration and resulting ZMP for a ZMP reference.

    Parameters
    ----------
    zmp_ref : ndarray, shape (n,)
        ZMP reference sampled every ``dt`` [m]; it is extended with its last value for preview.
    dt : float
        Sample period [s].
    com_height : float
        Constant centre-of-mass height ``z_c`` above the ground [m].
    gravity : float
        [m/s^2].
    x0 : float
        Initial centre-of-mass position (at rest) [m].
    preview_s : float
        Preview horizon [s].
    q_e, r : float
        Weights on the ZMP error and on the jerk.

    Returns
    -------
    x, xd, xdd, zmp : ndarray, shape (n,) each
    """
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt ** 3 / 6.0], [dt * dt / 2.0], [dt]])
    c = np.array([[1.0, 0.0, -com_height / gravity]])
    # Augmented system with the integrated ZMP error as first state (Katayama's form).
    a_t = np.block([[np.eye(1), c @ a], [np.zeros((3, 1)), a]])
    b_t = np.vstack([c @ b, b])
    q_t = np.zeros((4, 4))
    q_t[0, 0] = q_e
    p = solve_discrete_are(a_t, b_t, q_t, np.array([[r]]))
    s = r + float((b_t.T @ p @ b_t)[0, 0])
    k = (b_t.T @ p @ a_t) / s
    k_e, k_x = float(k[0, 0]), k[0, 1:]
    n_preview = int(round(preview_s / dt))
    a_c = a_t - b_t @ k
    gains = np.empty(n_preview)
    # Feed-forward of the future reference: sum_j (A_c^T)^(j-1) P E ref(k+j), E the error row.
    x_vec = p @ np.array([[1.0], [0.0], [0.0], [0.0]])
    for j in range(n_preview):
        gains[j] = float((b_t.T @ x_vec)[0, 0]) / s
        x_vec = a_c.T @ x_vec
    n = len(zmp_ref)
    ref = np.concatenate([zmp_ref, np.full(n_preview, zmp_ref[-1])])
    state = np.array([x0, 0.0, 0.0])
    err_sum = 0.0
    xs, xds, xdds, zmps = (np.empty(n) for _ in range(4))
    for i in range(n):
        zmp = float((c @ state)[0])
        xs[i], xds[i], xdds[i], zmps[i] = state[0], state[1], state[2], zmp
        err_sum += zmp - ref[i]
        u = -k_e * err_sum - float(k_x @ state) + float(gains @ ref[i + 1:i + 1 + n_preview])
        state = a @ state + b[:, 0] * u
    return xs, xds, xdds, zmps
