"""biped_bringup.footing: a core-loop cell's footing metrics, as biped-analyze defines them."""

from __future__ import annotations

from pathlib import Path

import pytest
from core_runs import FLAT_CT_GROUP, flat_computed_torque_3s

from biped_analysis.analyze import analyze_bag
from biped_bringup.footing import (METRIC_KEYS, cell_parameters, footing_metrics,
                                   metrics_from_analysis, run_footing_cell, summary)
from biped_common.params import ParameterError

pytestmark = FLAT_CT_GROUP
REFERENCE = Path(__file__).resolve().parents[2] / 'bags' / 'reference'


@pytest.fixture(scope='module')
def ct_run():
    return flat_computed_torque_3s()   # shared with test_core_loop_walk and test_joint_limits


def test_core_cell_metrics_equal_biped_analyze_on_the_recorded_ros_run(ct_run):
    """The reference bag of the three-process CT walk (3 s) and the pure loop's run of the same
    cell give the same strikes, loads and fall: one definition, two backends."""
    bag = analyze_bag(REFERENCE / 'flat_computed_torque')
    core = footing_metrics(*ct_run)
    assert core['fallen'] == bag['fallen'] and core['fall_time_s'] == bag['fall_time_s']
    assert core['strikes'] == bag['strikes']
    assert core['steps'] == bag['steps'] == 1
    assert {k: core[k] for k in ('bounces', 'max_peak_force_n')} == \
        {k: summary(bag['strikes'])[k] for k in ('bounces', 'max_peak_force_n')}
    ros = metrics_from_analysis(bag)
    assert tuple(ros) == METRIC_KEYS
    assert {**ros, 'controller_strikes': 1} == core


def test_metrics_have_the_documented_keys_and_no_post_fall_strike(ct_run):
    log, controller = ct_run
    m = footing_metrics(log, controller)
    assert tuple(m) == METRIC_KEYS
    assert m['fallen'] and 1.5 < m['fall_time_s'] < 1.7
    # the detector saw a contact after the fall (the robot on the ground): not a strike
    assert any(t > m['fall_time_s'] for _, t, _ in log.heel_strikes)
    assert all(s['t'] < m['fall_time_s'] for s in m['strikes'])
    assert any(s.t > m['fall_time_s'] for s in controller.strikes)
    assert m['controller_strikes'] == sum(1 for s in controller.strikes
                                          if s.t < m['fall_time_s']) == 1


def test_run_footing_cell_rejects_bad_names_before_running():
    with pytest.raises(ParameterError, match="'pad.kv'.*did you mean 'pad.k_v'"):
        run_footing_cell({'biped_sim': {'pad.kv': 3e4}}, 'flat', 'impedance', 1.0, 0)
    with pytest.raises(ParameterError, match='unknown node'):
        run_footing_cell({'sim': {}}, 'flat', 'impedance', 1.0, 0)
    with pytest.raises(ParameterError, match='footing.step_height_m.*spaced'):
        run_footing_cell({'footing': {'step_height_m': 0.01}}, 'flat', 'impedance', 1.0, 0)
    with pytest.raises(ValueError, match="unknown controller 'pd'"):
        run_footing_cell({}, 'flat', 'pd', 1.0, 0)
    with pytest.raises(ParameterError, match='out of range'):
        run_footing_cell({'biped_impedance_controller': {'modulation_damping_ratio': -1.0}},
                         'flat', 'impedance', 1.0, 0)


def test_cell_parameters_are_what_both_backends_run():
    sc, mode, nodes = cell_parameters({'footing': {'step_height_m': 0.02, 'step_strike': 3},
                                       'biped_sim': {'pad.k_v': 3e4}},
                                      'spaced', 'paper_literal', 11)
    assert sc.name == 'spaced' and mode == 'impedance'
    assert nodes['biped_impedance_controller'] == {'modulation': 'paper_literal'}
    assert nodes['biped_sim']['sensor.seed'] == 11 and nodes['biped_sim']['pad.k_v'] == 3e4
    assert nodes['biped_sim']['ground_step_height'] == [0.02]
    assert 0.29 < nodes['biped_sim']['ground_step_x'][0] < 0.31   # between footfalls 2 and 3
    assert 'footing' not in nodes


def test_biped_analyze_counts_no_strike_after_the_fall():
    """The recorded CT run has a /heel_strike after its fall (the robot on the ground);
    biped-analyze lists it neither as a strike nor as a recontact."""
    from biped_analysis.analyze import checked_strikes
    from biped_bag.bagio import read_messages
    from biped_common import topics
    bag = REFERENCE / 'flat_computed_torque'
    events = [e for _, _, m in read_messages(bag, [topics.HEEL_STRIKE])
              for e in checked_strikes(m)]
    m = analyze_bag(bag)
    assert any(t > m['fall_time_s'] for _, t, _ in events)
    assert all(s['t'] < m['fall_time_s'] for s in m['strikes'] + m['recontacts'])
    assert m['steps'] == 1


def test_the_footing_step_is_relative_to_the_ground_before_it():
    """On the uneven scenario (-1 cm from footfall 2), a +1.5 cm step at footfall 3 puts the
    ground 0.5 cm above the start from there on; the scenario's later steps give way."""
    _, _, nodes = cell_parameters({'footing': {'step_height_m': 0.015, 'step_strike': 3}},
                                  'uneven', 'impedance', 0)
    sim = nodes['biped_sim']
    assert sim['ground_step_x'] == [0.18, 0.3]
    assert sim['ground_step_height'] == pytest.approx([-0.01, 0.005])
