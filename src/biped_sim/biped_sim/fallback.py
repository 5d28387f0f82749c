"""The simulator's joint torque while commands are lost (``timeout_fallback``), without ROS.

The simulator keeps stepping when its controller goes quiet (``on_command_loss: continue``) or
when a realtime answer is too old; the actuators then apply one of three fallbacks:

* ``zero_torque``: limp joints;
* ``hold_last``: the last command, unchanged (a stuck drive);
* ``damped_hold``: the last command plus a joint damper ``-c_j qdot_j``, which bleeds energy out
  of whatever motion the loss interrupted (the default). It is a *bounded* safe hold: the held
  torque is at most ``fallback_effort_limit`` on every joint (the weight of the robot, not the
  300 N m the drives can give), and it fades out as a joint nears its stop, so that it never
  holds a joint into its stop at full torque.
"""

from __future__ import annotations

from math import inf

import numpy as np

from biped_model.params import joint_limit_bounds

FALLBACKS = ('zero_torque', 'hold_last', 'damped_hold')

#: Default effort bound of damped_hold [N m]: about twice the largest joint torque that holds
#: the robot's whole weight on one leg in the stance configuration (hip axis at 0.58 m, soles
#: flat, centre of mass above the stance sole): 18.0 N m at the stance knee, 1.8 N m at the hips
#: (:func:`single_stance_holding_torques`; 21.3 N m at a 0.55 m hip height). The margin covers a
#: crouch and a centre of mass off the sole centre (at the toe, 0.05 m off: 7.8 N m at the
#: ankle). 300 N m, the drives' limit, folds the legs into their stops.
DEFAULT_EFFORT_LIMIT = 40.0

#: Joint-angle band inside each limit over which damped_hold's torque towards the stop fades
#: linearly to zero [rad] (the stops themselves engage at the limit, biped_sim.joint_limits).
STOP_BAND = 0.1


def single_stance_holding_torques(model, q: np.ndarray) -> np.ndarray:
    """Joint torques holding the robot still on its left, then its right foot alone [N m],
    shape (2, 6).

    The pad forces of the stance foot's heel and toe are the least-norm solution of the base
    rows of ``M qdd + h = S^T tau + J^T f`` at rest (they carry the weight and its moment); the
    torques are then ``(h(q, 0) - J^T f)[3:]`` (``BipedModel.static_joint_torques``). ``q``
    (9,) must have the centre of mass above the soles for that to be an equilibrium.
    """
    t = model.terms(np.asarray(q, dtype=float), np.zeros(len(q)))
    out = []
    for points in ((0, 1), (2, 3)):
        a = np.concatenate([t.point_jacobian[i].T[:3] for i in points], axis=1)   # (3, 4)
        f, *_ = np.linalg.lstsq(a, t.bias[:3], rcond=None)
        forces = np.zeros((4, 2))
        for k, i in enumerate(points):
            forces[i] = f[2 * k:2 * k + 2]
        out.append(model.static_joint_torques(q, forces))
    return np.array(out)


def bounded_hold(tau: np.ndarray, joint_position: np.ndarray, effort_limit: float,
                 limits: tuple[tuple[float, ...], tuple[float, ...]] | None = None,
                 band: float = STOP_BAND) -> np.ndarray:
    """A hold torque made safe [N m], shape (6,): ``tau`` clipped to ``+-effort_limit``, its
    push towards a stop scaled by ``clip((limit - q) / band, 0, 1)``.

    At a limit or beyond it the hold pushes no further into the stop (the stop's own spring
    and damper hold the joint there); away from the stops, and pushing away from one, it is
    the clipped torque unchanged.

    Parameters
    ----------
    tau : ndarray, shape (6,)
        The torque to hold [N m] (finite; saturated or not).
    joint_position : ndarray, shape (6,)
        Joint angles [rad].
    effort_limit : float
        [N m], > 0.
    limits : (lower, upper), each (6,), optional
        Joint limits [rad]; default the URDF's (``biped_model.params.joint_limit_bounds``).
    band : float
        [rad], > 0.
    """
    lower, upper = (joint_limit_bounds() if limits is None else limits)
    q = np.asarray(joint_position, dtype=float)
    tau = np.clip(np.asarray(tau, dtype=float), -effort_limit, effort_limit)
    to_upper = np.clip((np.asarray(upper) - q) / band, 0.0, 1.0)
    to_lower = np.clip((q - np.asarray(lower)) / band, 0.0, 1.0)
    return np.where(tau > 0.0, tau * to_upper, tau * to_lower)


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
                    damping: np.ndarray | None = None, joint_position: np.ndarray | None = None,
                    effort_limit: float = inf) -> np.ndarray:
    """Joint torques of fallback ``kind`` [N m], shape (6,).

    ``damped_hold`` is ``bounded_hold(clip(last_tau, +-effort_limit) - c qdot, q)``
    (:func:`bounded_hold`: clipped again, its push towards a stop faded out near it, the
    damper's too); without ``joint_position`` the stops are not looked at (and the default
    ``effort_limit`` bounds nothing): the simulator node always passes both.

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
    joint_position : ndarray, shape (6,), optional
        ``q`` of the joints [rad] (damped_hold).
    effort_limit : float
        damped_hold's bound [N m] (``fallback_effort_limit``).
    """
    if kind == 'zero_torque':
        return np.zeros_like(np.asarray(last_tau, dtype=float))
    if kind == 'hold_last':
        return np.asarray(last_tau, dtype=float)
    if kind == 'damped_hold':
        if damping is None:
            raise ValueError('damped_hold needs the joint damping')
        held = np.clip(np.asarray(last_tau, dtype=float), -effort_limit, effort_limit)
        tau = held - damping * np.asarray(joint_velocity)
        if joint_position is None:
            return np.clip(tau, -effort_limit, effort_limit)
        return bounded_hold(tau, joint_position, effort_limit)
    raise ValueError(f"unknown fallback '{kind}' (expected one of {', '.join(FALLBACKS)})")
