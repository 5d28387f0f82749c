"""biped-walk --loop-qos and --record-qos: the reliability of the loop nodes' subscriptions
and of the recorder's readers in a walk."""

from __future__ import annotations

import time

import pytest
from rclpy.qos import ReliabilityPolicy

from biped_bag.recorder import RELIABILITY_CHOICES as RECORDER_RELIABILITY
from biped_bringup.walk import (
    LOOP_NODES, LOOP_QOS_CHOICES, RECORD_QOS, build_parser, lost_warning, main, record_qos,
    recorder_missed, walk_params,
)
from biped_common import topics
from biped_common.qos_ros import RELIABILITY_CHOICES
from ros_helpers import RosProbe
from walk_helpers import running_walk


def _loop_qos(argv: list[str]) -> dict[str, str]:
    params = walk_params(build_parser().parse_args(argv))
    return {node: params[node]['ros__parameters']['qos_reliability']
            for node in LOOP_NODES.values()}


def test_the_walk_subscribes_the_loop_best_effort_unless_asked_otherwise():
    assert set(LOOP_QOS_CHOICES) == set(RELIABILITY_CHOICES)
    assert _loop_qos([]) == dict.fromkeys(LOOP_NODES.values(), 'best_effort')
    assert _loop_qos(['--loop-qos', 'reliable']) == dict.fromkeys(LOOP_NODES.values(), 'reliable')
    # an explicit --set wins, for its node only
    assert _loop_qos(['--set', 'controller:qos_reliability:=reliable']) == {
        'biped_sim': 'best_effort', 'biped_gait_phase': 'best_effort',
        'biped_impedance_controller': 'reliable'}


def test_a_bad_loop_qos_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(['--loop-qos', 'sometimes'])
    assert exc.value.code == 2
    assert "--loop-qos: invalid choice: 'sometimes'" in capsys.readouterr().err


def test_record_qos_maps_onto_the_recorders_reliability(capsys):
    assert set(RECORD_QOS.values()) == set(RECORDER_RELIABILITY)
    assert RECORD_QOS == {'best_effort': 'best_effort', 'reliable': 'auto'}
    # reliable unless asked: a best-effort recorder loses samples when it is starved
    assert record_qos(build_parser().parse_args([])) == 'reliable'
    assert record_qos(build_parser().parse_args(['--record-qos', 'best_effort'])) == (
        'best_effort')
    assert main(['--no-record', '--record-qos', 'reliable']) == 2
    assert capsys.readouterr().err.strip() == (
        'biped-walk: error: --record-qos has no effect with --no-record')


#: (topic, node name) of every loop subscription, and of the recorder's readers
LOOP_READERS = [(topics.JOINT_COMMANDS, 'biped_sim'), (topics.FOOT_CONTACTS, 'biped_gait_phase'),
                *((t, 'biped_impedance_controller') for t in (
                    topics.JOINT_STATES, topics.GROUND_TRUTH_ODOM, topics.FOOT_WRENCH['left'],
                    topics.FOOT_WRENCH['right'], topics.GAIT_PHASE))]


def test_a_walk_has_best_effort_readers_and_reliable_publishers(tmp_path):
    """In the running system with ``--record-qos best_effort``: the loop nodes' readers and
    the recorder's readers of the loop topics are best effort, every publisher of a loop topic
    reliable, and the recorder's reader of the latched (transient-local) /sim/status reliable,
    so that it gets the history."""
    argv = ['--duration', '30', '--bag', str(tmp_path / 'bag'), '--placement', 'none', '--quiet',
            '--record-qos', 'best_effort']
    with running_walk(argv) as w, RosProbe(w.env) as probe:   # the loop runs
        graph = probe.node
        t_end = time.monotonic() + 10.0
        while True:   # the probe's own discovery of the graph
            subs = {t: graph.get_subscriptions_info_by_topic(t)
                    for t in [*(t for t, _ in LOOP_READERS), topics.SIM_STATUS]}
            pubs = {t: graph.get_publishers_info_by_topic(t) for t, _ in LOOP_READERS}
            recorder = [s for t, _ in LOOP_READERS for s in subs[t]
                        if s.node_name == 'biped_recorder_readers']
            status = [s for s in subs[topics.SIM_STATUS]
                      if s.node_name == 'biped_recorder_readers']
            seen = all(any(s.node_name == node for s in subs[topic])
                       for topic, node in LOOP_READERS)
            if (seen and len(recorder) == len(LOOP_READERS) and status and all(pubs.values())
                    or time.monotonic() > t_end):
                break
            time.sleep(0.1)
    for topic, node in LOOP_READERS:
        mine = [s.qos_profile.reliability for s in subs[topic] if s.node_name == node]
        assert mine == [ReliabilityPolicy.BEST_EFFORT], (topic, node, mine)
        assert [p.qos_profile.reliability for p in pubs[topic]] == [
            ReliabilityPolicy.RELIABLE], topic
    assert len(recorder) == len(LOOP_READERS)
    assert all(s.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for s in recorder)
    assert [s.qos_profile.reliability for s in status] == [ReliabilityPolicy.RELIABLE]


def test_recorder_missed_takes_the_larger_count_per_topic():
    assert recorder_missed(None) is None
    assert recorder_missed({'lost_reported_by_dds': {}, 'missed_by_sequence': {}}) == 0
    # /a: a best-effort loss seen by both; /b: a queue overflow; /c: two publishers
    assert recorder_missed({'lost_reported_by_dds': {'/a': 3, '/c': 2},
                            'missed_by_sequence': {'/a': 3, '/b': 5}}) == 3 + 5 + 2


def test_a_walk_names_the_samples_dds_reports_lost_to_its_recorder():
    assert lost_warning(None) is None
    assert lost_warning({'total': 10, 'lost_reported_by_dds': {}}) is None
    assert lost_warning({'lost_reported_by_dds': {}, 'missed_by_sequence': {}}) is None
    assert lost_warning({'lost_reported_by_dds': {'/joint_states': 2, '/clock': 1},
                         'missed_by_sequence': {'/joint_states': 4}}) == (
        'biped-walk: warning: the recorder did not get every message: DDS reports 3 lost '
        '(/clock 1, /joint_states 2); the sequence numbers show 4 missed (/joint_states 4). '
        'The bag misses them')
