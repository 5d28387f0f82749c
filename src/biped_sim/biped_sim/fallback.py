"""The simulator's joint torque while commands are lost (``timeout_fallback``), without ROS.

The simulator keeps stepping when its controller goes quiet (``on_command_loss: continue``) or
when a realtime answer is too old; the actuators then apply one of three fallbacks:

* ``zero_torque``: limp joints;
* ``hold_last``: the last command, unchanged (a stuck drive);
* ``damped_hold``: the last command plus a joint damper ``-c_j qdot_j``, which bleeds energy out
  of whatever motion the loss interrupted (the default).
"""

from __future__ import annotations

import numpy as np

FALLBACKS = ('zero_torque', 'hold_last', 'damped_hold')

#: largest ``c T / I`` damped_hold uses: a quarter of the explicit damper's limit of 2
MAX_DAMPING_RATIO = 0.5


def fallback_damping(mass_matrix: np.ndarray, period_s: float, c_max: float) -> np.ndarray:
    """Joint damping of damped_hold: ``c_j = min(c_max, 0.5 I_j / T)`` [N m s/rad], shape (6,).

    A damper evaluated once per control period ``T`` on the velocity of the step before is an
    explicit scheme: on a joint of effective inertia ``I_j = 1 / (M^-1)_jj`` it decays only for
    ``c T / I < 2`` (it overshoots and grows beyond). The foot about the ankle has ``I ~ 1e-3 kg
    m^2``, so 5 N m s/rad at 1 ms would spin a swinging foot up instead of stopping it; the cap
    at a quarter of the limit keeps every joint in the monotonic (non-oscillating) range.

    Parameters
    ----------
    mass_matrix : ndarray, shape (9, 9)
        Joint-space mass matrix ``M(q)`` of the floating base (3) and the six joints [SI].
    period_s : float
        Control period ``T`` [s].
    c_max : float
        Damping wanted on every joint [N m s/rad] (``fallback_damping``).
    """
    m = np.asarray(mass_matrix, dtype=float)
    inertia = 1.0 / np.diag(np.linalg.inv(m))[3:]
    cap = MAX_DAMPING_RATIO * inertia / period_s
    return np.minimum(c_max, cap)


def fallback_torque(kind: str, last_tau: np.ndarray, joint_velocity: np.ndarray,
                    damping: np.ndarray | None = None) -> np.ndarray:
    """Joint torques of fallback ``kind`` [N m], shape (6,).

    Parameters
    ----------
    kind : str
        One of :data:`FALLBACKS`.
    last_tau : ndarray, shape (6,)
        The last command applied [N m].
    joint_velocity : ndarray, shape (6,)
        ``qdot`` of the joints [rad/s] (of the state just published).
    damping : ndarray, shape (6,), optional
        ``c_j`` of damped_hold [N m s/rad] (:func:`fallback_damping`); required for it.
    """
    if kind == 'zero_torque':
        return np.zeros_like(np.asarray(last_tau, dtype=float))
    if kind == 'hold_last':
        return np.asarray(last_tau, dtype=float)
    if kind == 'damped_hold':
        if damping is None:
            raise ValueError('damped_hold needs the joint damping')
        return np.asarray(last_tau, dtype=float) - damping * np.asarray(joint_velocity)
    raise ValueError(f"unknown fallback '{kind}' (expected one of {', '.join(FALLBACKS)})")
