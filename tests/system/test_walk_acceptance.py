"""Acceptance: real three-process runs (simulator, gait phase, controller) over DDS.

Each run is `biped-walk` as a user would start it, recorded to an MCAP bag, analysed from the bag.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ros_helpers import patient_sets

BIN = Path(sys.executable).parent


def walk(tmp_path: Path, env: dict, scenario: str, controller: str, duration: float) -> dict:
    """Run biped-walk; return its metrics plus the recorder's counts (``_run``)."""
    bag = tmp_path / f'{scenario}_{controller}'
    proc = subprocess.run(
        [str(BIN / 'biped-walk'), '--scenario', scenario, '--controller', controller,
         '--duration', str(duration), '--bag', str(bag), '--json', '--quiet', *patient_sets()],
        env=env, capture_output=True, text=True, timeout=60 + 40 * duration)
    assert proc.returncode == 0, proc.stderr[-2000:]
    metrics = json.loads(proc.stdout)
    assert (bag / 'metadata.yaml').is_file()
    metrics['_run'] = yaml.safe_load((bag / 'run.yaml').read_text())
    return metrics


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    from biped_common.dds import allocate_domain_id, isolated_env
    env = isolated_env(allocate_domain_id())
    tmp = tmp_path_factory.mktemp('walks')
    return {
        'flat_impedance': walk(tmp, env, 'flat', 'impedance', 9.5),
        'flat_ct': walk(tmp, env, 'flat', 'computed_torque', 3.0),
        'uneven_impedance': walk(tmp, env, 'uneven', 'impedance', 7.0),
    }


def test_impedance_flat_ten_steps_no_fall_no_bounce(runs):
    m = runs['flat_impedance']
    assert m['steps'] >= 10
    assert m['fallen'] is False
    assert all(s['liftoffs'] == 0 for s in m['strikes'])
    assert m['base_tracking_rms_m'] < 0.02
    assert {s['leg'] for s in m['strikes']} == {'left', 'right'}


def test_computed_torque_flat_bounces_on_its_one_strike_and_falls(runs):
    """CT strikes once before it falls, and that strike bounces; the contacts after the fall
    are no strikes (biped-analyze drops them)."""
    m = runs['flat_ct']
    assert m['steps'] == len(m['strikes']) == 1
    assert m['strikes'][0]['liftoffs'] >= 1
    assert all(s['t'] < m['fall_time_s'] for s in m['strikes'] + m['recontacts'])
    # "the entire supporting state becomes unstable": it falls (README: at ~1.6 s)
    assert m['fallen'] and 1.3 < m['fall_time_s'] < 2.0
    assert m['torque_at_limit_fraction'] < 0.01        # a smooth law, not a shaking one


def test_impedance_uneven_no_fall_no_liftoff(runs):
    m = runs['uneven_impedance']
    assert m['fallen'] is False
    assert m['steps'] >= 6          # past the -1 cm (2nd) and +2 cm (3rd) gaits
    assert all(s['liftoffs'] == 0 for s in m['strikes'])


def test_peak_impact_force_lower_with_impedance(runs):
    """Peak pad load of the striking foot over its weight acceptance (impact and bounces).

    The impedance controller's peak is the accepted weight (~0.85 of 157 N plus dynamics); the
    computed-torque foot bounces and comes down again much harder.
    """
    peak_imp = max(s['peak_force_n'] for s in runs['flat_impedance']['strikes'])
    peak_ct = max(s['peak_force_n'] for s in runs['flat_ct']['strikes'])
    assert peak_imp < peak_ct


@pytest.mark.parametrize('name', ['flat_impedance', 'uneven_impedance'])
def test_recorder_lost_nothing_of_the_whole_system(runs, name):
    """Every lockstep topic holds one message per simulated step (published == recorded),
    ``/clock`` one per ``clock_period`` of simulated time and one for the last step.

    Until the first command answers it, the simulator re-publishes state 0 every
    ``startup_republish_period`` (a loaded machine can take a second to start the controller):
    those copies are publications too, so the bag holds each stamp once, and stamp 0 possibly
    more often.
    """
    from biped_bag.bagio import read_messages
    run = runs[name]['_run']
    rec = run['recorder']
    assert rec['lost_reported_by_dds'] == {} and rec['missed_by_sequence'] == {}
    steps = int(round(run['duration_s'] / 0.001)) + 1  # states 0..N
    state_topics = ('/clock', '/joint_states', '/ground_truth/odom', '/foot_contacts',
                    '/l_foot/wrench', '/r_foot/wrench', '/gait_phase')
    stamps: dict[str, list[int]] = {topic: [] for topic in state_topics}
    for topic, _, msg in read_messages(rec['bag'], state_topics):
        stamp = msg.clock if topic == '/clock' else msg.header.stamp
        stamps[topic].append(stamp.sec * 10**9 + stamp.nanosec)
    for topic in state_topics:
        got = stamps[topic]
        assert rec['topics'][topic]['count'] == len(got), topic
        # /clock every clock_period (10 ms) and with the last state, the rest every state
        every = 10 if topic == '/clock' else 1
        expected = [k * 10**6 for k in range(steps) if k % every == 0 or k == steps - 1]
        assert sorted(set(got)) == expected, topic
        assert len(got) - len(expected) == got.count(0) - 1, topic  # only state 0 repeats
    # commands answer states 0..N-1, and usually the last state N too before the nodes stop
    assert rec['topics']['/joint_commands']['count'] in (steps - 1, steps)


def test_unrecorded_walk_reports_its_speed_as_json_and_writes_no_bag(tmp_path):
    from biped_common.dds import allocate_domain_id, isolated_env
    work, temp = tmp_path / 'work', tmp_path / 'tmp'
    work.mkdir()
    temp.mkdir()
    proc = subprocess.run(
        [str(BIN / 'biped-walk'), '--duration', '0.3', '--no-record', '--json', '--quiet'],
        env={**isolated_env(allocate_domain_id()), 'TMPDIR': str(temp)}, cwd=work,
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out['bag'] is None and out['duration_s'] == 0.3
    assert 'missed_deadlines' not in out   # realtime runs only
    assert out['wall_s'] > 0 and out['real_time_factor'] == pytest.approx(0.3 / out['wall_s'],
                                                                          rel=0.05)
    assert list(work.iterdir()) == []     # no bags/ directory, nothing half-written
    assert list(temp.glob('biped_walk_*')) == []   # the node logs of a good run are removed
