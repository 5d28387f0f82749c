"""GaitPhaseCore (the gait-phase node without ROS): answers, repeats, restarts, silence, status."""

from __future__ import annotations

import pytest

from biped_common import fastcdr
from biped_common.health import Level
from biped_common.topics import CONTACT_POINT_NAMES
from biped_gait_phase.detector import DetectorParams
from biped_gait_phase.supervisor import GaitPhaseCore, GaitPhaseSupervision

MS = 1_000_000


def contacts(ns: int, left: float = 45.0, right: float = 45.0, names=CONTACT_POINT_NAMES):
    """A decoded /foot_contacts sample: heel and toe each carry half of a foot's load [N]."""
    effort = [left / 2, left / 2, right / 2, right / 2]
    return fastcdr.make_joint_state(ns, names, effort=effort[:len(names)])


@pytest.fixture
def core() -> GaitPhaseCore:
    return GaitPhaseCore(DetectorParams(), GaitPhaseSupervision(state_timeout_s=1.0))


def warnings(core: GaitPhaseCore) -> list[str]:
    return [text for level, text in core.events if level == 'warning']


def test_every_sample_is_answered_with_its_stamp(core):
    answers = [core.sample(contacts(k * MS), 0.0) for k in range(10)]
    assert [a.stamp_ns for a in answers] == [k * MS for k in range(10)]
    assert all(a.out.accepted for a in answers) and warnings(core) == []


def test_a_repeated_stamp_is_answered_again_unchanged(core):
    first = core.sample(contacts(0), 0.0)
    again = core.sample(contacts(0), 0.5)     # the simulator re-publishing state 0
    assert again is not None and again.stamp_ns == 0 and not again.out.accepted
    assert again.out.phase == first.out.phase and warnings(core) == []
    assert core.restarts == 0


def test_an_older_stamp_is_dropped_with_one_warning_per_second(core):
    for k in range(5):
        core.sample(contacts(k * MS), 0.0)
    assert core.sample(contacts(2 * MS), 0.1) is None
    assert core.sample(contacts(3 * MS), 0.2) is None
    assert len(warnings(core)) == 1 and core.status().out_of_order == 2
    assert core.sample(contacts(5 * MS), 1.0) is not None
    assert core.sample(contacts(1 * MS), 1.2) is None     # a second later: warned again
    assert len(warnings(core)) == 2 and core.restarts == 0


def test_a_stamp_back_to_0_is_a_new_run(core):
    for k in range(5):
        core.sample(contacts(k * MS, left=0.0), 0.0)    # left foot in the air
    answer = core.sample(contacts(0), 0.1)
    assert answer is not None and answer.out.accepted and core.restarts == 1
    assert core.detector.stats.samples == 1          # the detector started afresh
    assert any('simulator restarted' in w for w in warnings(core))


def test_silence_is_said_once_and_the_return_too(core):
    core.sample(contacts(0), 0.0)
    core.tick(5.0)
    assert warnings(core) == []               # not armed before the simulator stepped
    core.sample(contacts(MS), 5.0)
    core.tick(5.5)
    core.tick(6.1)
    core.tick(9.0)
    assert sum('no /foot_contacts for 1.0 s' in w for w in warnings(core)) == 1
    assert core.state_lost and core.status().state_lost
    core.sample(contacts(2 * MS), 9.5)
    assert not core.state_lost
    assert ('info', '/foot_contacts are back (t = 0.002 s)') in core.events


def test_a_stamp_back_after_a_silence_is_a_new_run(core):
    for k in range(1, 5):
        core.sample(contacts(k * MS), 0.0)
    assert core.sample(contacts(2 * MS), 0.5) is None and core.restarts == 0
    assert core.sample(contacts(2 * MS), 2.0) is not None and core.restarts == 1


