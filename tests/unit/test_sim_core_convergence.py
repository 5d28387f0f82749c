"""The default step converges: a 2 s drop-and-stand agrees with a run at a 10x smaller step.

Scenario: the balanced standing posture released 2 cm above the pads, joints held by PD
(hip/knee 2000 N m/rad, ankle 300 N m/rad) computed once per 1 ms control period in both runs,
so the runs differ only in the physics step. Tolerances (about 2x what was measured at
dt = 0.5 ms, see docs/model.md) and why they are meaningful:

* base height 0.3 mm, angles 0.3 mrad: 15 % / 2 % of the pad's static squeeze (1.96 mm) and of
  the rocking amplitude (~15 mrad);
* vertical point forces 8 N at the impact peak (~180 N, i.e. 4.4 %, the impact lasts a few
  steps) and 0.6 N (1.5 % of the 39 N static point load) once settled after 0.5 s;
* horizontal toe forces 10 N during the impact transient, 0.1 N settled.
"""

from __future__ import annotations

import numpy as np

from biped_model.dynamics import BipedModel
from biped_model.params import RobotParams
from biped_sim.simulator import SimParams, Simulator, standing_state

KP = np.array([2000.0, 2000.0, 300.0] * 2)
KD = np.array([20.0, 20.0, 1.5] * 2)


def run(params: SimParams, duration: float = 2.0) -> np.ndarray:
    sim = Simulator(params=params)
    q0, v0 = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    q = q0.copy()
    q[1] += 0.02
    sim.reset(q, v0)
    log = []
    for _ in range(int(round(duration / params.control_period))):
        sim.advance(KP * (q0[3:] - sim.q[3:]) - KD * sim.v[3:])
        r = sim.contact_reading()
        log.append(np.r_[sim.q, r.vertical_force, r.horizontal_force])
    return np.array(log)


def test_default_step_agrees_with_a_ten_times_smaller_step():
    coarse = SimParams()
    fine = SimParams(dt=coarse.dt / 10, steps_per_control=coarse.steps_per_control * 10)
    assert fine.control_period == coarse.control_period
    a, b = run(coarse), run(fine)
    d = np.abs(a - b)
    settled = int(round(0.5 / coarse.control_period))
    assert b[:, 9:13].max() > 150.0  # there was an impact
    assert d[:, 1].max() < 3e-4
    assert d[:, 0].max() < 3e-4
    assert d[:, 2:9].max() < 3e-4
    assert d[:, 9:13].max() < 8.0
    assert d[settled:, 9:13].max() < 0.6
    assert d[:, 13:15].max() < 10.0
    assert d[settled:, 13:15].max() < 0.1


def _free_flight(gravity: float, duration: float = 0.3) -> tuple[float, float, Simulator]:
    # joint stops off: these fast joint motions leave the joint ranges, and the stops' damping
    # is not the integrator's energy error under test (tests/unit/test_joint_limits.py tests them)
    sim = Simulator(params=SimParams(gravity=gravity, joint_limit_stiffness=0.0))
    q, _ = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    q[1] += 1.5
    v = np.array([0.3, 0.5, 1.0, -3.0, 4.0, 2.0, 2.5, -1.5, 3.0])
    sim.reset(q, v)
    model = BipedModel(RobotParams(gravity=gravity))
    e0 = model.kinetic_energy(q, v) + model.potential_energy(q)
    worst = 0.0
    for _ in range(int(round(duration / sim.params.control_period))):
        sim.advance(np.zeros(6))
        e = model.kinetic_energy(sim.q, sim.v) + model.potential_energy(sim.q)
        worst = max(worst, abs(e - e0))
    assert not sim.contact_reading().in_contact.any()
    return worst, model.kinetic_energy(q, v), sim


def test_free_flight_energy_without_gravity():
    """No contact, torques or gravity: the symplectic step keeps E within 2e-3 of E_kin.

    Measured 8e-4 over 0.3 s of fast joint motion (the energy of symplectic Euler oscillates by
    O(dt) without drifting).
    """
    worst, e_kin, _ = _free_flight(0.0)
    assert worst < 2e-3 * e_kin


def test_free_flight_energy_with_gravity():
    """Under gravity Euler's position lags by dt g t / 2, an energy error of dt W g t / 2.

    That known first-order term (0.115 J after 0.3 s at 0.5 ms, out of 69 J of potential
    energy converted) is the bound, plus the gravity-free allowance.
    """
    worst, e_kin, sim = _free_flight(9.81)
    weight = sim.model.params.total_mass * 9.81
    assert worst < 0.6 * sim.params.dt * weight * 9.81 * sim.t + 2e-3 * e_kin
