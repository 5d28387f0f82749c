"""The closed loop without ROS: simulator, gait-phase detector and controller called in order.

This is exactly what the three nodes do in lockstep (state k -> phase k -> command k -> step),
minus DDS and message conversion: the controller is the node's own core
(:meth:`ControllerCore.control`, the supervisor around the control law), the detector the
gait-phase node's, and the simulator steps through its node's supervisor
(:class:`biped_sim.supervisor.SimSupervisor`, lockstep, each command answering the state).
Tests use it for fast acceptance checks of the control law, the benchmarks for the pure-core
real-time factor and the sweep engine's core backend for footing maps
(:mod:`biped_bringup.footing`). No rclpy import.

Parameters: ``overrides`` takes per-node parameters in the SAME dotted names as the ROS nodes
(``{'biped_sim': {'pad.k_v': 3e4, 'sensor.noise_n': 2.0, 'ground_step_x': [0.17], ...},
'biped_impedance_controller': {'modulation_damping_ratio': 10.0, 'gait.touchdown_speed_m_s':
0.3}, 'biped_gait_phase': {'make_threshold_n': 12.0}}``), checked against the same parameter
specs the nodes declare (:mod:`biped_sim.sim_params`,
:mod:`biped_impedance_controller.controller_params`, :mod:`biped_gait_phase.gait_phase_params`)
and built into the same dataclasses. The defaults are the scenario's (its gait and ground). The
simulator node's protocol, pacing and start-up parameters have no meaning here: the run starts
standing balanced at the gait's hip height, as ``biped-walk`` starts it. A bad name or value
raises :class:`~biped_common.params.ParameterError` (one line naming it).

The foot force sensor model (:mod:`biped_sim.sensors`) sits where the simulator node applies
it: between the simulator's exact reading and what the detector and controller read (and what
is logged, as ``/foot_contacts`` records it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from biped_common.params import (
    ParameterError, build_dataclass, specs_for_dataclass, values_with_overrides,
)
from biped_gait_phase.detector import DetectorParams, GaitPhaseDetector
from biped_gait_phase.gait_phase_params import DETECTOR_SPECS
from biped_impedance_controller.controller import ControllerParams, WalkingController
from biped_impedance_controller.controller_params import CONTROLLER_TABLE, GAIT_TABLE
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.supervisor import ControllerCore, SupervisorParams
from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.ground import GroundProfile
from biped_sim.sensors import ForceSensor, SensorParams
from biped_sim.sim_params import (
    GROUND_SPECS, PAD_SPECS, SENSOR_SPECS, SIM_SPECS, ground_from_values,
)
from biped_sim.simulator import SimParams, SimulationDiverged, Simulator, standing_state
from biped_sim.supervisor import Diverged, SimSupervisor
from biped_sim.supervisor import SupervisorParams as SimSupervisorParams
from biped_bringup.scenarios import Scenario

#: the nodes whose parameters the pure loop takes (ROS node names)
NODES = ('biped_sim', 'biped_impedance_controller', 'biped_gait_phase')


@dataclass(frozen=True)
class CoreSetup:
    """The parameter sets of one core-loop run, as the three nodes would build them."""

    sim: SimParams
    pad: PadParams
    sensor: SensorParams
    ground: GroundProfile
    controller: ControllerParams
    gait: GaitParams
    detector: DetectorParams


def core_setup(scenario: Scenario, mode: str, overrides: dict | None = None,
               controller_overrides: dict | None = None) -> CoreSetup:
    """The dataclasses for ``scenario`` and controller ``mode`` with the per-node ``overrides``
    (node name -> {dotted parameter name: value}) applied; ParameterError for a bad one.

    ``controller_overrides`` (ControllerParams field -> value) is the older form of the
    controller's overrides; ``overrides['biped_impedance_controller']`` wins over it.
    """
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(NODES))
    if unknown:
        raise ParameterError(unknown[0], overrides[unknown[0]],
                             f"unknown node (expected one of {', '.join(NODES)})")
    sim_o = dict(overrides.get('biped_sim') or {})
    ctl_o = dict(overrides.get('biped_impedance_controller') or {})
    det_o = dict(overrides.get('biped_gait_phase') or {})

    ground_specs = [replace(s, default=tuple(float(x) for x, _ in scenario.ground.steps))
                    if s.name == 'ground_step_x' else
                    replace(s, default=tuple(float(h) for _, h in scenario.ground.steps))
                    for s in GROUND_SPECS]
    sim_specs = SIM_SPECS + PAD_SPECS + SENSOR_SPECS + ground_specs
    values = values_with_overrides(sim_specs, sim_o, 'biped_sim in the pure loop (it takes '
                                   'SimParams, pad.*, sensor.*, ground_step_*)')
    ground = ground_from_values(values)   # the simulator node's rule
    sim = build_dataclass(SimParams, SIM_SPECS, values)
    pad = build_dataclass(PadParams, PAD_SPECS, values)
    sensor = build_dataclass(SensorParams, SENSOR_SPECS, values)

    base = ControllerParams(mode=mode, **dict(controller_overrides or {}))
    c_specs = specs_for_dataclass(ControllerParams, CONTROLLER_TABLE, instance=base)
    g_specs = specs_for_dataclass(GaitParams, GAIT_TABLE, prefix='gait.',
                                  instance=scenario.gait)
    values = values_with_overrides(c_specs + g_specs, ctl_o, 'biped_impedance_controller')
    controller = build_dataclass(ControllerParams, c_specs, values)
    gait = build_dataclass(GaitParams, g_specs, values)

    values = values_with_overrides(DETECTOR_SPECS, det_o, 'biped_gait_phase')
    detector = build_dataclass(DetectorParams, DETECTOR_SPECS, values)
    return CoreSetup(sim, pad, sensor, ground, controller, gait, detector)


@dataclass
class CoreLog:
    """Per-step record of a core-loop run (arrays of shape (n,) or (n, k))."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    compression: list = field(default_factory=list)      # (n, 4)
    vertical_force: list = field(default_factory=list)   # (n, 4)
    phase: list = field(default_factory=list)            # (n, 2) strings
    tau: list = field(default_factory=list)              # (n, 6)
    timing: dict = field(default_factory=lambda: {'physics': [], 'detector': [],
                                                  'controller': []})
    setup_s: float = 0.0   #: wall time building simulator, detector, controller (gait plan) [s]
    loop_s: float = 0.0    #: wall time of the loop itself [s]
    joint_limit_steps: int = 0   #: physics steps with a joint on its stop (Simulator's count)
    body_contact_steps: int = 0  #: physics steps with a knee, the hip or the torso on the ground
    #: the detector's heel strikes (leg, t_strike [s], load [N]), as /heel_strike carries them
    heel_strikes: list = field(default_factory=list)
    setup: CoreSetup | None = None   #: the parameter sets the run used

    def arrays(self) -> dict[str, np.ndarray]:
        return {'t': np.array(self.t), 'q': np.array(self.q),
                'compression': np.array(self.compression),
                'vertical_force': np.array(self.vertical_force),
                'phase': np.array(self.phase), 'tau': np.array(self.tau)}