def test_a_sample_without_the_contact_names_is_ignored(core):
    assert core.sample(contacts(0, names=('a', 'b', 'c', 'd')), 0.0) is None
    assert core.status().ignored_samples == 1 and len(warnings(core)) == 1


def test_heel_strikes_are_answered_and_said(core):
    t = 0
    for k in range(200):       # both feet loaded, then the left one lifts and strikes
        left = 0.0 if 50 <= k < 120 else 45.0
        answer = core.sample(contacts(k * MS, left=left), 0.0)
        if answer.out.heel_strikes:
            t = k
    assert t > 120
    assert any(text.startswith('heel strike left') for level, text in core.events
               if level == 'info')


def test_one_sample_stamped_in_the_future_does_not_wedge_the_core():
    """Behind one sample stamped 10^6 s every real one is out of order: after state_timeout_s
    of nothing usable the core starts afresh, as after a simulator restart."""
    core = GaitPhaseCore(DetectorParams(), GaitPhaseSupervision(state_timeout_s=0.3))
    for k in range(5):
        core.sample(contacts(k * MS), 0.0)
    assert core.sample(contacts(10**15), 0.0).stamp_ns == 10**15
    answered = [a.stamp_ns for k in range(5, 40)
                if (a := core.sample(contacts(k * MS), 0.01 * k)) is not None]
    assert core.restarts == 1 and answered and 5 * MS <= answered[0] < 10**15
    assert any('out of order' in w for w in warnings(core))


def test_the_status_of_a_clean_run_is_ok_with_every_counter(core):
    first = core.status()
    assert (first.level, first.message, first.stamp_ns) == (Level.OK, 'ok', 0)
    assert [k for k, _ in first.values] == [
        'restarts', 'state_lost', 'state_timeouts', 'samples', 'repeated', 'out_of_order',
        'bad_stamp', 'nan_loads', 'ignored_samples', 'heel_strikes']
    for k in range(200):       # the left foot lifts and strikes again
        core.sample(contacts(k * MS, left=0.0 if 50 <= k < 120 else 45.0), 0.0)
    core.sample(contacts(0), 0.0)   # ... and the simulator restarts: no fault either
    status = core.status()
    assert (status.level, status.message) == (Level.OK, 'ok')
    values = dict(status.values)
    assert values['restarts'] == 1 and values['samples'] == 1 and values['state_lost'] is False


def test_the_status_warns_on_a_fault_count_and_while_the_simulator_is_silent(core):
    for k in range(3):
        core.sample(contacts(k * MS), 0.0)
    core.sample(contacts(MS), 0.1)                    # out of order
    status = core.status()
    assert (status.level, status.message, status.out_of_order) == (Level.WARN, 'ok', 1)
    assert status.stamp_ns == MS                      # the latest sample's stamp
    core.tick(1.5)
    status = core.status()
    assert (status.level, status.message) == (Level.WARN, 'no /foot_contacts: simulator gone?')
    assert status.state_lost and status.state_timeouts == 1
    core.sample(contacts(3 * MS), 2.0)
    assert core.status().message == 'ok' and core.status().state_timeouts == 1


def test_the_status_is_due_every_period_and_at_once_on_a_change():
    core = GaitPhaseCore(DetectorParams(),
                         GaitPhaseSupervision(state_timeout_s=1.0, status_period_s=2.0))
    assert core.status_due(0.0)                       # the first report
    core.sample(contacts(0), 0.05)
    assert not core.status_due(0.1)                   # a sample is no change of health
    core.ignored('undecodable', 0.2)
    assert core.status_due(0.2) and not core.status_due(0.3)
    assert not core.status_due(2.1) and core.status_due(2.2)   # the period, from the last
    core.sample(contacts(MS), 2.3)
    core.tick(3.4)                                    # silent: said at once
    assert core.state_lost and core.status_due(3.4)


def test_status_period_must_be_positive():
    with pytest.raises(ValueError, match='status_period_s'):
        GaitPhaseSupervision(status_period_s=0.0)
