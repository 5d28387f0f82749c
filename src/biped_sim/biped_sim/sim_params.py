"""The simulator's physical parameters, as data (no rclpy): ranges, units and descriptions.

``SIM_SPECS``, ``PAD_SPECS`` and ``SENSOR_SPECS`` come from the pure dataclasses
(:class:`SimParams`, :class:`PadParams`, :class:`SensorParams`) with the tables here;
``GROUND_SPECS`` are the ground steps. The simulator node declares them
(:mod:`biped_sim.sim_node_params` adds its own protocol, pacing and start-up parameters) and the
pure closed loop (``biped_bringup.core_loop``) takes overrides in the same names.
"""

from __future__ import annotations

from typing import Any

from biped_common.params import ParameterError, ParamSpec, specs_for_dataclass
from biped_sim.contact import PadParams
from biped_sim.ground import GroundProfile
from biped_sim.sensors import SensorParams
from biped_sim.simulator import SimParams

SIM_TABLE = {
    'dt': dict(description='physics step [s]', low=1.0e-6, high=0.01),
    'steps_per_control': dict(description='physics steps per control period (torque held)',
                              low=1, high=1000),
    'torque_limit': dict(description='joint torque saturation |tau| <= limit [N m]',
                         low=1.0e-3, high=1.0e4),
    'gravity': dict(description='gravitational acceleration [m/s^2]', low=0.0, high=100.0),
    'implicit_stiffness': dict(description='0 = symplectic pad springs, 1 = implicit Euler',
                               low=0.0, high=1.0),
    'joint_limit_stiffness': dict(description='stiffness of the stops enforcing the URDF joint '
                                  'limits [N m/rad]; 0 = limits off', low=0.0, high=1.0e7),
    'joint_limit_damping': dict(description='damping of the joint-limit stops [N m s/rad]',
                                low=0.0, high=1.0e5),
    'body_contact_stiffness': dict(description='ground contact of knees, hip and torso top '
                                   '[N/m]; 0 = off (a fallen robot sinks through the ground)',
                                   low=0.0, high=1.0e7),
    'body_contact_damping': dict(description='damping of the body contact [N s/m]',
                                 low=0.0, high=1.0e5),
    'body_contact_friction': dict(description='Coulomb friction of the body contact [-]',
                                  low=0.0, high=10.0),
}
PAD_TABLE = {
    'alpha': dict(description='Eq. 1 nonlinear damping (restitution) constant [s/m]',
                  low=1.0e-6, high=100.0),
    'k_v': dict(description='vertical pad stiffness at heel and toe [N/m]', low=1.0, high=1.0e8),
    'k_h': dict(description='horizontal pad stiffness at the toe [N/m]', low=1.0, high=1.0e9),
    'b_h': dict(description='horizontal pad damping at the toe [N s/m]', low=1.0e-6, high=1.0e7),
    't_pad': dict(description='undeformed pad thickness [m]', low=1.0e-4, high=0.1),
}
SENSOR_TABLE = {
    'noise_n': dict(description='foot force sensor noise: sigma of each pad load cell and '
                    'foot shear reading, on /foot_contacts and the foot wrenches (never the '
                    'physics) [N]', low=0.0, high=1.0e4),
    'delay_ms': dict(description='foot force sensor delay, rounded to whole control periods '
                     '[ms]', low=0.0, high=1000.0),
    'seed': dict(description='seed of the sensor noise (a run repeats bit for bit)',
                 low=0, high=2 ** 62),
}
GROUND_SPECS = [
    ParamSpec('ground_step_x', (), 'x where each ground step starts [m], strictly increasing',
              low=-1.0e3, high=1.0e3, element=float),
    ParamSpec('ground_step_height', (), 'ground height from the matching ground_step_x on [m]',
              low=-1.0, high=1.0, element=float),
]
SIM_SPECS = specs_for_dataclass(SimParams, SIM_TABLE)
PAD_SPECS = specs_for_dataclass(PadParams, PAD_TABLE, prefix='pad.')
SENSOR_SPECS = specs_for_dataclass(SensorParams, SENSOR_TABLE, prefix='sensor.')


def ground_from_values(values: dict[str, Any]) -> GroundProfile:
    """The ground the ``ground_step_x`` / ``ground_step_height`` values describe; a
    :class:`ParameterError` naming the parameter if they make none."""
    xs, hs = values['ground_step_x'], values['ground_step_height']
    if len(xs) != len(hs):
        raise ParameterError('ground_step_height', hs, f'expected {len(xs)} elements (one per '
                             f'ground_step_x), got {len(hs)}')
    try:
        return GroundProfile.from_lists(xs, hs)
    except ValueError as exc:
        raise ParameterError('ground_step_x', xs, str(exc)) from None
