"""damped_hold as a bounded safe hold (biped_sim.fallback): its effort bound holds the robot's
weight and no more, and it never holds a joint into its stop at full torque, down to the case
of commands of +-1e12 N m (finite, saturated to 300 N m) that folded the robot into its stops."""

from __future__ import annotations

import numpy as np
import pytest

from biped_model.params import joint_limit_bounds
from biped_sim.fallback import (DEFAULT_EFFORT_LIMIT, STOP_BAND, bounded_hold, fallback_damping,
                                fallback_torque, single_stance_holding_torques)
from biped_sim.simulator import Simulator, standing_state
from biped_sim.supervisor import SupervisorParams

T = 1e-3
LOWER, UPPER = (np.array(b) for b in joint_limit_bounds())


def test_the_default_bound_holds_the_weight_on_one_leg_and_no_more():
    """About twice the largest single-stance holding torque of the stance configuration."""
    sim = Simulator()
    q, _ = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    tau = single_stance_holding_torques(sim.model, q)
    # the stance knee carries it: 18.0 N m; both legs' torques mirror each other
    np.testing.assert_allclose(np.max(np.abs(tau)), 18.0, atol=0.05)
    np.testing.assert_allclose(tau[0], tau[1][[3, 4, 5, 0, 1, 2]], atol=1e-9)
    assert 1.5 * np.max(np.abs(tau)) <= DEFAULT_EFFORT_LIMIT <= 3.0 * np.max(np.abs(tau))
    assert DEFAULT_EFFORT_LIMIT < 0.2 * sim.params.torque_limit
    assert SupervisorParams().fallback_effort_limit == DEFAULT_EFFORT_LIMIT


def test_the_holding_torques_are_an_equilibrium():
    """With the stance foot's forces they leave the robot's generalized forces balanced:
    the pad forces carry the whole weight."""
    sim = Simulator()
    q, _ = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    t = sim.model.terms(q, np.zeros(9))
    left = single_stance_holding_torques(sim.model, q)[0]
    # the swing leg's torques only hold the leg itself up, the stance leg's the whole robot
    assert np.max(np.abs(left[3:])) < 0.15 * np.max(np.abs(left[:3]))
    a = np.concatenate([t.point_jacobian[i].T[:3] for i in (0, 1)], axis=1)
    f = np.linalg.lstsq(a, t.bias[:3], rcond=None)[0]
    np.testing.assert_allclose(f[1] + f[3], sim.model.params.total_mass * 9.81, rtol=1e-9)


@pytest.mark.parametrize('kwargs', [{'fallback_effort_limit': 0.0},
                                    {'fallback_effort_limit': float('inf')},
                                    {'fallback_effort_limit': -40.0}])
def test_a_bad_effort_bound_names_the_field(kwargs):
    with pytest.raises(ValueError, match='fallback_effort_limit = .*: must be finite and > 0'):
        SupervisorParams(**kwargs)


def test_the_hold_is_clipped_and_fades_to_nothing_at_a_stop():
    mid = 0.5 * (LOWER + UPPER)
    tau = np.array([1e12, -1e12, 10.0, -10.0, 100.0, -0.5])
    np.testing.assert_array_equal(bounded_hold(tau, mid, 40.0),
                                  [40.0, -40.0, 10.0, -10.0, 40.0, -0.5])
    # towards the upper stop: full inside the band, linear in it, nothing at the limit and past
    for depth, share in ((2 * STOP_BAND, 1.0), (0.5 * STOP_BAND, 0.5), (0.0, 0.0),
                         (-0.03, 0.0)):
        q = UPPER - depth
        np.testing.assert_allclose(bounded_hold(np.full(6, 300.0), q, 40.0), 40.0 * share)
        # pushing away from the stop it is near is never reduced
        np.testing.assert_allclose(bounded_hold(np.full(6, -300.0), q, 40.0), -40.0)
        np.testing.assert_allclose(bounded_hold(np.full(6, -300.0), LOWER + depth, 40.0),
                                   -40.0 * share)


