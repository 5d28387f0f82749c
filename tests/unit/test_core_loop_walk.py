"""The paper's claim on the pure closed loop (simulator + detector + controller, no ROS).

Fast versions of the acceptance runs: the same code the nodes call, in one process.
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_bringup.core_loop import run_core_loop
from biped_bringup.footing import footing_metrics
from biped_bringup.scenarios import get_scenario


def strike_stats(log, controller):
    """Per-strike metrics as biped-analyze defines them (biped_bringup.footing): the detector's
    heel strikes BEFORE the fall only, each over its weight acceptance."""
    return footing_metrics(log, controller)['strikes']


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


def test_computed_torque_bounces_on_its_one_real_strike_then_falls(flat_impedance, flat_ct):
    """What CT really does before it falls: ONE strike (~0.91 s), which bounces, then the fall
    (~1.6 s; 'the entire supporting state becomes unstable'). Its peak load in weight
    acceptance is ~1.4x the impedance controller's (212 vs 152 N: the foot coming down after
    its bounce), but its first touchdown is not harder: in the first 30 ms ~25 N against ~44 N
    (it lands tilted on its toe). Contacts after the fall are no strikes."""
    ct, imp = footing_metrics(*flat_ct), footing_metrics(*flat_impedance)
    assert ct['fallen'] and 1.5 < ct['fall_time_s'] < 1.7
    assert controller_fell(flat_ct)
    assert ct['steps'] == 1 and ct['bounces'] == 1
    strike = ct['strikes'][0]
    assert 0.85 < strike['t'] < 0.95 and strike['liftoffs'] >= 1
    assert ct['max_peak_force_n'] > 1.3 * imp['max_peak_force_n']
    assert ct['max_impact_peak_force_n'] < imp['max_impact_peak_force_n']


def test_no_strike_after_the_fall_is_counted(flat_ct):
    """The CT robot touches the ground again after its fall (the detector and the controller
    both see a strike at ~1.8 s); the statistics never count it."""
    log, controller = flat_ct
    m = footing_metrics(log, controller)
    fall = m['fall_time_s']
    assert any(t > fall for _, t, _ in log.heel_strikes)         # the detector saw it
    assert any(s.t > fall for s in controller.strikes)          # the controller too
    assert all(s['t'] < fall for s in m['strikes'])             # not counted
    assert m['steps'] == len(m['strikes']) == 1
    assert m['controller_strikes'] == 1


def test_paper_literal_modulation_walks_flat_without_bouncing(flat_impedance):
    """Section 3.4 literally: at the strike only the damping ratio changes (50x critical), the
    swing's mass and stiffness stay. It walks the flat scenario with no liftoff either; its
    peak load is a little higher (~167 vs ~152 N: B = 50 N s/m x 50 = 2500 against 500)."""
    log, controller = run_core_loop(get_scenario('flat'), 'impedance', 5.0,
                                    overrides={'biped_impedance_controller':
                                               {'modulation': 'paper_literal'}})
    m = footing_metrics(log, controller)
    assert not m['fallen'] and m['steps'] >= 5 and m['bounces'] == 0
    assert m['max_peak_force_n'] < 200.0
    default = footing_metrics(*flat_impedance)
    assert m['strikes'] != default['strikes']     # the variant changes the run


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
    assert max(s['peak_force_n'] for s in stats) < 200.0


def test_impedance_on_uneven_ground_keeps_off_stops_and_ground():
    log, controller = run_core_loop(get_scenario('uneven'), 'impedance', 5.0)
    assert not controller.fallen
    assert log.joint_limit_steps == 0 and log.body_contact_steps == 0
