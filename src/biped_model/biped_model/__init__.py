"""Planar biped of Park & Chung: robot parameters, kinematics and dynamics (no ROS)."""

from biped_model.params import (  # noqa: F401
    JOINT_NAMES, LEGS, NQ, RobotParams, base_index, leg_joint_indices,
)
