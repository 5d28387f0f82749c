"""The simulator node's parameters: each one's default, range and description.

``SIM_SPECS`` and ``PAD_SPECS`` come from the pure dataclasses (:class:`SimParams`,
:class:`PadParams`) with the ranges and descriptions of the tables here; ``NODE_SPECS`` are the
node's own (protocol, pacing, start-up, messages). ``config/biped_sim.yaml`` holds the same
defaults (``tests/unit/test_config_defaults.py``). Uses rclpy through ``ParamSpec``.
"""

from __future__ import annotations

from biped_common.cpu_latency import MAX_LATENCY_US
from biped_common.params_ros import ParamSpec, specs_for_dataclass
from biped_common.qos_ros import RELIABILITY_CHOICES
from biped_sim.contact import PadParams
from biped_sim.fallback import FALLBACKS
from biped_sim.simulator import SimParams

NODE_NAME = 'biped_sim'
MODES = ('lockstep', 'realtime')
ON_COMMAND_LOSS = ('continue', 'stop')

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
NODE_SPECS = [
    ParamSpec('mode', 'lockstep', 'lockstep: wait for the command answering each state; '
              'realtime: wall-clock paced, latest command held', choices=MODES),
    ParamSpec('ground_step_x', (), 'x where each ground step starts [m], strictly increasing',
              low=-1.0e3, high=1.0e3, element=float),
    ParamSpec('ground_step_height', (), 'ground height from the matching ground_step_x on [m]',
              low=-1.0, high=1.0, element=float),
    ParamSpec('initial.hip_height', 0.58, 'initial hip axis height above z = 0 [m]',
              low=0.05, high=2.0),
    ParamSpec('initial.foot_x', (0.0, 0.0), 'initial sole-centre x of the left, right foot [m]',
              low=-10.0, high=10.0, length=2),
    ParamSpec('initial.base_x', 0.0, 'initial hip axis x [m] (ignored if center_com)',
              low=-10.0, high=10.0),
    ParamSpec('initial.center_com', False, 'place the hip so the centre of mass is above the '
              'middle of the feet (static equilibrium)'),
    ParamSpec('initial.drop_height', 0.0, 'lift the standing pose by this much: the robot '
              'drops onto its pads [m]', low=0.0, high=1.0),
    ParamSpec('command_timeout', 1.0, 'wall time to wait for a command after the first one [s]',
              low=1.0e-3, high=3600.0),
    ParamSpec('timeout_fallback', 'damped_hold', 'torque applied when a command is missing: '
              'zero_torque | hold_last | damped_hold', choices=FALLBACKS),
    ParamSpec('on_command_loss', 'continue', 'after command_timeout without a command: '
              'continue (simulate on with the fallback) | stop (exit code 3)',
              choices=ON_COMMAND_LOSS),
    ParamSpec('lost_step_period', 0.01, 'lockstep, commands lost: wall time between fallback '
              'steps (a returning controller has this long to answer a state) [s]',
              low=1.0e-4, high=60.0),
    ParamSpec('realtime_max_hold_steps', 0, 'realtime: hold a command at most this many control '
              'periods past its stamp, then apply the fallback (0 = until command_timeout)',
              low=0, high=10 ** 9),
    ParamSpec('fallback_damping', 5.0, 'joint damping of damped_hold [N m s/rad]',
              low=0.0, high=1.0e3),
    ParamSpec('duration', 0.0, 'simulated time after which the node exits 0 [s]; 0 = forever',
              low=0.0, high=1.0e7),
    ParamSpec('real_time_factor', 1.0, 'realtime mode: simulated seconds per wall second',
              low=0.01, high=100.0),
    ParamSpec('realtime_wait_for_command', True, 'realtime mode: hold state 0 until the first '
              'command arrives'),
    ParamSpec('startup_republish_period', 0.5, 're-publish state 0 this often until the first '
              'command [s]', low=0.01, high=60.0),
    ParamSpec('clock_period', 0.01, 'publish /clock with the first state at or after each '
              'multiple of this simulated time, and with the last state of a run [s]; '
              '0 = with every state', low=0.0, high=3600.0),
    ParamSpec('status_period', 0.5, 'period of /sim/status [s]', low=0.05, high=60.0),
    ParamSpec('min_subscribers', 0, 'lockstep: hold the first state until every state topic has '
              'this many subscribers (2 with a recorder, so it misses nothing)', low=0, high=100),
    ParamSpec('progress_period', 1.0, 'log "t_sim=..." every this many simulated seconds '
              '(0 = never)', low=0.0, high=1e6),
    ParamSpec('fast_cdr', True, 'publish the state as CDR bytes and decode /joint_commands '
              'from raw bytes (biped_common.fastcdr); false: rclpy message objects (same '
              'messages, slower)'),
    ParamSpec('qos_reliability', 'reliable', 'subscription to /joint_commands: reliable, or '
              'best_effort (realtime over a lossy link: lost commands are not retransmitted; '
              'the state publishers stay reliable)', choices=RELIABILITY_CHOICES),
    ParamSpec('cpu_latency_us', -1, 'hold this CPU wake-up latency bound (Linux PM QoS, '
              '/dev/cpu_dma_latency, needs root) while the node runs [us]: 0 keeps idle cores '
              'polling, ~40 % faster lockstep in 3 processes on a VM; -1 = no request',
              low=-1, high=MAX_LATENCY_US),
]
SIM_SPECS = specs_for_dataclass(SimParams, SIM_TABLE)
PAD_SPECS = specs_for_dataclass(PadParams, PAD_TABLE, prefix='pad.')
ALL_SPECS = SIM_SPECS + PAD_SPECS + NODE_SPECS
