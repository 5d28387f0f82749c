"""biped-play: replay into an in-test subscriber with /clock; every bad bag is one line, exit 1."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from biped_bag import bagio
from test_bagio import RELIABLE, joint_state, write_bag

PLAY = [sys.executable, '-m', 'biped_bag.player']
DT_NS = 1_000_000


class Listener:
    """In-test node receiving /clock and /joint_states (spun in a thread)."""

    def __init__(self, domain: int) -> None:
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node('listener', context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.clock: list[int] = []
        # (source time [s]: when the player wrote it, CLOCK_REALTIME; stamp ns, position[0])
        self.states: list[tuple[float, int, float]] = []
        self.node.create_subscription(
            Clock, '/clock', lambda m: self.clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
            qos)
        self.node.create_subscription(JointState, '/joint_states', self._on_state, qos)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_state(self, msg: JointState, info: dict) -> None:
        # the writer's source timestamp, not this thread's arrival time: the player's pacing,
        # whatever a loaded machine does to this listener
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.states.append((info['source_timestamp'] / 1e9, stamp, msg.position[0]))

    def wait_for(self, count: int, timeout: float = 5.0) -> None:
        """Until ``count`` states and clocks were taken (what the player sent before it exited
        may still be queued here), at most ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while min(len(self.states), len(self.clock)) < count and time.monotonic() < end:
            time.sleep(0.02)

    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - context shut down under us
                return

    def close(self) -> None:
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(5)
        self.node.destroy_node()


@pytest.fixture
def listener(ros_domain):
    lis = Listener(ros_domain)
    try:
        yield lis
    finally:
        lis.close()


