"""Closed-form leg inverse kinematics and a standing posture (plain floats, no ROS)."""

from __future__ import annotations

from math import acos, atan2, cos, sin, sqrt

import numpy as np

from biped_model.params import NQ, RobotParams, leg_joint_indices


class UnreachableError(ValueError):
    """The requested sole pose is out of the leg's reach."""


def leg_inverse_kinematics(params: RobotParams, base_pose: tuple[float, float, float],
                           sole_pose: tuple[float, float, float]) -> tuple[float, float, float]:
    """Hip, knee, ankle angles placing a leg's sole centre at ``sole_pose``.

    Parameters
    ----------
    params : RobotParams
    base_pose : (x_b, z_b, theta_b)
        Hip axis position [m] and base pitch [rad].
    sole_pose : (x_c, z_c, phi)
        Sole centre position [m] and absolute sole pitch [rad].

    Returns
    -------
    (q_hip, q_knee, q_ankle) : tuple of float
        Joint angles [rad], knee flexed (``q_knee >= 0``, human-like).

    Raises
    ------
    UnreachableError
        If the ankle is farther from the hip than the stretched leg.
    """
    xb, zb, th = base_pose
    xc, zc, phi = sole_pose
    l1, l2 = params.thigh_length, params.shank_length
    ha = params.ankle_height
    ankle_x = xc + ha * sin(phi)
    ankle_z = zc + ha * cos(phi)
    # -d: vector from ankle to hip, written as D * (sin g, cos g)
    mdx, mdz = xb - ankle_x, zb - ankle_z
    dist = sqrt(mdx * mdx + mdz * mdz)
    if dist > l1 + l2 or dist < abs(l1 - l2):
        raise UnreachableError(
            f'sole pose ({xc:.3f}, {zc:.3f}) is {dist:.3f} m from the hip, beyond the leg reach')
    cos_k = (dist * dist - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    q_knee = acos(max(-1.0, min(1.0, cos_k)))
    gamma = atan2(mdx, mdz)
    phi1 = gamma - atan2(l2 * sin(q_knee), l1 + l2 * cos(q_knee))
    q_hip = phi1 - th
    q_ankle = phi - (phi1 + q_knee)
    return q_hip, q_knee, q_ankle


def standing_configuration(params: RobotParams, hip_height: float, foot_x: tuple[float, float],
                           sole_height: tuple[float, float], base_x: float = 0.0) -> np.ndarray:
    """Generalized coordinates (9,) of the robot standing upright with flat soles.

    Parameters
    ----------
    hip_height : float
        Height of the hip axis [m].
    foot_x : (left, right)
        Sole-centre x of each foot [m].
    sole_height : (left, right)
        Height of each rigid sole above z = 0 [m] (ground + pad thickness - compression).
    base_x : float
        Hip axis x [m].
    """
    q = np.zeros(NQ)
    q[0], q[1], q[2] = base_x, hip_height, 0.0
    for k, leg in enumerate(('left', 'right')):
        idx = leg_joint_indices(leg)
        angles = leg_inverse_kinematics(params, (base_x, hip_height, 0.0),
                                        (foot_x[k], sole_height[k], 0.0))
        q[list(idx)] = angles
    return q
