"""The joint hold: the controller's safe law when the gait plan cannot be followed.

Used when the controller joined a running simulation, or lost its gait phases for longer than
``phase_hold_s`` (docs/faults.md): a damped PD on the joint angles measured then. No rclpy.
"""

from __future__ import annotations

import numpy as np


def joint_hold_torque(q_hold: np.ndarray, q: np.ndarray, v: np.ndarray,
                      stiffness: np.ndarray, damping: np.ndarray, limit: float) -> np.ndarray:
    """Damped joint hold ``tau = K (q_hold - q) - D qdot``, clipped to ``+-limit`` [N m].

    Parameters
    ----------
    q_hold, q, v : ndarray, shape (6,)
        Held and measured joint angles [rad], joint velocities [rad/s].
    stiffness, damping : ndarray, shape (3,)
        Per hip, knee, ankle (the same for both legs) [N m/rad], [N m s/rad].
    limit : float
        Torque saturation [N m].

    Returns
    -------
    ndarray, shape (6,)
        Joint torques [N m], finite (a non-finite term gives 0 for that joint).
    """
    k = np.tile(np.asarray(stiffness, dtype=float), 2)
    d = np.tile(np.asarray(damping, dtype=float), 2)
    tau = k * (np.asarray(q_hold) - np.asarray(q)) - d * np.asarray(v)
    return np.clip(np.nan_to_num(tau, nan=0.0, posinf=0.0, neginf=0.0), -limit, limit)
