"""The simulator node's parameters: each one's default, range and description.

``SIM_SPECS``, ``PAD_SPECS``, ``SENSOR_SPECS`` and the ground steps come from
:mod:`biped_sim.sim_params` (the pure dataclasses' tables, shared with the pure closed loop);
``NODE_SPECS`` are the node's own (protocol, pacing, start-up, messages; the ground steps
too). ``config/biped_sim.yaml`` holds the same defaults (``tests/unit/test_config_defaults.py``).
"""

from __future__ import annotations

from biped_common.cpu_latency import MAX_LATENCY_US
from biped_common.params_ros import ParamSpec
from biped_common.qos_ros import RELIABILITY_CHOICES
from biped_sim.fallback import FALLBACKS
from biped_sim.sim_params import (  # noqa: F401 -- the node and the tests import them from here
    GROUND_SPECS, PAD_SPECS, PAD_TABLE, SENSOR_SPECS, SENSOR_TABLE, SIM_SPECS, SIM_TABLE,
)

NODE_NAME = 'biped_sim'
MODES = ('lockstep', 'realtime')
ON_COMMAND_LOSS = ('continue', 'stop')

NODE_SPECS = [
    ParamSpec('mode', 'lockstep', 'lockstep: wait for the command answering each state; '
              'realtime: wall-clock paced, latest command held', choices=MODES),
    *GROUND_SPECS,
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
ALL_SPECS = SIM_SPECS + PAD_SPECS + SENSOR_SPECS + NODE_SPECS
