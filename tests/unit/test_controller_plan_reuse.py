"""A controller restarted on a new simulator run reuses its gait plan (planning a long walk
takes seconds): the reused plan gives the same run, torque for torque, as a fresh one."""

from __future__ import annotations

import numpy as np
import pytest

from biped_bringup.scenarios import get_scenario
from biped_gait_phase.detector import DetectorParams, GaitPhaseDetector
from biped_impedance_controller.controller import ControllerInput, WalkingController
from biped_impedance_controller.gait import GaitParams
from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.simulator import SimParams, Simulator


def _torques(controller: WalkingController, duration_s: float) -> np.ndarray:
    """The closed loop of the core (simulator, detector, ``controller``): torques (n, 6)."""
    scenario = get_scenario('flat')
    sim = Simulator(model=BipedModel(), pad=PadParams(), ground=scenario.ground,
                    params=SimParams())
    detector = GaitPhaseDetector(DetectorParams())
    out = []
    for _ in range(int(round(duration_s / sim.params.control_period))):
        reading = sim.contact_reading()
        legs = detector.update(sim.t, reading.foot_load('left'), reading.foot_load('right')).legs
        phase = {leg: legs[leg].phase.value for leg in ('left', 'right')}
        tau = controller.update(ControllerInput(sim.t, sim.q, sim.v, reading.wrench, phase))
        out.append(tau.copy())
        sim.advance(tau)
    return np.array(out)


def test_a_plan_used_by_a_run_gives_the_next_run_the_same_torques():
    gait = get_scenario('flat').gait
    first = WalkingController(gait=gait)
    _torques(first, 1.2)   # a run uses the plan: lift-offs, strikes, references
    assert first.strikes and first.next_step == 2
    again = WalkingController(gait=gait, model=first.model, plan=first.plan)
    assert again.plan is first.plan
    fresh = WalkingController(gait=gait)
    np.testing.assert_array_equal(_torques(again, 1.2), _torques(fresh, 1.2))


def test_a_plan_for_other_gait_parameters_is_refused():
    plan = WalkingController(gait=GaitParams()).plan
    with pytest.raises(ValueError, match='other gait parameters'):
        WalkingController(gait=GaitParams(n_steps=3), plan=plan)
