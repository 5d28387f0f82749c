"""The closed loop without ROS: simulator, gait-phase detector and controller called in order.

This is exactly what the three nodes do in lockstep (state k -> phase k -> command k -> step),
minus DDS and message conversion: the controller is the node's own core
(:meth:`ControllerCore.control`, the supervisor around the control law), the detector the
gait-phase node's, and the simulator steps through its node's supervisor
(:class:`biped_sim.supervisor.SimSupervisor`, lockstep, each command answering the state).
Tests use it for fast acceptance checks of the control law and the benchmarks for the pure-core
real-time factor. No rclpy import.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from biped_gait_phase.detector import DetectorParams, GaitPhaseDetector
from biped_impedance_controller.controller import ControllerParams, WalkingController
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.supervisor import ControllerCore, SupervisorParams
from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.ground import GroundProfile
from biped_sim.simulator import SimParams, SimulationDiverged, Simulator
from biped_sim.supervisor import Diverged, SimSupervisor
from biped_sim.supervisor import SupervisorParams as SimSupervisorParams
from biped_bringup.scenarios import Scenario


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

    def arrays(self) -> dict[str, np.ndarray]:
        return {'t': np.array(self.t), 'q': np.array(self.q),
                'compression': np.array(self.compression),
                'vertical_force': np.array(self.vertical_force),
                'phase': np.array(self.phase), 'tau': np.array(self.tau)}


def run_core_loop(scenario: Scenario, mode: str, duration: float, record: bool = True,
                  controller_overrides: dict | None = None) -> tuple[CoreLog, WalkingController]:
    """Run ``scenario`` with controller ``mode`` for ``duration`` simulated seconds."""
    perf = time.perf_counter
    t_setup = perf()
    model = BipedModel()
    sim = Simulator(model=model, pad=PadParams(), ground=scenario.ground,
                    params=SimParams())
    detector = GaitPhaseDetector(DetectorParams())
    overrides = dict(controller_overrides or {})
    params = ControllerParams(mode=mode, **overrides)
    controller = WalkingController(params, scenario.gait, BipedModel())
    core = ControllerCore(params, scenario.gait, SupervisorParams(), controller)
    control = core.control
    # the wall clock plays no part in lockstep: every time given is 0
    stepper = SimSupervisor(sim, SimSupervisorParams(progress_period=0.0), lambda: 0.0, 0.0)
    log = CoreLog()
    n_ticks = int(round(duration / sim.params.control_period))
    t_loop = perf()
    log.setup_s = t_loop - t_setup
    for _ in range(n_ticks):
        reading = sim.contact_reading()
        t0 = perf()
        out = detector.update(sim.t, reading.foot_load('left'), reading.foot_load('right'))
        t1 = perf()
        phase = {leg: out.legs[leg].phase.value for leg in ('left', 'right')}
        tau = control(round(sim.t * 1e9), sim.q, sim.v, reading.wrench, phase, sim.t)
        t2 = perf()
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
    log.loop_s = perf() - t_loop
    log.joint_limit_steps, log.body_contact_steps = sim.joint_limit_steps, sim.body_contact_steps
    return log, controller


__all__ = ['run_core_loop', 'CoreLog', 'GaitParams', 'GroundProfile']