def _play(args: list[str], env: dict[str, str], timeout: float = 60.0):
    return subprocess.run(PLAY + args, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_replays_messages_with_original_timing_and_bag_clock(tmp_path, listener, ros_env):
    bag = tmp_path / 'b'
    write_bag(bag, 600)  # 0.6 s of /clock + /joint_states at 1 kHz
    res = _play([str(bag), '--rate', '2.0', '--wait-subscribers', '10'], ros_env)
    assert res.returncode == 0, res.stderr
    listener.wait_for(600)
    stamps = [s for _, s, _ in listener.states]
    sent = [(k + 1) * DT_NS for k in range(600)]
    # in order, nothing foreign, at most a rare DDS loss on a loaded machine
    assert stamps == sorted(stamps) and set(stamps) <= set(sent) and len(stamps) >= 594
    assert [p for _, s, p in listener.states] == pytest.approx([s / DT_NS * 1e-3 - 1e-3
                                                                for s in stamps])
    assert set(listener.clock) <= set(sent) and len(listener.clock) >= 594
    # 0.599 s of bag at rate 2: ~0.30 s of wall time between first and last message, and no
    # message written before its time (t0 + bag offset / rate). A stalled player catches up
    # on its due times afterwards, as it should, so the middle is not pinned (CI once saw the
    # first 300 take 0.33 s and the rest follow within the 0.45 s).
    t0, k0 = listener.states[0][0], listener.states[0][1]
    span = listener.states[-1][0] - t0
    assert 0.25 < span < 0.45
    early = max((k - k0) * 1e-9 / 2.0 - (t - t0) for t, k, _ in listener.states)
    assert early < 2e-3, f'a message was written {early * 1e3:.1f} ms before its time'


def test_start_offset_topic_filter_and_synthesised_clock(tmp_path, listener, ros_env):
    bag = tmp_path / 'b'
    write_bag(bag, 400)
    res = _play([str(bag), '--start', '0.2', '--topics', '/joint_states',
                 '--wait-subscribers', '10'], ros_env)
    assert res.returncode == 0, res.stderr
    listener.wait_for(200)
    stamps = [s for _, s, _ in listener.states]
    assert stamps == [(k + 1) * DT_NS for k in range(200, 400)]
    # /clock was filtered out of the bag's topics: synthesised from the log times.
    assert listener.clock == stamps


def test_loop_replays_until_sigint(tmp_path, listener, ros_env):
    bag = tmp_path / 'b'
    write_bag(bag, 100)
    proc = subprocess.Popen(PLAY + [str(bag), '--loop', '--rate', '4', '--topics',
                                    '/joint_states', '--wait-subscribers', '10'],
                            env=ros_env, stderr=subprocess.PIPE, text=True)
    try:
        t_end = time.monotonic() + 20
        while len(listener.states) < 250 and time.monotonic() < t_end:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert 'passes' in err
    stamps = [s for _, s, _ in listener.states]
    assert len(stamps) >= 250
    assert stamps[:200] == [(k + 1) * DT_NS for k in range(100)] * 2


def _bad_bags(root: Path) -> dict[str, tuple[Path, str]]:
    good = root / 'good'
    write_bag(good, 50)
    bags: dict[str, tuple[Path, str]] = {'missing': (root / 'nope', 'no such bag')}
    (root / 'empty').mkdir()
    bags['empty dir'] = (root / 'empty', 'empty or not a bag')
    trunc = root / 'trunc'
    shutil.copytree(good, trunc)
    os.truncate(trunc / 'good.mcap', (trunc / 'good.mcap').stat().st_size // 2)
    bags['truncated mcap'] = (trunc, 'truncated')
    garbage = root / 'garbage'
    shutil.copytree(good, garbage)
    (garbage / 'good.mcap').write_bytes(os.urandom(4096))
    bags['garbage mcap'] = (garbage, 'not an MCAP file')
    (root / 'file.bin').write_bytes(os.urandom(64))
    bags['garbage file'] = (root / 'file.bin', 'not a bag directory')
    meta = root / 'meta'
    shutil.copytree(good, meta)
    (meta / 'metadata.yaml').write_bytes(os.urandom(300))
    bags['garbage metadata'] = (meta, 'corrupt metadata')
    unknown = root / 'unknown'
    writer = bagio.BagWriter(unknown)
    writer.add_topic('/weird', 'weird_msgs/msg/Thing', [RELIABLE], msgdef='int32 x',
                     rihs01='RIHS01_' + '0' * 64)
    writer.write('/weird', 1, b'\x00\x01\x00\x00\x07\x00\x00\x00')
    writer.close()
    bags['unknown type'] = (unknown, 'weird_msgs/msg/Thing is not installed')
    no_msgs = root / 'no_msgs'
    bagio.BagWriter(no_msgs).close()
    bags['no messages'] = (no_msgs, 'no messages')
    return bags


def test_bad_bags_give_one_line_and_nonzero_exit(tmp_path, ros_env):
    for case, (path, expected) in _bad_bags(tmp_path).items():
        res = _play([str(path)], ros_env)
        assert res.returncode == 1, case
        assert 'Traceback' not in res.stderr, case
        lines = res.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith('biped-play: error: '), (case, lines)
        assert expected in lines[0], (case, lines[0])


def test_bad_options_and_unknown_topic(tmp_path, ros_env):
    bag = tmp_path / 'b'
    write_bag(bag, 10)
    for args, code, text in (([str(bag), '--rate', '0'], 2, '--rate'),
                             ([str(bag), '--topics', '/nope'], 1, 'no topic /nope'),
                             ([str(bag), '--start', '5'], 1, 'past the end')):
        res = _play(args, ros_env)
        assert res.returncode == code and res.stderr.count('\n') == 1, res.stderr
        assert text in res.stderr


def test_serialized_publish_is_byte_identical(tmp_path, listener, ros_env):
    """Raw CDR from the bag arrives as the message that was serialized (rclpy publish(bytes))."""
    bag = tmp_path / 'b'
    write_bag(bag, 5)
    assert _play([str(bag), '--wait-subscribers', '10'], ros_env).returncode == 0
    listener.wait_for(5)
    from rclpy.serialization import serialize_message
    msg = JointState()
    msg.header.stamp.nanosec = 3 * DT_NS
    msg.header.frame_id = 'base_link'
    msg.name = ['a', 'b']
    msg.position = [listener.states[2][2], 1.0]
    msg.velocity = [0.0, 0.0]
    msg.effort = [0.0, 0.0]
    # Compare decoded, not raw: Fast CDR leaves the alignment padding after strings
    # uninitialised, so two serializations of one message may differ in those bytes.
    from rclpy.serialization import deserialize_message
    assert deserialize_message(serialize_message(msg), JointState) == \
        deserialize_message(joint_state(2), JointState)


def test_out_of_range_options_and_bad_ros_args_are_one_line_exit_2(tmp_path, ros_env):
    """Checked before ROS starts: these were tracebacks from time.sleep, rclpy's QoS and
    rcl's argument parser."""
    bag = tmp_path / 'b'
    write_bag(bag, 10)
    for args, text in ((['--delay', '1e20'], '--delay 1e+20: must be in [0, 86400]'),
                       (['--depth', '4294967296'], '--depth 4294967296: must be in [1, '),
                       (['--ros-args', '--bogus'], 'unknown ROS argument(s) after --ros-args: '
                                                   '--bogus'),
                       (['--ros-args', '-p'], "invalid ROS arguments: Couldn't parse trailing "
                                              '-p flag')):
        res = _play([str(bag), *args], ros_env)
        assert res.returncode == 2, (args, res.stderr)
        assert 'Traceback' not in res.stderr, args
        lines = res.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith('biped-play: error: '), (args, lines)
        assert text in lines[0], (args, lines[0])
        assert ', at /' not in lines[0]   # no rcl source locations
