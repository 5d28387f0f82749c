"""biped-analyze on incomplete bags never invents a number (pure: no ROS processes).

Each damaged bag is made here from a short complete bag, the first 2.75 s of the reference bag
``flat_impedance`` (3 strikes, the last cut by the run's end; damaged_bags.base_bag): a topic
dropped (rewritten without it through the project's bag writer), messages lost (a tick dropped,
a chunk zeroed and the bag recovered by biped-bag-recover), the file cut as a kill leaves it
(and recovered). Every case checks the one-line warning, exit 3, what was kept, and that every
value printed for a strike equals the short complete bag's value for it (a strike that overlaps
the damage is marked ``complete: false`` and its values there are null). The complete 10 s bag
and the detector's recomputation of its /heel_strike are checked in test_reference_bags.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from damaged_bags import (BASE_S, DAMAGED_GROUP, REF, base_bag, cut_and_recover, read_base,
                          read_reference, rewrite, zero_chunk_and_recover)

from biped_analysis import analyze
from biped_common import topics
from biped_common.cli import EXIT_INCOMPLETE

STRIKE_KEYS = ('liftoffs', 'peak_force_n', 'impact_peak_force_n', 'max_compression_m',
               'weight_acceptance_s', 'airborne_s')

pytestmark = DAMAGED_GROUP


@pytest.fixture(scope='module')
def raw() -> tuple[tuple[str, int, bytes, str], ...]:
    return read_base()


@pytest.fixture(scope='module')
def complete() -> dict:
    return analyze.analyze_bag(base_bag())


def run_main(bag: Path, capsys) -> tuple[int, list[str], dict]:
    """Exit code, warning lines and metrics of ``biped-analyze BAG --json``."""
    rc = analyze.main([str(bag), '--json'])
    out, err = capsys.readouterr()
    assert 'Traceback' not in err
    lines = err.splitlines()
    assert all(ln.startswith('biped-analyze: warning: ') for ln in lines), err
    metrics = json.loads(out)
    warnings = [ln[len('biped-analyze: warning: '):] for ln in lines]
    assert metrics['warnings'] == warnings and metrics['complete'] is (not warnings)
    return rc, warnings, metrics


def by_strike(metrics: dict) -> dict[tuple[str, float], dict]:
    return {(s['leg'], s['t']): s for s in metrics['strikes']}


def assert_nothing_invented(metrics: dict, complete: dict) -> list[dict]:
    """Every value printed for a strike equals the complete bag's; returns the strikes marked
    incomplete that the complete bag has as complete."""
    ref = by_strike(complete)
    damaged = []
    for key, s in by_strike(metrics).items():
        assert key in ref, f'strike {key} is not in the complete bag'
        r = ref[key]
        for k in STRIKE_KEYS:
            if s['complete'] or s[k] is not None:
                assert s[k] == r[k], (key, k, s[k], r[k])
        if not s['complete']:
            assert s['incomplete']
            if r['complete']:
                damaged.append(s)
        else:
            assert r['complete']
    return damaged


def test_the_short_bag_is_complete(complete):
    """Exit 0 and the reference bag's first strike: the last strike, which the run's end cut,
    is marked (its values are those of the part the run recorded) but the bag is complete."""
    assert complete['complete'] is True and complete['warnings'] == [] and not complete['gaps']
    assert complete['steps'] == 3 and complete['fallen'] is False
    first = complete['strikes'][0]
    assert (first['peak_force_n'], first['max_compression_m']) == (152.16, 0.00495)
    assert all(s['complete'] for s in complete['strikes'][:2])
    last = complete['strikes'][2]
    assert last['complete'] is False and 'run ended' in last['incomplete']
    assert last['weight_acceptance_s'] is None


@pytest.mark.parametrize('dropped, what', [
    (topics.GAIT_PHASE, 'phases'), (topics.HEEL_STRIKE, 'strikes')])
def test_missing_phases_or_strikes_are_recomputed(raw, complete, tmp_path, capsys, dropped,
                                                  what):
    """Without /gait_phase the window fell back to 0.3 s (169.5 N, 6.43 mm); without
    /heel_strike there were no steps. Now both are recomputed, said in one line, exit 3."""
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag(), drop=(dropped,))
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    assert warnings == [f'no {dropped} in the bag: {what} recomputed from /foot_contacts '
                        "(the gait-phase detector, the run's parameters)"]
    assert m['complete'] is False and m['recomputed'] == [dropped]
    assert m['steps'] == complete['steps']
    assert m['strikes'] == complete['strikes']
    out = analyze.format_table(m)
    assert '152.2' in out and '169.5' not in out


def test_no_odometry_means_fallen_unknown(raw, complete, tmp_path, capsys):
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag(), drop=(topics.GROUND_TRUTH_ODOM,))
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    assert warnings == ['no /ground_truth/odom in the bag: fallen, fall_time_s and '
                        'base_tracking_rms_m unknown (null)']
    assert m['fallen'] is None and m['fall_time_s'] is None
    assert m['base_tracking_rms_m'] is None
    assert m['complete'] is False and m['warnings'] == warnings
    assert m['strikes'] == complete['strikes']
    assert 'fallen     unknown' in analyze.format_table(m)


def test_one_lost_contact_sample_marks_its_strike(raw, complete, tmp_path, capsys):
    """One /foot_contacts message lost in strike 2's weight acceptance (a recorder miss):
    strike 2 is incomplete, its window values null, everything else as complete."""
    t2 = complete['strikes'][1]['t']
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag(), lose=(t2 + 0.0495, t2 + 0.0505),
                  topics_lost=(topics.FOOT_CONTACTS,))
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    a, b = t2 + 0.049, t2 + 0.051
    assert warnings[0] == (f'the bag has no messages on /foot_contacts for t = {a:.3f}..{b:.3f}'
                           ' s (a gap of 0.002 s)')
    assert warnings[1].startswith(f'strike 2 (right, t = {t2:.3f} s) incomplete: its weight '
                                  'acceptance overlaps the gap in /foot_contacts')
    assert len(warnings) == 2
    assert [s['t'] for s in assert_nothing_invented(m, complete)] == [t2]
    s2 = m['strikes'][1]
    assert s2['peak_force_n'] is None and s2['max_compression_m'] is None
    assert s2['impact_peak_force_n'] == complete['strikes'][1]['impact_peak_force_n']
    assert m['steps'] == complete['steps'] and m['fallen'] is False


def test_a_recovered_corrupt_chunk_is_a_gap(raw, complete, tmp_path, capsys):
    """A chunk inside strike 1's weight acceptance zeroed, the bag recovered: strike 1 was
    44.2 N / 1.06 mm with exit 0; now the gap is named, strike 1 is incomplete, exit 3."""
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag())
    t1 = complete['strikes'][0]['t']
    start, end = zero_chunk_and_recover(bag, t1 + 0.01)
    capsys.readouterr()
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    assert warnings[0].startswith('the bag has no messages on /foot_contacts, /gait_phase, '
                                  '/ground_truth/odom, /joint_commands for t = ')
    assert any(w.startswith(f'strike 1 (left, t = {t1:.3f} s) incomplete: its weight '
                            'acceptance overlaps the gap') for w in warnings)
    assert m['gaps'][0]['from_s'] <= start * 1e-9 and m['gaps'][0]['to_s'] >= end * 1e-9
    damaged = assert_nothing_invented(m, complete)
    assert [s['t'] for s in damaged] == [t1]
    assert m['strikes'][0]['peak_force_n'] is None
    assert len(m['strikes']) == complete['steps'] and m['fallen'] is False
    # the odometry has the gap: no RMS over a part of the walk
    assert m['base_tracking_rms_m'] is None and m['torque_at_limit_fraction'] is None


def test_a_bag_cut_off_by_a_kill(raw, complete, tmp_path, capsys):
    """The file cut inside strike 2's weight acceptance, as SIGKILL leaves it, recovered: its
    last strike was a cut window with exit 0; now it is incomplete, the cut named, fallen
    unknown, exit 3."""
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag())
    t2c = complete['strikes'][1]['t']
    cut_and_recover(bag, t2c + 0.04)
    capsys.readouterr()
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    cut = m['gaps'][-1]
    assert cut['kind'] == 'end' and t2c + 0.03 < cut['from_s'] < t2c + 0.1
    assert warnings[0] == (
        'the bag has no messages on /foot_contacts, /gait_phase, /ground_truth/odom, '
        f"/joint_commands after t = {cut['from_s']:.3f} s (the run was planned to last "
        f'{BASE_S:.3f} s): cut off')
    assert f'strike 2 (right, t = {t2c:.3f} s) incomplete: its weight acceptance overlaps the ' \
           'end of' in '\n'.join(warnings)
    assert 'fallen unknown (null): upright up to t = ' in '\n'.join(warnings)
    assert m['fallen'] is None and m['steps'] == 2
    damaged = assert_nothing_invented(m, complete)
    assert [s['t'] for s in damaged] == [t2c]
    s2 = m['strikes'][1]
    assert s2['peak_force_n'] is None
    assert s2['impact_peak_force_n'] == complete['strikes'][1]['impact_peak_force_n']


def test_a_strike_whose_message_a_gap_swallowed_is_recomputed(raw, complete, tmp_path, capsys):
    """2 ms of every topic lost just after strike 2, where the node confirmed it and logged
    its /heel_strike: the strike was missing (one step fewer). The detector over /foot_contacts
    finds it at the recorded time; its window overlaps the gap, so it is incomplete."""
    t2s = complete['strikes'][1]['t']
    bag = rewrite(raw, tmp_path / 'bag', ref=base_bag(), lose=(t2s + 0.0015, t2s + 0.0035))
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    assert warnings[1] == (f'the /heel_strike message of a right strike at t = {t2s:.3f} s was '
                           f'lost in the gap at t = {t2s + 0.001:.3f}..{t2s + 0.004:.3f} s: '
                           'recomputed from /foot_contacts')
    assert m['steps'] == complete['steps']
    assert [s['t'] for s in assert_nothing_invented(m, complete)] == [t2s]


def test_a_fall_inside_a_gap_has_no_time(tmp_path, capsys):
    """The computed-torque reference run falls at t = 1.60 s; with 0.1 s of every topic lost
    around it the fall is seen after the gap: fallen, but fall_time_s unknown."""
    ct = REF.parent / 'flat_computed_torque'
    bag = rewrite(read_reference(ct), tmp_path / 'bag', lose=(1.55, 1.65), ref=ct)
    rc, warnings, m = run_main(bag, capsys)
    assert rc == EXIT_INCOMPLETE
    assert 'the robot fell during the gap in /ground_truth/odom at t = 1.549..1.650 s: ' \
           'fall_time_s unknown (null)' in warnings
    assert m['fallen'] is True and m['fall_time_s'] is None
    assert 'yes (time unknown)' in analyze.format_table(m)
