"""Static stand and drop: the pads carry exactly the weight; API guards of the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_model.dynamics import BipedModel
from biped_sim.contact import PadParams
from biped_sim.simulator import (
    ContactReading, SimParams, SimulationDiverged, Simulator, standing_state,
)

KP = np.array([2000.0, 2000.0, 300.0] * 2)
KD = np.array([20.0, 20.0, 1.5] * 2)


def hold(sim: Simulator, qref: np.ndarray, duration: float) -> None:
    for _ in range(int(round(duration / sim.params.control_period))):
        sim.advance(KP * (qref - sim.q[3:]) - KD * sim.v[3:])


@pytest.fixture(scope='module')
def dropped():
    sim = Simulator()
    q0, v0 = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    q = q0.copy()
    q[1] += 0.02  # dropped from 2 cm, then held
    sim.reset(q, v0)
    hold(sim, q0[3:], 1.5)
    return sim, q0


def test_standing_state_is_balanced_and_evenly_compressed():
    sim = Simulator()
    q, v = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    sim.reset(q, v)
    r = sim.contact_reading()
    weight = sim.model.params.total_mass * 9.81
    assert np.allclose(r.compression, weight / (4 * sim.pad.k_v), rtol=1e-9)
    assert np.allclose(r.vertical_force, weight / 4, rtol=1e-9)
    assert sim.model.center_of_mass(q)[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(r.in_contact)


def test_static_stand_carries_exactly_the_weight():
    """Static torques + PD at the balanced standing state: an equilibrium of the simulator."""
    sim = Simulator()
    q0, v0 = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    sim.reset(q0, v0)
    weight = sim.model.params.total_mass * sim.params.gravity
    forces = np.array([[0.0, weight / 4]] * 4)
    tau0 = sim.model.static_joint_torques(q0, forces)
    t = sim.model.terms(q0, v0)
    residual = (t.bias - np.einsum('ikn,ik->n', t.point_jacobian, forces))[:3]
    assert np.abs(residual).max() < 1e-9  # the even split balances the base
    for _ in range(1000):
        sim.advance(tau0 + KP * (q0[3:] - sim.q[3:]) - KD * sim.v[3:])
    r = sim.contact_reading()
    assert r.vertical_force.sum() == pytest.approx(weight, rel=5e-3)
    assert abs(r.horizontal_force.sum()) < 5e-3 * weight
    assert np.abs(sim.v).max() < 1e-4
    assert np.abs(sim.q - q0).max() < 1e-5
    _check_stance(sim, r, weight)


def test_dropped_robot_carries_the_weight_on_average(dropped):
    """After a 2 cm drop the robot rocks slowly on its pads; the mean load is the weight."""
    sim, q0 = dropped
    weight = sim.model.params.total_mass * sim.params.gravity
    loads = []
    for _ in range(2000):
        sim.advance(KP * (q0[3:] - sim.q[3:]) - KD * sim.v[3:])
        loads.append(sim.contact_reading().vertical_force.sum())
    assert np.mean(loads) == pytest.approx(weight, rel=5e-3)
    r = sim.contact_reading()
    assert np.all(r.in_contact) and np.all(r.compression < sim.pad.t_pad)


def _check_stance(sim, r, weight):
    assert np.all(r.in_contact) and np.all(r.compression < sim.pad.t_pad)
    # each foot's sole-frame wrench: half the weight, no tilt, small moment
    for leg in ('left', 'right'):
        fx, fz, my = r.wrench[leg]
        assert fz == pytest.approx(weight / 2, rel=1e-2)
        assert r.foot_load(leg) == pytest.approx(weight / 2, rel=1e-2)
        assert abs(my) < 0.5
        # exact moment = Eq. 4 + lever of f_h at the toe (zero lever for a flat sole)
        assert my == pytest.approx(r.eq4_moment[('left', 'right').index(leg)], abs=1e-3)


def test_drop_anchors_x_org_and_lift_off_clears_it(dropped):
    sim, q0 = dropped
    assert None not in sim.x_org
    q = sim.q
    q[1] += 0.05
    sim.reset(q, np.zeros(9))
    sim.advance(np.zeros(6))
    assert sim.x_org == (None, None)
    assert not sim.contact_reading().in_contact.any()


def test_wrench_is_expressed_in_the_sole_frame():
    """Tilt the whole standing robot by 0.1 rad: world force rotates into the sole frame."""
    sim = Simulator()
    q, v = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    sim.reset(q, v)
    base = sim.contact_reading()
    q2 = q.copy()
    q2[5] += 0.1  # left ankle toe-down: the toe digs in, the heel lifts
    sim.reset(q2, v)
    r = sim.contact_reading()
    phi = 0.1
    fx_w, fz_w = r.horizontal_force[0], r.vertical_force[:2].sum()
    fx, fz, my = r.wrench['left']
    assert fx == pytest.approx(fx_w * math.cos(phi) - fz_w * math.sin(phi))
    assert fz == pytest.approx(fx_w * math.sin(phi) + fz_w * math.cos(phi))
    assert r.vertical_force[0] == 0.0 and r.vertical_force[1] > base.vertical_force[1]
    assert my < 0.0  # toe load: heel-up (negative) moment
    assert np.allclose(r.wrench['right'], base.wrench['right'])


def test_time_torque_saturation_and_guards():
    params = SimParams(dt=0.0005, steps_per_control=2, torque_limit=50.0)
    assert params.control_period == pytest.approx(0.001)
    sim = Simulator(params=params)
    sim.advance([100.0, -100.0, 10.0, 0.0, 0.0, 0.0])
    assert sim.applied_torque.tolist() == [50.0, -50.0, 10.0, 0.0, 0.0, 0.0]
    assert sim.step_count == 2 and sim.t == pytest.approx(0.001)
    for _ in range(999):
        sim.advance(np.zeros(6))
    assert sim.t == 1.0  # k * dt, no accumulated rounding
    q_before = sim.q
    with pytest.raises(ValueError, match='tau must be finite'):
        sim.step([0.0, float('nan'), 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match='shape'):
        sim.advance(np.zeros(5))
    with pytest.raises(ValueError, match=r'shape \(6,\), got \(6, 1\)'):
        sim.advance(np.zeros((6, 1)))
    with pytest.raises(ValueError, match='tau must be 6 numbers'):
        sim.advance([None] * 6)
    with pytest.raises(ValueError, match='got ragged'):
        sim.advance([[0.0, 0.0], [0.0]])
    with pytest.raises(ValueError, match='shape'):
        sim.advance('123456')
    assert np.array_equal(sim.q, q_before)
    with pytest.raises(ValueError, match='q must be finite'):
        sim.reset(np.full(9, np.inf), np.zeros(9))
    q_copy = sim.q
    q_copy[0] = 99.0
    assert sim.q[0] != 99.0  # q is a copy


@pytest.mark.parametrize('kwargs, name', [
    (dict(dt=0.0), 'dt'), (dict(dt=float('nan')), 'dt'), (dict(steps_per_control=0), 'steps'),
    (dict(steps_per_control=1.5), 'steps'), (dict(torque_limit=-1.0), 'torque_limit'),
    (dict(gravity=float('inf')), 'gravity'), (dict(implicit_stiffness=2.0), 'implicit')])
def test_sim_params_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SimParams(**kwargs)


class _BrokenModel(BipedModel):
    def kernel(self, q, v, gravity=None, with_feet=False):
        mm, h, pts, feet = super().kernel(q, v, gravity, with_feet)
        h[4] = float('nan')
        return mm, h, pts, feet


def test_non_finite_state_raises_a_clear_error():
    sim = Simulator(model=_BrokenModel())
    with pytest.raises(SimulationDiverged, match='non-finite at t = 0.000000'):
        sim.step(np.zeros(6))


def test_default_simulator_and_reading_types():
    sim = Simulator(pad=PadParams())
    r = sim.contact_reading()
    assert isinstance(r, ContactReading)
    assert r.compression.shape == (4,) and r.horizontal_force.shape == (2,)
    assert set(r.wrench) == {'left', 'right'}
    with pytest.raises(ValueError):
        r.foot_load('middle')


def test_sensor_kernel_reused_by_the_next_step_changes_nothing():
    """contact_reading and the next step share one kernel evaluation: same trajectory."""
    import numpy as np

    from biped_bringup.core_loop import run_core_loop
    from biped_bringup.scenarios import get_scenario
    from biped_sim.simulator import Simulator

    cached, _ = run_core_loop(get_scenario('flat'), 'impedance', 0.7)
    original = Simulator._kernel_at_state
    try:
        Simulator._kernel_at_state = lambda self: self.model.kernel(
            self._q, self._v, self.params.gravity, with_feet=True)
        fresh, _ = run_core_loop(get_scenario('flat'), 'impedance', 0.7)
    finally:
        Simulator._kernel_at_state = original
    np.testing.assert_array_equal(np.array(cached.q), np.array(fresh.q))
    np.testing.assert_array_equal(np.array(cached.vertical_force), np.array(fresh.vertical_force))


class _IndefiniteModel(BipedModel):
    """A mass matrix the step's LDL^T factorisation cannot take (what float64 overflow of the
    pad terms of a diverged state produces in practice)."""

    def kernel(self, q, v, gravity=None, with_feet=False):
        mm, h, pts, feet = super().kernel(q, v, gravity, with_feet)
        mm[2][2] = -1.0
        return mm, h, pts, feet


def test_unsolvable_step_is_a_divergence_not_a_value_error():
    sim = Simulator(model=_IndefiniteModel())
    with pytest.raises(SimulationDiverged, match='not solvable at t = 0.000000'):
        sim.advance(np.zeros(6))