def test_damped_hold_stays_within_the_bound_damper_included():
    tau = fallback_torque('damped_hold', np.full(6, 1e12), np.full(6, -100.0), np.full(6, 5.0),
                          0.5 * (LOWER + UPPER), 40.0)
    np.testing.assert_array_equal(tau, np.full(6, 40.0))   # 40 + 500 clipped
    tau = fallback_torque('damped_hold', np.zeros(6), np.full(6, 2.0), np.full(6, 5.0),
                          0.5 * (LOWER + UPPER), 40.0)
    np.testing.assert_allclose(tau, -10.0)                 # the damper alone, unchanged


def _commanded_then_lost(signs, bounded: bool, commanded: int = 300, lost: int = 1500):
    """The robot standing, then ``commanded`` control periods of +-1e12 N m (the simulator
    saturates them to 300 N m), then ``lost`` periods of damped_hold on that last command.

    Returns the joint angles (lost, 6) [rad] at the start of each fallback period and the
    torques (lost, 6) [N m] applied over it."""
    sim = Simulator()
    q, v = standing_state(sim.model, sim.pad, sim.ground, base_x=None)
    sim.reset(q, v)
    command = 1e12 * np.asarray(signs, dtype=float)
    for _ in range(commanded):
        sim.advance(command)
    angles, torques = [], []
    for _ in range(lost):
        c = fallback_damping(np.asarray(sim.model.terms(sim.q, sim.v).mass_matrix), T, 5.0)
        if bounded:
            tau = fallback_torque('damped_hold', command, sim.v[3:], c, sim.q[3:],
                                  DEFAULT_EFFORT_LIMIT)
        else:   # the hold as it was: the last (saturated) command plus the damper
            tau = fallback_torque('damped_hold', np.clip(command, -300.0, 300.0), sim.v[3:], c)
        angles.append(sim.q[3:].copy())
        sim.advance(tau)
        torques.append(np.asarray(sim.applied_torque, dtype=float))
    return np.array(angles), np.array(torques)


def _into_stop(angles, torques, within: float = 0.01):
    """Torque pushing each joint into a stop it is at (within ``within`` rad), else 0 [N m]."""
    at_upper = angles >= UPPER - within
    at_lower = angles <= LOWER + within
    return np.where(at_upper, np.maximum(torques, 0.0), 0.0) + \
        np.where(at_lower, np.maximum(-torques, 0.0), 0.0)


@pytest.mark.parametrize('signs', [(1, 1, 1, 1, 1, 1), (-1, 1, -1, -1, 1, -1),
                                   (1, -1, 1, -1, 1, -1)])
def test_after_commands_of_1e12_the_hold_is_bounded_and_pins_no_joint_in_its_stop(signs):
    angles, torques = _commanded_then_lost(signs, bounded=True)
    assert np.all(np.abs(torques) <= DEFAULT_EFFORT_LIMIT + 1e-9)
    # from the first fallback period on, no joint at a stop is pushed into it by more than a
    # tenth of the bound (within 0.01 rad of the limit the hold fades to 0.01 / 0.1 of it)
    assert np.max(_into_stop(angles, torques)) <= 0.1 * DEFAULT_EFFORT_LIMIT + 1e-9
    assert np.all(np.isfinite(angles))


def test_the_unbounded_hold_pinned_the_joints_in_their_stops_at_full_torque():
    """What the bounded hold fixes, in the same physics: 300 N m into the stops, the knees at
    2.63 rad past their 2.6 rad limit, for as long as the loss lasts."""
    angles, torques = _commanded_then_lost((1, 1, 1, 1, 1, 1), bounded=False, lost=500)
    assert np.min(_into_stop(angles[-100:], torques[-100:])[:, [1, 4]]) > 299.0
    assert np.all(angles[-1][[1, 4]] > UPPER[[1, 4]])