def run_core_loop(scenario: Scenario, mode: str, duration: float, record: bool = True,
                  controller_overrides: dict | None = None,
                  overrides: dict | None = None,
                  stop: Callable[[float, np.ndarray], bool] | None = None
                  ) -> tuple[CoreLog, WalkingController]:
    """Run ``scenario`` with controller ``mode`` for ``duration`` simulated seconds.

    ``overrides``: per-node parameters in the nodes' names (module docstring);
    ``controller_overrides``: ControllerParams fields (the older form). ParameterError for a
    bad name or value, before anything runs. ``stop(t, q)``, called after each tick with the
    new time [s] and state, ends the run early when it returns True (e.g. a while after a
    fall, :func:`biped_bringup.footing.run_footing_cell`).
    """
    perf = time.perf_counter
    t_setup = perf()
    setup = core_setup(scenario, mode, overrides, controller_overrides)
    model = BipedModel()
    # biped-walk starts the simulator standing balanced at the gait's hip height
    q0, _ = standing_state(model, setup.pad, setup.ground, hip_height=setup.gait.hip_height_m,
                           base_x=None, gravity=setup.sim.gravity)
    sim = Simulator(model=model, pad=setup.pad, ground=setup.ground, params=setup.sim, q0=q0)
    sensor = ForceSensor(setup.sensor, sim.params.control_period,
                         0.5 * model.params.foot_length)
    detector = GaitPhaseDetector(setup.detector)
    controller = WalkingController(setup.controller, setup.gait, BipedModel())
    core = ControllerCore(setup.controller, setup.gait, SupervisorParams(), controller)
    control = core.control
    # the wall clock plays no part in lockstep: every time given is 0
    stepper = SimSupervisor(sim, SimSupervisorParams(progress_period=0.0), lambda: 0.0, 0.0)
    log = CoreLog(setup=setup)
    n_ticks = int(round(duration / sim.params.control_period))
    t_loop = perf()
    log.setup_s = t_loop - t_setup
    for k in range(n_ticks):
        reading = sensor.read(k, sim.contact_reading())
        t0 = perf()
        out = detector.update(sim.t, reading.foot_load('left'), reading.foot_load('right'))
        t1 = perf()
        phase = {leg: out.legs[leg].phase.value for leg in ('left', 'right')}
        tau = control(round(sim.t * 1e9), sim.q, sim.v, reading.wrench, phase, sim.t)
        t2 = perf()
        for e in out.heel_strikes:
            log.heel_strikes.append((e.leg, e.t_strike, e.load_n))
        if record:
            log.t.append(sim.t)
            log.q.append(sim.q)
            log.compression.append(reading.compression.copy())
            log.vertical_force.append(reading.vertical_force.copy())
            log.phase.append((phase['left'], phase['right']))
            log.tau.append(tau.copy())
        events = stepper.command(stepper.k_ns, tau, 0.0)
        if stepper.finished:
            raise SimulationDiverged(next(e.why for e in events if isinstance(e, Diverged)))
        t3 = perf()
        log.timing['detector'].append(t1 - t0)
        log.timing['controller'].append(t2 - t1)
        log.timing['physics'].append(t3 - t2)
        if stop is not None and stop(sim.t, sim.q):
            break
    log.loop_s = perf() - t_loop
    log.joint_limit_steps, log.body_contact_steps = sim.joint_limit_steps, sim.body_contact_steps
    return log, controller


__all__ = ['run_core_loop', 'core_setup', 'CoreLog', 'CoreSetup', 'GaitParams', 'GroundProfile',
           'NODES']
