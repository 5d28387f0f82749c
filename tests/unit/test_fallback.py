"""The command-loss fallbacks (biped_sim.fallback): pure logic, and in the physics."""

from __future__ import annotations

import numpy as np
import pytest

from biped_sim.fallback import FALLBACKS, fallback_damping, fallback_torque
from biped_sim.simulator import SimulationDiverged, Simulator, standing_state

T = 1e-3


def test_damping_is_the_wanted_value_capped_at_half_the_inertia_over_the_period():
    # a diagonal mass matrix: I_j is its joint entry
    inertia = np.array([0.5, 0.2, 1e-3, 0.5, 0.2, 2e-3])
    m = np.diag([10.0, 10.0, 1.0, *inertia])
    c = fallback_damping(m, T, 5.0)
    np.testing.assert_allclose(c, [5.0, 5.0, 0.5, 5.0, 5.0, 1.0])
    np.testing.assert_allclose(fallback_damping(m, 1e-2, 5.0), np.minimum(5.0, 50.0 * inertia))


def test_on_the_robot_hips_and_knees_get_all_of_it_the_light_feet_less():
    sim = Simulator()
    q, v = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    c = fallback_damping(np.asarray(sim.model.terms(q, v).mass_matrix), T, 5.0)
    np.testing.assert_array_equal(c[[0, 1, 3, 4]], 5.0)
    assert np.all((c[[2, 5]] > 0.0) & (c[[2, 5]] < 5.0))


def test_torques_of_each_fallback():
    tau = np.array([1.0, -2.0, 3.0, -4.0, 5.0, -6.0])
    qd = np.array([0.1, 0.0, -0.2, 0.0, 1.0, 0.0])
    c = np.full(6, 5.0)
    np.testing.assert_array_equal(fallback_torque('zero_torque', tau, qd), np.zeros(6))
    np.testing.assert_array_equal(fallback_torque('hold_last', tau, qd), tau)
    damped = fallback_torque('damped_hold', tau, qd, c)
    np.testing.assert_allclose(damped, tau - 5.0 * qd)
    assert np.all((damped - tau) * qd <= 0.0)          # a damper only ever opposes the motion
    assert set(FALLBACKS) == {'zero_torque', 'hold_last', 'damped_hold'}


@pytest.mark.parametrize('kind, damping, match', [('freeze', None, 'freeze'),
                                                  ('damped_hold', None, 'damping')])
def test_bad_fallback_names_the_problem(kind, damping, match):
    with pytest.raises(ValueError, match=match):
        fallback_torque(kind, np.zeros(6), np.zeros(6), damping)


def _spinning_in_the_air(c_max: float, capped: bool, periods: int = 40) -> list[float]:
    """The robot 0.3 m above the pads, every joint turning at 2 rad/s, the drives on
    damped_hold of a zero command; max |qdot| after each control period [rad/s]."""
    sim = Simulator()
    q, v = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    q[1] += 0.3
    v = v.copy()
    v[3:] = 2.0
    sim.reset(q, v)
    speeds = []
    for _ in range(periods):
        mm = np.asarray(sim.model.terms(sim.q, sim.v).mass_matrix)
        c = fallback_damping(mm, T, c_max) if capped else np.full(6, c_max)
        sim.advance(fallback_torque('damped_hold', np.zeros(6), sim.v[3:], c))
        speeds.append(float(np.max(np.abs(sim.v[3:]))))
    return speeds


def test_the_capped_damper_stops_the_joints_the_uncapped_one_spins_the_feet_up():
    """The explicit damper's stability limit c T / I < 2, in the simulator's own physics."""
    speeds = _spinning_in_the_air(5.0, capped=True)
    assert speeds[-1] < 0.05 * 2.0                       # stopped within 40 ms
    assert all(b <= a + 1e-9 for a, b in zip(speeds[5:], speeds[6:]))   # and never spins up
    # 5 N m s/rad on a foot of I ~ 1e-3 kg m^2 at 1 ms: c T / I ~ 5, beyond the limit
    try:
        uncapped = _spinning_in_the_air(5.0, capped=False, periods=15)
    except SimulationDiverged:
        return
    assert uncapped[-1] > 10 * 2.0
