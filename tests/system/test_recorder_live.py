"""biped-record against live publishers: no loss at 1 kHz, sim-time stamps, interop, signals."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.context import Context
from rosgraph_msgs.msg import Clock

from biped_bag import bagio
from traffic import JOINTS, TrafficNode, expected_position, stamp_of
from biped_common.dds import allocate_domain_id, isolated_env, release_domain_id

TICKS = 2000       # 2 s at 1 kHz, 5 messages per tick
DT_NS = 1_000_000
RECORD = [sys.executable, '-m', 'biped_bag.recorder']


def _stop(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout: float = 20.0) -> None:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope='module')
def ros():
    """Own domain + context for this module's in-test node and recorder subprocesses."""
    domain = allocate_domain_id()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield isolated_env(domain), ctx
    finally:
        rclpy.try_shutdown(context=ctx)
        release_domain_id(domain)


def _wait_ready(path: Path, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    t_end = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, 'recorder exited early'
        assert time.monotonic() < t_end, 'recorder never became ready'
        time.sleep(0.05)


@pytest.fixture(scope='module', params=['auto', 'best_effort'])
def recording(request, ros, tmp_path_factory):
    """Record TICKS ticks of 5 topics plus a topic that appears late; stop with SIGTERM.
    Once with the readers' reliability as offered (reliable), once best effort."""
    env, ctx = ros
    tmp = tmp_path_factory.mktemp('rec')
    bag, stats = tmp / 'run', tmp / 'stats.json'
    node = TrafficNode(context=ctx, name=f'traffic_main_{request.param}')
    proc = subprocess.Popen(RECORD + ['--output', str(bag), '--stats', str(stats),
                                      '--reliability', request.param], env=env,
                            stderr=subprocess.PIPE, text=True)
    late = None
    try:
        assert node.wait_for_subscribers(20.0), 'recorder did not subscribe'
        readers = {s.qos_profile.reliability
                   for s in node.get_subscriptions_info_by_topic('/joint_states')}
        node.run(TICKS // 2, 1000.0)
        # A topic that appears while recording is discovered and recorded from then on.
        from diagnostic_msgs.msg import DiagnosticArray
        late = node.create_publisher(DiagnosticArray, '/sim/status', 10)
        t_end = time.monotonic() + 10.0
        while late.get_subscription_count() == 0 and time.monotonic() < t_end:
            node.run(1, 1000.0, start=node.sent['/clock'])
        for _ in range(10):
            msg = DiagnosticArray()
            msg.header.stamp.sec = 100  # a stamp that cannot be mistaken for the clock's
            late.publish(msg)
        node.sent['/sim/status'] = 10
        rest = TICKS - node.sent['/clock']
        node.run(rest, 1000.0, start=node.sent['/clock'])
        time.sleep(0.3)
        t0 = time.monotonic()
        _stop(proc, signal.SIGTERM)
        stop_s = time.monotonic() - t0
        err = proc.stderr.read()
    finally:
        _stop(proc, signal.SIGKILL)
        node.destroy_node()
    return {'bag': bag, 'stats': json.loads(stats.read_text()), 'sent': dict(node.sent),
            'rc': proc.returncode, 'stderr': err, 'stop_s': stop_s,
            'reliability': request.param, 'readers': readers}


def test_readers_reliability_as_asked(recording):
    from rclpy.qos import ReliabilityPolicy
    expected = {'auto': ReliabilityPolicy.RELIABLE, 'best_effort': ReliabilityPolicy.BEST_EFFORT}
    assert recording['readers'] == {expected[recording['reliability']]}


def test_sigterm_closes_a_complete_bag(recording):
    assert recording['rc'] == 0, recording['stderr']
    # (within its drain bound of 10 s: no hang; a loaded machine slows the drain itself)
    assert recording['stop_s'] < 15.0
    assert 'Traceback' not in recording['stderr']
    info = bagio.open_bag(recording['bag'])  # footer, summary and metadata present
    assert info.version == 9


def test_no_message_lost_at_1khz(recording):
    recorded = {t: v['count'] for t, v in recording['stats']['topics'].items()}
    assert recording['stats']['lost_reported_by_dds'] == {}
    assert recording['stats']['missed_by_sequence'] == {}
    assert recorded == recording['sent']
    # (at least TICKS: ticks keep flowing while the recorder discovers the late topic, which can
    # take longer than the rest of the run on a loaded machine)
    assert recording['sent']['/joint_states'] >= TICKS
    info = bagio.open_bag(recording['bag'])
    assert {t: i.count for t, i in info.topics.items()} == recording['sent']


def test_metadata_is_rosbag2_jazzy_v9_with_offered_qos(recording):
    meta = yaml.safe_load((recording['bag'] / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert len(info['relative_file_paths']) == 1
    assert info['relative_file_paths'][0].endswith('.mcap')
    assert list(recording['bag'].iterdir()) and len(list(recording['bag'].glob('*.mcap'))) == 1
    for entry in info['topics_with_message_count']:
        topic = entry['topic_metadata']
        assert topic['serialization_format'] == 'cdr'
        assert topic['type_description_hash'].startswith('RIHS01_')
        (qos,) = topic['offered_qos_profiles']
        assert qos['reliability'] == 'reliable' and qos['durability'] == 'volatile'
    assert '/rosout' not in {e['topic_metadata']['name']
                             for e in info['topics_with_message_count']}


def test_log_times_are_simulation_time(recording):
    per_topic: dict[str, list[int]] = {}
    for topic, t_ns, msg in bagio.read_messages(recording['bag']):
        per_topic.setdefault(topic, []).append(t_ns)
        if topic == '/joint_states':
            k = round(msg.header.stamp.nanosec / DT_NS) + 1000 * msg.header.stamp.sec - 1
            assert list(msg.name) == list(JOINTS)
            assert msg.position[2] == pytest.approx(expected_position(k, 2))
            assert t_ns == (k + 1) * DT_NS
        elif topic == '/clock':
            assert t_ns == msg.clock.sec * 10**9 + msg.clock.nanosec
    expected = [(k + 1) * DT_NS for k in range(recording['sent']['/clock'])]
    for topic in ('/clock', '/joint_states', '/l_foot/wrench', '/r_foot/wrench', '/gait_phase'):
        assert per_topic[topic] == expected, topic
    assert per_topic['/sim/status'] == [100 * 10**9] * 10


def test_rosbags_and_mcap_readers_agree(recording):
    ours = [(t, ts, raw) for t, ts, raw, _ in bagio.read_raw(recording['bag'])]
    (mcap_file,) = recording['bag'].glob('*.mcap')
    with mcap_file.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        theirs, decoded = [], []
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            theirs.append((channel.topic, message.log_time, bytes(message.data)))
            decoded.append(msg)
    assert sorted(theirs) == sorted(ours)
    by_rosbags = {(t, ts): m for t, ts, m in
                  bagio.read_messages(recording['bag'], ['/joint_states'])}
    for (topic, ts, _), msg in zip(theirs, decoded):
        if topic == '/joint_states':
            assert list(msg.position) == list(by_rosbags[(topic, ts)].position)
            assert msg.header.stamp.nanosec == by_rosbags[(topic, ts)].header.stamp.nanosec


def test_refuses_to_overwrite_an_existing_bag(tmp_path, ros):
    env, _ = ros
    (tmp_path / 'taken').mkdir()
    # (an empty directory is a reservation, which the recorder takes: tests/unit/
    # test_bag_reservation.py)
    (tmp_path / 'taken' / 'metadata.yaml').write_text('a bag was here\n')
    res = subprocess.run(RECORD + ['--output', str(tmp_path / 'taken')], env=env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.count('\n') == 1 and 'refusing to overwrite' in res.stderr


def test_a_queue_taken_too_late_is_reported_not_silent(ros, tmp_path):
    """A keep-last queue of 1 polled every 0.1 s at 1 kHz keeps 1 message in ~100: DDS
    reports no loss (nothing was lost in transport), the writers' sequence numbers show the
    rest missing, in the stats, the summary line and a warning."""
    env, ctx = ros
    bag, ready, stats = tmp_path / 'shallow', tmp_path / 'ready', tmp_path / 'stats.json'
    node = TrafficNode(context=ctx, name='traffic_shallow')
    proc = subprocess.Popen(
        RECORD + ['--output', str(bag), '--topics', '/joint_states', '--depth', '1',
                  '--poll-period', '0.1', '--ready-file', str(ready), '--stats', str(stats)],
        env=env, stderr=subprocess.PIPE, text=True)
    try:
        _wait_ready(ready, proc)
        node.run(1, 1000.0)
        time.sleep(0.3)      # the first message taken: the baseline
        node.run(1500, 1000.0, start=1)
        time.sleep(0.5)
        _stop(proc, signal.SIGTERM)
        err = proc.stderr.read()
    finally:
        _stop(proc, signal.SIGKILL)
        node.destroy_node()
    assert proc.returncode == 0, err
    st = json.loads(stats.read_text())
    recorded, missed = st['topics']['/joint_states']['count'], st['missed_by_sequence']
    assert st['lost_reported_by_dds'] == {}
    # everything after the baseline is either in the bag or counted missed
    assert recorded + missed['/joint_states'] == node.sent['/joint_states']
    assert missed['/joint_states'] > 1000
    assert 'never received so far' in err and 'missed (sequence numbers)' in err


def test_sigkill_then_recover_keeps_all_but_the_tail(ros, tmp_path):
    env, ctx = ros
    bag, ready = tmp_path / 'killed', tmp_path / 'ready'
    node = TrafficNode(context=ctx, name='traffic_kill')
    proc = subprocess.Popen(
        RECORD + ['--output', str(bag), '--topics', '/clock', '/joint_states',
                  '--chunk-size', '16384', '--chunk-interval', '0.2', '--ready-file', str(ready)],
        env=env, stderr=subprocess.DEVNULL)
    try:
        _wait_ready(ready, proc)
        assert json.loads(ready.read_text()) == ['/clock', '/joint_states']
        node.run(1500, 1000.0)
        time.sleep(1.0)   # the recorder has taken what was sent (a loaded one lags behind)
        proc.kill()
        proc.wait(10)
    finally:
        _stop(proc, signal.SIGKILL)
        node.destroy_node()
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(bagio.BagError, match='biped-bag-recover'):
        bagio.open_bag(bag)
    res = subprocess.run([sys.executable, '-m', 'biped_bag.bag_recover', str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    stamps = [t for topic, t, _ in bagio.read_messages(bag, ['/joint_states'])]
    # An exact prefix of what was published; at most ~0.3 s (chunk interval + drain) lost.
    assert stamps == [(k + 1) * DT_NS for k in range(len(stamps))]
    assert len(stamps) >= 1500 - 400


def test_message_without_stamp_is_logged_at_the_clock_published_before_it(ros, tmp_path):
    """The recorder takes its readers' messages in batches (``--poll-period``); a batch is
    written in publication order, so a stampless message published right after tick k's
    ``/clock`` gets tick k's time, not the batch's last clock (topics taken one by one) nor an
    older one."""
    from std_msgs.msg import String
    env, ctx = ros
    bag, ready = tmp_path / 'notes', tmp_path / 'ready'
    node = TrafficNode(context=ctx, name='traffic_notes')
    notes = node.create_publisher(String, '/note', node.pubs['/clock'].qos_profile)
    proc = subprocess.Popen(
        RECORD + ['--output', str(bag), '--topics', '/note', '/clock', '--poll-period', '0.05',
                  '--ready-file', str(ready)], env=env, stderr=subprocess.PIPE, text=True)
    ticks = 400
    try:
        _wait_ready(ready, proc)
        for k in range(ticks):
            node.pubs['/clock'].publish(Clock(clock=stamp_of(k, DT_NS)))
            notes.publish(String(data=str(k)))
            time.sleep(0.001)
        time.sleep(0.3)
        _stop(proc, signal.SIGTERM)
        assert proc.returncode == 0, proc.stderr.read()
    finally:
        _stop(proc, signal.SIGKILL)
        node.destroy_node()
    logged = {int(msg.data): t_ns for _, t_ns, msg in bagio.read_messages(bag, ['/note'])}
    assert logged == {k: (k + 1) * DT_NS for k in range(ticks)}


def test_queues_short_for_the_poll_period_are_a_warning(ros, tmp_path):
    env, _ = ros
    res = subprocess.run(RECORD + ['--output', str(tmp_path / 'short'), '--duration', '0.3',
                                   '--depth', '50', '--poll-period', '0.01'],
                         env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert ('--depth 50 holds less than 10 poll periods of a 1000 Hz topic (--poll-period '
            '0.01 s)') in res.stderr
    res = subprocess.run(RECORD + ['--output', str(tmp_path / 'enough'), '--duration', '0.3',
                                   '--depth', '100', '--poll-period', '0.01'],
                         env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and 'holds less than' not in res.stderr, res.stderr


BAD_OPTIONS = {
    # beyond what rclpy's timers / QoS take: died after the bag was created (43-byte stub)
    'chunk interval': (['--chunk-interval', '1e12'], '--chunk-interval 1000000000000.0'),
    'discovery interval': (['--discovery-interval', '1e12'],
                           '--discovery-interval 1000000000000.0'),
    'poll period': (['--poll-period', '0.5'], '--poll-period 0.5: must be in [0.001, 0.1]'),
    'depth': (['--depth', '99999999999'], '--depth 99999999999: must be in [1, 2147483647]'),
    'ready file': (['--ready-file', '{tmp}/gone/ready'], '--ready-file {tmp}/gone/ready'),
    'ready file in /proc': (['--ready-file', '/proc/x/ready'], '--ready-file /proc/x/ready'),
    'ready file is a dir': (['--ready-file', '{tmp}'], 'is a directory'),
    'stats': (['--stats', '/proc/x/stats.json'], '--stats /proc/x/stats.json'),
    'exclude': (['--exclude', '['], "--exclude: '[' is not a valid regular expression"),
    'empty topic': (['--topics', '/nope', ''], "--topics: '' is not a topic name"),
    'bad topic': (['--topics', '/a b'], "--topics: '/a b' is not a valid topic name"),
    'unknown ros arg': (['--ros-args', '--bogus'], 'unknown ROS argument(s) after --ros-args'),
    'invalid ros arg': (['--ros-args', '-p'], "Couldn't parse trailing -p flag"),
}


@pytest.mark.parametrize('case', sorted(BAD_OPTIONS))
def test_bad_option_is_one_line_exit_2_before_the_bag_exists(case, ros, tmp_path):
    """With publishers about (the depth and the ready file only failed once a topic was
    subscribed): one line, exit 2, and no bag directory left to block the name."""
    env, ctx = ros
    args, text = BAD_OPTIONS[case]
    args = [a.replace('{tmp}', str(tmp_path)) for a in args]
    bag = tmp_path / 'bag'
    node = TrafficNode(context=ctx, name='traffic_bad_options')
    try:
        res = subprocess.run(RECORD + ['--output', str(bag), '--duration', '2', *args], env=env,
                             capture_output=True, text=True, timeout=60)
    finally:
        node.destroy_node()
    assert res.returncode == 2, res.stderr[-2000:]
    assert 'Traceback' not in res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith('biped-record: error: '), res.stderr[-2000:]
    assert text.replace('{tmp}', str(tmp_path)) in last, last
    assert not bag.exists()


def test_output_that_cannot_be_created_is_one_line_exit_2(ros, tmp_path):
    env, _ = ros
    (tmp_path / 'file').write_text('')
    for out, text in (('/proc/x', 'cannot create a directory in /proc'),
                      (str(tmp_path / 'file' / 'bag'), 'is not a directory')):
        res = subprocess.run(RECORD + ['--output', out, '--duration', '1'], env=env,
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 2, res.stderr[-2000:]
        assert res.stderr.count('\n') == 1 and text in res.stderr, res.stderr[-2000:]
        assert res.stderr.startswith(f'biped-record: error: --output {out}: ')


def test_topic_without_messages_is_a_warning_and_a_relative_name_is_absolute(ros, tmp_path):
    env, ctx = ros
    bag = tmp_path / 'bag'
    node = TrafficNode(context=ctx, name='traffic_relative')
    try:
        # (no --ready-file: it waits for every requested topic, /nope never comes)
        proc = subprocess.Popen(RECORD + ['--output', str(bag), '--topics', 'clock', '/nope'],
                                env=env, stderr=subprocess.PIPE, text=True)
        try:
            t_end = time.monotonic() + 20.0
            while node.pubs['/clock'].get_subscription_count() == 0:
                assert proc.poll() is None, 'recorder exited early'
                assert time.monotonic() < t_end, 'recorder never subscribed to /clock'
                time.sleep(0.05)
            node.run(10, 1000.0)
            time.sleep(0.5)
        finally:
            _stop(proc)
        err = proc.stderr.read()
    finally:
        _stop(proc, signal.SIGKILL)
        node.destroy_node()
    assert proc.returncode == 0, err[-2000:]
    assert 'no messages on /nope' in err and 'no messages on /clock' not in err
    assert bagio.open_bag(bag).topics['/clock'].count == 10
