"""The simulator node's parameters: each one's default, range and description. No rclpy.

``SUPERVISOR_SPECS`` comes from the pure dataclass :class:`SupervisorParams` with the ranges and
descriptions of the table here; ``SIM_SPECS``, ``PAD_SPECS``, ``SENSOR_SPECS`` and the ground
steps from :mod:`biped_sim.sim_params` (no rclpy: the pure closed loop takes the same names);
``NODE_SPECS`` are the shell's own (ground, initial pose, start-up, messages, summary file).
``config/biped_sim.yaml`` holds the same defaults (``tests/unit/test_config_defaults.py``).
"""

from __future__ import annotations

import os

import numpy as np

from biped_common.cpu_latency import MAX_LATENCY_US, CpuLatencyError, CpuLatencyRequest
from biped_common.params import ParameterError, ParamSpec, build_dataclass, specs_for_dataclass
from biped_common.topics import RELIABILITY_CHOICES
from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.fallback import FALLBACKS
from biped_sim.ground import GroundProfile
from biped_sim.sim_params import (  # noqa: F401 -- the node and the tests import them here
    GROUND_SPECS, PAD_SPECS, PAD_TABLE, SENSOR_SPECS, SENSOR_TABLE, SIM_SPECS, SIM_TABLE,
    ground_from_values,
)
from biped_sim.simulator import SimParams, Simulator, standing_state
from biped_sim.supervisor import MODES, ON_COMMAND_LOSS, SupervisorParams

NODE_NAME = 'biped_sim'


def summary_file_problem(value: str) -> str | None:
    """Why ``summary_file`` cannot be written (its directory is missing or read-only)."""
    if not value:
        return None
    folder = os.path.dirname(os.path.abspath(value))
    if not os.path.isdir(folder):
        return f'directory {folder} does not exist'
    if not os.access(folder, os.W_OK):
        return f'directory {folder} is not writable'
    return None


SUPERVISOR_TABLE = {
    'mode': dict(description='lockstep: wait for the command answering each state; '
                 'realtime: wall-clock paced, latest command held', choices=MODES),
    'command_timeout': dict(description='wall time to wait for a command after the first one '
                            '[s]', low=1.0e-3, high=3600.0),
    'timeout_fallback': dict(description='torque applied when a command is missing: '
                             'zero_torque | hold_last | damped_hold', choices=FALLBACKS),
    'on_command_loss': dict(description='after command_timeout without a command: continue '
                            '(simulate on with the fallback) | stop (exit code 3)',
                            choices=ON_COMMAND_LOSS),
    'realtime_max_hold_steps': dict(description='realtime: hold a command at most this many '
                                    'control periods past its stamp, then apply the fallback '
                                    '(0 = until command_timeout)', low=0, high=10 ** 9),
    'fallback_damping': dict(description='joint damping of damped_hold [N m s/rad]',
                             low=0.0, high=1.0e3),
    'fallback_effort_limit': dict(description='bound of the torque damped_hold holds on each '
                                  'joint [N m]; the default, about twice what holds the '
                                  "robot's weight on one leg, holds it and no more; the hold "
                                  'fades out within 0.1 rad of a joint stop',
                                  low=1.0e-3, high=1.0e4),
    'duration': dict(description='simulated time after which the node exits 0 [s]; 0 = '
                     'unlimited', low=0.0, high=1.0e7),
    'real_time_factor': dict(description='realtime mode: simulated seconds per wall second',
                             low=0.01, high=100.0),
    'realtime_wait_for_command': dict(description='realtime mode: hold state 0 until the first '
                                      'command arrives'),
    'startup_republish_period': dict(description='re-publish state 0 this often until the '
                                     'first command [s]', low=0.01, high=60.0),
    'status_period': dict(description='period of /sim/status [s]', low=0.05, high=60.0),
    'progress_period': dict(description='log "t_sim=..." every this many simulated seconds '
                            '(0 = never)', low=0.0, high=1e6),
}
NODE_SPECS = [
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
    ParamSpec('lost_step_period', 0.01, 'lockstep, commands lost: wall time between fallback '
              'steps (a returning controller has this long to answer a state) [s]',
              low=1.0e-4, high=60.0),
    ParamSpec('clock_period', 0.01, 'publish /clock with the first state at or after each '
              'multiple of this simulated time, and with the last state of a run [s]; '
              '0 = with every state', low=0.0, high=3600.0),
    ParamSpec('min_subscribers', 0, 'lockstep: hold the first state until every state topic has '
              'this many subscribers (2 with a recorder, so it misses nothing)', low=0, high=100),
    ParamSpec('summary_file', '', 'write the end-of-run summary (biped_sim.supervisor.'
              'RunSummary) as JSON to this file; empty = none (the final /sim/status carries '
              'it as run_summary either way)', check=summary_file_problem),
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
SUPERVISOR_SPECS = specs_for_dataclass(SupervisorParams, SUPERVISOR_TABLE)
ALL_SPECS = SIM_SPECS + PAD_SPECS + SENSOR_SPECS + SUPERVISOR_SPECS + NODE_SPECS


def initial_state(model: BipedModel, pad: PadParams, sim: SimParams,
                  values: dict) -> tuple[GroundProfile, np.ndarray, np.ndarray]:
    """The ground and the initial state ``(q0 (9,), v0 (9,))`` the parameters describe; a
    ground or pose they cannot make is a :class:`ParameterError` naming the parameter."""
    ground = ground_from_values(values)
    base_x = None if values['initial.center_com'] else values['initial.base_x']
    try:
        q0, v0 = standing_state(model, pad, ground, hip_height=values['initial.hip_height'],
                                foot_x=tuple(values['initial.foot_x']), base_x=base_x,
                                gravity=sim.gravity)
    except ValueError as exc:
        if 'straddle' in str(exc):
            raise ParameterError('initial.foot_x', values['initial.foot_x'], str(exc)) from None
        # out of reach: the hip height, the feet and the hip's x decide it together
        where = ('initial.center_com = true' if base_x is None
                 else f"initial.base_x = {values['initial.base_x']!r}")
        raise ParameterError(
            'initial.hip_height', values['initial.hip_height'],
            f"no standing pose with initial.foot_x = {list(values['initial.foot_x'])} and "
            f'{where}: {exc}') from None
    q0 = np.array(q0, dtype=float)
    q0[1] += values['initial.drop_height']
    return ground, q0, v0


def cpu_latency_request(latency_us: int) -> CpuLatencyRequest | None:
    """Hold the ``cpu_latency_us`` bound until released (None: -1, no request); a bound the
    kernel refuses is a :class:`ParameterError` naming the cause."""
    if latency_us < 0:
        return None
    try:
        return CpuLatencyRequest(latency_us)
    except CpuLatencyError as exc:
        raise ParameterError('cpu_latency_us', latency_us, str(exc)) from None


def build_simulation(values: dict) -> tuple[Simulator, SupervisorParams]:
    """The simulator at its initial state and the supervisor's parameters, from the node's
    declared parameter ``values``; a bad value is a :class:`ParameterError`."""
    sim_params = build_dataclass(SimParams, SIM_SPECS, values)
    pad = build_dataclass(PadParams, PAD_SPECS, values)
    supervisor = build_dataclass(SupervisorParams, SUPERVISOR_SPECS, values)
    model = BipedModel()
    ground, q0, v0 = initial_state(model, pad, sim_params, values)
    return Simulator(model, pad, ground, sim_params, q0, v0), supervisor
