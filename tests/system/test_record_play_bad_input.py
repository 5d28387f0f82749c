"""Bad input to biped-record / biped-play / biped-system --record: one line naming the value,
exit 2 for a bad option (1 for a run-time failure), no traceback, and never a half-written bag.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from biped_bag import bagio, recorder
from biped_common import cli
from biped_common import main_ros

SYSTEM = [sys.executable, '-m', 'biped_bringup.composed']


# ---------------------------------------------------------------- shared helpers (cli.py)


def test_range_error_names_the_value_and_prints_int_bounds_in_full():
    assert cli.range_error('--depth', 5, 1, cli.QOS_DEPTH_MAX) is None
    assert cli.range_error('--depth', 0, 1, cli.QOS_DEPTH_MAX) == \
        '--depth 0: must be in [1, 2147483647]'
    assert cli.range_error('--delay', 1e20, 0.0, cli.MAX_WAIT_S) == \
        '--delay 1e+20: must be in [0, 86400]'


def test_regex_and_topic_name_types():
    assert cli.regex('') == '' and cli.regex('^/a$') == '^/a$'
    with pytest.raises(argparse.ArgumentTypeError, match=r"'\[' is not a valid regular"):
        cli.regex('[')
    assert cli.topic_name('/clock') == '/clock' and cli.topic_name('a/b') == '/a/b'
    for bad in ('', '  ', '/a b', '/1a', '//x'):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(bad).replace('/', '.')):
            cli.topic_name(bad)


def test_bad_ros_args_exit_2_with_one_line(capsys):
    assert main_ros.argv_without_ros_args('t', ['t', '--x', '--ros-args', '-p', 'a:=1']) == \
        ['t', '--x']
    for argv, text in ((['t', '--ros-args', '--bogus'], 'unknown ROS argument(s) after '
                                                        '--ros-args: --bogus'),
                       (['t', '--ros-args', '-p'], "invalid ROS arguments: Couldn't parse "
                                                   'trailing -p flag.')):
        with pytest.raises(SystemExit) as exc:
            main_ros.argv_without_ros_args('t', argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and err.startswith('t: error: ') and text in err, err
        assert ', at /' not in err


def test_location_checks_probe_without_touching_the_path(tmp_path):
    ready = tmp_path / 'ready'
    assert cli.file_location_error('--ready-file', ready) is None
    assert list(tmp_path.iterdir()) == []   # the probe is gone and the file never appeared
    assert 'is a directory' in cli.file_location_error('--stats', tmp_path)
    assert cli.file_location_error('--stats', tmp_path / 'no' / 's.json') == \
        f'--stats {tmp_path}/no/s.json: no directory {tmp_path}/no'
    assert cli.dir_location_error('--output', tmp_path / 'a' / 'b') is None
    assert list(tmp_path.iterdir()) == []
    (tmp_path / 'file').write_text('')
    assert 'is not a directory' in cli.dir_location_error('--output', tmp_path / 'file' / 'b')
    assert 'cannot create a directory in /proc' in cli.dir_location_error('--o', Path('/proc/x'))


# ---------------------------------------------------------------- failures after the bag exists


@pytest.fixture
def ros_default():
    """The default context (the recorder node uses it) with a publisher on /rpb_chatter."""
    rclpy.init()
    node = rclpy.create_node('rpb_publisher')
    node.create_publisher(String, '/rpb_chatter', 10)
    t_end = time.monotonic() + 10.0
    while '/rpb_chatter' not in dict(node.get_topic_names_and_types()):
        assert time.monotonic() < t_end, 'own publisher never in the graph'
        time.sleep(0.02)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _args(out: Path, *extra: str) -> argparse.Namespace:
    return recorder.build_parser().parse_args(['--output', str(out), '--topics', '/rpb_chatter',
                                               *extra])


def test_failure_while_subscribing_still_closes_a_readable_bag(ros_default, tmp_path):
    """A failure inside the Recorder after the bag was created (here a depth rclpy rejects,
    which check_args now stops first) leaves a complete bag, not a 43-byte stub."""
    out = tmp_path / 'bag'
    args = _args(out)
    args.depth = 2**40
    with pytest.raises(TypeError):
        recorder.Recorder(args, out)
    assert (out / 'metadata.yaml').exists()
    # (the topic was added just before its subscription failed)
    assert bagio.open_bag(out, require_messages=False).topics['/rpb_chatter'].count == 0


def test_ready_file_that_fails_at_run_time_stops_with_a_complete_bag(ros_default, tmp_path):
    out = tmp_path / 'bag'
    node = recorder.Recorder(_args(out, '--ready-file', str(tmp_path / 'gone' / 'ready')), out)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        t_end = time.monotonic() + 20.0
        while not node.done.done():
            assert time.monotonic() < t_end, 'recorder never stopped'
            executor.spin_once(timeout_sec=0.1)
        node.finish(out, 0.0, None)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert node.error == f'cannot write the ready file {tmp_path}/gone/ready: ' \
                         'No such file or directory'
    assert '/rpb_chatter' in bagio.open_bag(out, require_messages=False).topics


def test_stats_that_fail_at_close_keep_the_bag_and_set_the_error(ros_default, tmp_path):
    out = tmp_path / 'bag'
    node = recorder.Recorder(_args(out), out)
    try:
        summary = node.finish(out, 0.0, tmp_path / 'gone' / 's.json')
    finally:
        node.destroy_node()
    assert summary.startswith('biped-record: wrote 0 messages')
    assert node.error == f'cannot write the stats {tmp_path}/gone/s.json: ' \
                         'No such file or directory'
    bagio.open_bag(out, require_messages=False)


# ---------------------------------------------------------------- biped-system --record


def test_system_record_options_are_checked_before_any_node_starts(tmp_path, ros_env):
    bag = tmp_path / 'bag'
    for args, text in (
            (['--record-stats', str(tmp_path / 's.json')], '--record-stats: only with --record'),
            (['--record-topics', '/clock', '--record-compress'],
             '--record-topics, --record-compress: only with --record DIR'),
            (['--record', '/proc/x/bag'],
             '--record /proc/x/bag: cannot create a directory in /proc'),
            (['--record', str(bag), '--record-stats', '/proc/x/s.json'],
             '--record-stats /proc/x/s.json: no directory /proc/x'),
            (['--record', str(bag), '--record-topics', ''],
             "argument --record-topics: '' is not a topic name")):
        res = subprocess.run(SYSTEM + args, env=ros_env, capture_output=True, text=True,
                             timeout=60, stdin=subprocess.DEVNULL)
        assert res.returncode == 2, (args, res.stderr[-2000:])
        assert 'Traceback' not in res.stderr, args
        last = res.stderr.strip().splitlines()[-1]
        assert last.startswith('biped-system: error: ') and text in last, (args, last)
        assert not bag.exists() and not (tmp_path / 's.json').exists(), args
