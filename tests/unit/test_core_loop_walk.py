"""The paper's claim on the pure closed loop (simulator + detector + controller, no ROS).

Fast versions of the acceptance runs: the same code the nodes call, in one process.
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_bringup.core_loop import run_core_loop
from biped_bringup.scenarios import get_scenario


def strike_stats(log, controller):
    a = log.arrays()
    t = a['t']
    out = []
    for s in controller.strikes:
        k = 0 if s.leg == 'left' else 1
        w = (t >= s.t) & (t <= s.t + 0.1)
        contact = a['compression'][w][:, 2 * k:2 * k + 2].max(axis=1) > 0
        load = a['vertical_force'][w][:, 2 * k] + a['vertical_force'][w][:, 2 * k + 1]
        out.append({'liftoffs': int(np.sum(contact[:-1] & ~contact[1:])),
                    'peak': float(load.max())})
    return out


def controller_fell(run) -> bool:
    return run[1].fallen


@pytest.fixture(scope='module')
def flat_impedance():
    return run_core_loop(get_scenario('flat'), 'impedance', 5.0)


@pytest.fixture(scope='module')
def flat_ct():
    return run_core_loop(get_scenario('flat'), 'computed_torque', 3.0)


def test_modulated_impedance_walks_without_bouncing(flat_impedance):
    log, controller = flat_impedance
    assert not controller.fallen
    stats = strike_stats(log, controller)
    assert len(stats) >= 5
    assert all(s['liftoffs'] == 0 for s in stats)
    q = log.arrays()['q']
    assert q[-1, 0] > 0.35                      # it moved forward
    assert np.max(np.abs(q[:, 2])) < 0.05       # upright base
    # the simulator's joint stops and body contact never act on a walk (docs/model.md: it
    # steps bit for bit as without them)
    assert log.joint_limit_steps == 0 and log.body_contact_steps == 0


def test_computed_torque_bounces_and_hits_harder(flat_impedance, flat_ct):
    stats_ct = strike_stats(*flat_ct)
    stats_imp = strike_stats(*flat_impedance)
    assert stats_ct, 'computed torque never struck the ground'
    assert sum(s['liftoffs'] > 0 for s in stats_ct) > len(stats_ct) / 2
    assert max(s['peak'] for s in stats_ct) > 1.5 * max(s['peak'] for s in stats_imp)
    assert controller_fell(flat_ct)  # 'the entire supporting state becomes unstable'


@pytest.mark.parametrize('mode', ['computed_torque', 'impedance'])
def test_torques_are_smooth_and_unsaturated_before_any_fall(mode, flat_ct, flat_impedance):
    """A control law that is unstable in discrete time shows as torques reversing every tick
    at the limit. The computed-torque baseline once did so from its first tick (its PD scaled
    by the locked-base leg inertia, 13x the hip's effective one): every increment reversed and
    98 % of the ticks before lift-off were clipped at 300 N m, and that, not the landing, made
    its foot bounce. Measured now: reversals on <= 10 % of the ticks, nothing clipped."""
    log, _ = flat_ct if mode == 'computed_torque' else flat_impedance
    a = log.arrays()
    before = a['t'] < 1.5                  # computed torque falls at ~1.6 s
    tau = np.asarray(log.tau)[before]
    steps = np.diff(tau, axis=0)
    reversals = (steps[1:] * steps[:-1] < 0).mean(axis=0)
    assert reversals.max() < 0.2, reversals
    assert (np.abs(tau) >= 0.999 * 300.0).any(axis=1).mean() < 0.01


def test_without_modulation_the_foot_bounces_but_the_robot_walks_on():
    """The ablation row of the README: every strike bounces (1 liftoff), no fall, the peak
    load in weight acceptance about the impedance controller's."""
    log, controller = run_core_loop(get_scenario('flat'), 'impedance_no_modulation', 5.0)
    stats = strike_stats(log, controller)
    assert len(stats) >= 4 and all(s['liftoffs'] >= 1 for s in stats)
    assert not controller.fallen
    assert max(s['peak'] for s in stats) < 200.0


def test_impedance_on_uneven_ground_keeps_off_stops_and_ground():
    log, controller = run_core_loop(get_scenario('uneven'), 'impedance', 5.0)
    assert not controller.fallen
    assert log.joint_limit_steps == 0 and log.body_contact_steps == 0
