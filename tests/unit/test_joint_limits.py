"""Joint stops (biped_sim.joint_limits): closed-form equilibrium, passivity, no effect inside the
limits, stability at the largest step, one source of limits with the URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from biped_bringup.core_loop import run_core_loop
from biped_bringup.scenarios import get_scenario
from biped_model.kinematics import standing_configuration
from biped_model.params import JOINT_NAMES, joint_limit_bounds
from biped_model.urdf import robot_urdf
from biped_sim.joint_limits import JointStops, stop_directions, stop_torques
from biped_sim.simulator import SimParams, Simulator

LOWER, UPPER = (np.array(b) for b in joint_limit_bounds())
KNEE = 1          # l_knee_pitch in the (6,) joint vectors
K_S, D_S = SimParams().joint_limit_stiffness, SimParams().joint_limit_damping


def floating(params: SimParams | None = None, knee: float = 0.5,
             knee_rate: float = 0.0) -> Simulator:
    """The robot 1 m in the air (no pad touches), without gravity unless ``params`` says."""
    params = params or SimParams(gravity=0.0)
    q = standing_configuration(Simulator().model.params, 1.5, (0.0, 0.0), (1.0, 1.0))
    q[3 + KNEE] = knee
    v = np.zeros(9)
    v[3 + KNEE] = knee_rate
    sim = Simulator(params=params)
    sim.reset(q, v)
    assert not sim.contact_reading().in_contact.any()
    return sim


def energy(sim: Simulator) -> float:
    return sim.model.kinetic_energy(sim.q, sim.v)


def test_knee_pressed_on_its_stop_settles_at_the_closed_form_deflection():
    """Static equilibrium: a constant -tau on the knee rests at q = q_lo - tau / k_s."""
    sim = floating()
    tau = np.zeros(6)
    tau[KNEE] = -50.0
    for _ in range(3000):
        sim.advance(tau)
    assert sim.q[3 + KNEE] == pytest.approx(LOWER[KNEE] - 50.0 / K_S, abs=1e-6)
    assert abs(sim.v[3 + KNEE]) < 1e-6
    assert stop_torques(sim.stops, sim.q, sim.v)[KNEE] == pytest.approx(50.0, rel=1e-4)
    assert sim.joint_limit_steps > 0


def test_stop_is_passive_and_rebounds_slower():
    """A knee thrown at its stop without torques (gravity off, no contact): the stop adds no
    energy, the damper takes some, the knee turns back. Symplectic Euler itself lets the kinetic
    energy of the free multibody wander by ~1e-5 (measured: 6.8e-6 of it here, stops off)."""
    sim = floating(knee=0.2, knee_rate=-5.0)
    e0 = energy(sim)
    rates, energies = [], []
    for _ in range(400):
        sim.step(np.zeros(6))
        energies.append(energy(sim) / e0)
        rates.append(sim.v[3 + KNEE])
        assert sim.q[3 + KNEE] >= LOWER[KNEE] - 0.05
    assert max(energies) < 1.0 + 2e-5
    assert max(rates) > 0.0                     # it bounced off the stop
    assert energies[-1] < 0.95                  # and the damper took energy
    assert LOWER[KNEE] <= sim.q[3 + KNEE] <= UPPER[KNEE]
    assert 0 < sim.joint_limit_steps < 50       # a few ms on the stop


def test_no_stop_inside_the_limits_gives_identical_steps():
    """Joints in range: the stops add nothing, bit for bit (a walk is unchanged by them)."""
    on = floating(knee=1.0, knee_rate=2.0)
    off = floating(SimParams(gravity=0.0, joint_limit_stiffness=0.0), knee=1.0, knee_rate=2.0)
    tau = np.array([0.5, -0.3, 0.01, -0.5, 0.3, -0.01])
    for _ in range(200):
        on.advance(tau)
        off.advance(tau)
        assert np.all((off.q[3:] > LOWER) & (off.q[3:] < UPPER))
    assert np.array_equal(on.q, off.q) and np.array_equal(on.v, off.v)
    assert on.joint_limit_steps == 0


def test_stops_off_let_the_joint_through():
    sim = floating(SimParams(gravity=0.0, joint_limit_stiffness=0.0), knee=0.2, knee_rate=-5.0)
    for _ in range(400):
        sim.step(np.zeros(6))
    assert sim.q[3 + KNEE] < LOWER[KNEE] - 0.5
    assert sim.joint_limit_steps == 0


def test_stiff_stop_is_stable_at_the_largest_step():
    """Implicit spring and damper: a 1e6 N m/rad stop on the light ankle (~1e-3 kg m^2 effective
    inertia) at dt = 10 ms, where an explicit spring would need k dt^2 < 4 I + 2 d dt."""
    params = SimParams(dt=0.01, steps_per_control=1, gravity=0.0, joint_limit_stiffness=1.0e6)
    sim = floating(params)
    q, v = sim.q, sim.v
    v[3 + 2] = -20.0          # l_ankle towards its lower limit
    sim.reset(q, v)
    for _ in range(300):
        sim.step(np.zeros(6))
    assert np.all(np.isfinite(sim.q))
    assert LOWER[2] - 0.01 <= sim.q[3 + 2] <= UPPER[2]
    assert abs(sim.v[3 + 2]) < 1.0


def test_stop_directions_sign_and_clamp():
    stops = JointStops.urdf(K_S, D_S)
    q, v = np.zeros(9), np.zeros(9)
    q[3 + KNEE] = LOWER[KNEE] - 0.01          # 10 mrad past the lower knee limit
    q[3 + 0] = UPPER[0] + 0.02                # 20 mrad past the upper hip limit
    dirs, rates = stop_directions(stops, q.tolist(), v.tolist(), 1e-3)
    assert rates == [0.0, 0.0]                # the joints' rates along the rows: at rest
    assert sorted(d[1] for d in dirs) == [(3,), (4,)]
    by_col = {d[1]: d for d in dirs}
    assert by_col[(4,)][0][4] == 1.0 and by_col[(3,)][0][3] == -1.0   # pushes back into range
    assert by_col[(4,)][2] == pytest.approx(K_S * 0.01)
    assert stop_torques(stops, q, v)[KNEE] == pytest.approx(K_S * 0.01)
    assert stop_torques(stops, q, v)[0] == pytest.approx(-K_S * 0.02)
    v[3 + KNEE] = 10.0                         # leaving the stop fast: the damper would pull
    assert (4,) not in {d[1] for d in stop_directions(stops, q.tolist(), v.tolist(), 1e-3)[0]}
    assert stop_torques(stops, q, v)[KNEE] == 0.0


@pytest.mark.parametrize('kwargs, name', [
    (dict(joint_limit_stiffness=-1.0), 'joint_limit_stiffness'),
    (dict(joint_limit_damping=float('nan')), 'joint_limit_damping')])
def test_sim_params_reject_bad_stops(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SimParams(**kwargs)


def test_joint_stops_validation():
    with pytest.raises(ValueError, match='joint 1'):
        JointStops((0.0, 1.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.5, 1.0, 1.0, 1.0, 1.0), 1.0, 1.0)
    with pytest.raises(ValueError, match='6 values'):
        JointStops((0.0,), (1.0,), 1.0, 1.0)


def test_urdf_declares_the_limits_the_simulator_enforces():
    root = ET.fromstring(robot_urdf())
    joints = {j.get('name'): j.find('limit') for j in root.iter('joint')}
    for i, name in enumerate(JOINT_NAMES):
        assert float(joints[name].get('lower')) == pytest.approx(LOWER[i], abs=5e-5)
        assert float(joints[name].get('upper')) == pytest.approx(UPPER[i], abs=5e-5)  # 6 digits


def test_falling_computed_torque_robot_keeps_its_joints_in_range():
    """The baseline falls at ~1.6 s; without stops its torques then drive the ankles round and
    round (13 rad by 3 s). With them every joint stays within about 0.1 rad of its range."""
    log, _ = run_core_loop(get_scenario('flat'), 'computed_torque', 3.0)
    q = np.array(log.q)[:, 3:]
    assert np.all(q >= LOWER - 0.15) and np.all(q <= UPPER + 0.15)
