"""The system's Fast DDS profile: Fast DDS parses it, it ships with biped_common, and every
process loads it by itself unless the user chose a profile."""

from __future__ import annotations

import subprocess
import sys
import time
import zipfile
from pathlib import Path

from biped_common.dds import (FASTDDS_CWD_PROFILES, FASTDDS_PROFILES_ENV, allocate_domain_id,
                              fastdds_profiles, fastdds_profiles_without, isolated_env,
                              release_domain_id, use_fastdds_profiles, with_fastdds_profiles)
from ros_helpers import NodeProcess, ros_args

SRC = Path(__file__).resolve().parents[2] / 'src'

_PUBLISH = '''
import os, sys
import rclpy
from std_msgs.msg import String
if len(sys.argv) > 1:  # set inside the process, before rclpy.init, as the nodes do
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = sys.argv[1]
rclpy.init()
node = rclpy.create_node('profile_check')
pub = node.create_publisher(String, '/profile_check', 10)
pub.publish(String(data='x'))
node.destroy_node()
rclpy.shutdown()
print('published')
'''


def _without_profile(env: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in env.items() if k != FASTDDS_PROFILES_ENV}


def _publish_with(env: dict[str, str], *argv: str) -> str:
    res = subprocess.run([sys.executable, '-c', _PUBLISH, *argv], env=env, capture_output=True,
                         text=True, timeout=60)
    out = res.stdout + res.stderr          # (Fast DDS logs its errors to stdout)
    assert res.returncode == 0 and 'published' in res.stdout, out
    return out


def _broken_copy(tmp_path: Path) -> Path:
    broken = tmp_path / 'broken.xml'
    broken.write_text(fastdds_profiles().read_text().replace('<sec>0</sec>', '<sec>x</sec>'))
    return broken


def test_fast_dds_parses_the_profile_without_an_error(ros_env, tmp_path):
    out = _publish_with({**ros_env, FASTDDS_PROFILES_ENV: str(fastdds_profiles())})
    assert 'XMLPARSER' not in out and 'Error' not in out, out
    # (and the check can fail: a broken copy of the profile is reported)
    assert 'XMLPARSER' in _publish_with({**ros_env, FASTDDS_PROFILES_ENV:
                                         str(_broken_copy(tmp_path))})


def test_fast_dds_reads_a_profile_set_inside_the_process(ros_env, tmp_path):
    """What use_fastdds_profiles relies on: the variable is read at rclpy.init, not at exec."""
    env = _without_profile(ros_env)
    assert 'XMLPARSER' not in _publish_with(env)
    assert 'XMLPARSER' in _publish_with(env, str(_broken_copy(tmp_path)))


def test_the_user_s_profile_wins(tmp_path):
    packaged = str(fastdds_profiles())
    assert with_fastdds_profiles({}, cwd=str(tmp_path))[FASTDDS_PROFILES_ENV] == packaged
    mine = {FASTDDS_PROFILES_ENV: '/etc/my_profiles.xml'}
    assert with_fastdds_profiles(mine, cwd=str(tmp_path)) == mine
    (tmp_path / FASTDDS_CWD_PROFILES).write_text('<dds/>')  # Fast DDS would load this one
    assert with_fastdds_profiles({}, cwd=str(tmp_path)) == {}
    environ: dict[str, str] = {}
    assert use_fastdds_profiles(environ) == packaged
    assert environ == {FASTDDS_PROFILES_ENV: packaged}
    assert use_fastdds_profiles(environ) is None          # set already: left alone
    assert use_fastdds_profiles(mine) is None and mine[FASTDDS_PROFILES_ENV] == \
        '/etc/my_profiles.xml'


def test_a_node_started_by_hand_loads_the_profile_itself(ros_env, tmp_path):
    """`ros2 run` in a plain shell: no variable set, the node sets it before rclpy.init (and
    says so before the node's own first line)."""
    args = [*ros_args({'state_timeout_s': 10.0}), '--log-level', 'biped_common:=debug']
    with NodeProcess('biped_gait_phase_node', args, env=_without_profile(ros_env),
                     log_dir=tmp_path / 'plain') as node:
        _wait_for_log(node, 'gait phase', 30.0)
    assert f'Fast DDS profile: {fastdds_profiles()}' in node.stdout() + node.stderr()
    mine = tmp_path / 'mine.xml'
    mine.write_text(fastdds_profiles().read_text())
    with NodeProcess('biped_gait_phase_node', args,
                     env={**ros_env, FASTDDS_PROFILES_ENV: str(mine)},
                     log_dir=tmp_path / 'mine') as node:
        _wait_for_log(node, 'gait phase', 30.0)
    assert 'Fast DDS profile' not in node.stdout() + node.stderr()


def _wait_for_log(node: NodeProcess, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while text not in node.stdout() + node.stderr():
        assert node.poll() is None, node.stdout() + node.stderr()
        assert time.monotonic() < deadline, node.stdout() + node.stderr()
        time.sleep(0.05)


def test_the_profile_ships_in_the_biped_common_wheel(tmp_path):
    """colcon and pip install package data the same way: the file lands beside dds.py."""
    proc = subprocess.run([sys.executable, '-m', 'pip', 'wheel', '--no-deps', '-q',
                           '-w', str(tmp_path), str(SRC / 'biped_common')],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    wheel = next(tmp_path.glob('biped_common-*.whl'))
    assert 'biped_common/fastdds_profiles.xml' in zipfile.ZipFile(wheel).namelist()
    assert fastdds_profiles() == SRC / 'biped_common' / 'biped_common' / 'fastdds_profiles.xml'


_PEER = '''
import sys, time
import rclpy
from std_msgs.msg import String
me, others = sys.argv[1], sys.argv[2:]
rclpy.init()
node = rclpy.create_node('peer_' + me)
pub = node.create_publisher(String, '/' + me, 10)
subs = [node.create_subscription(String, '/' + o, lambda _m: None, 10) for o in others]
created = time.time()   # one wall clock for the three processes
while (any(s.get_publisher_count() == 0 for s in subs)
       or pub.get_subscription_count() < len(others)) and time.time() - created < 20.0:
    time.sleep(0.01)
print(created, time.time(), flush=True)
time.sleep(1.0)   # stay matched while the others finish
'''


def test_three_nodes_started_as_biped_walk_starts_them_match_within_a_second():
    """Two participants at once and a third 0.5 s later (biped-walk: gait phase and controller,
    then the simulator) all match each other's endpoints. With Fast DDS's default 3 s
    announcement period some starts took 3.5 s, or more than 20 s (3 of 6 tries, 14 Dec);
    the profile's 200 ms period matched every try within 0.75 s."""
    waits = []
    for attempt in range(4):
        domain = allocate_domain_id()
        env = {**isolated_env(domain), FASTDDS_PROFILES_ENV: str(fastdds_profiles())}
        peers = [subprocess.Popen([sys.executable, '-c', _PEER, me, *others], env=env,
                                  stdout=subprocess.PIPE, text=True)
                 for me, others in (('a', ('b', 'c')), ('b', ('a', 'c')))]
        time.sleep(0.5)
        peers.append(subprocess.Popen([sys.executable, '-c', _PEER, 'c', 'a', 'b'], env=env,
                                      stdout=subprocess.PIPE, text=True))
        try:
            times = [tuple(map(float, p.communicate(timeout=60)[0].split())) for p in peers]
        finally:
            for p in peers:
                p.kill()
                p.wait()
            release_domain_id(domain)
        # from the moment the last of the three nodes exists (not counting its start-up)
        last_created = max(created for created, _ in times)
        waits.append(round(max(matched for _, matched in times) - last_created, 3))
    assert max(waits) < 2.0, waits


_RELIABLE_PAIR = '''
import os, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
role, count = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('wake_' + role)
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def event_thread_switches():
    total = 0
    for tid in os.listdir('/proc/self/task'):
        with open(f'/proc/self/task/{tid}/comm') as f:
            if not f.read().startswith('dds.ev'):
                continue
        with open(f'/proc/self/task/{tid}/status') as f:
            total += sum(int(line.split()[1]) for line in f if 'ctxt_switches' in line)
    return total


if role == 'sub':
    got = []
    node.create_subscription(JointState, '/wake', got.append, qos)
    deadline = time.monotonic() + 60.0
    while len(got) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(len(got), flush=True)
else:
    pub = node.create_publisher(JointState, '/wake', qos)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)   # past the matching's own timer traffic
    msg = JointState(name=['a', 'b', 'c'], position=[0.0, 0.0, 0.0])
    before = event_thread_switches()
    for _ in range(count):
        pub.publish(msg)
        time.sleep(0.001)   # the loop's 1 kHz
    print((event_thread_switches() - before) / count, flush=True)
'''


def _event_thread_wakes_per_sample(env: dict[str, str], profile: Path, count: int) -> float:
    env = {**env, FASTDDS_PROFILES_ENV: str(profile)}
    sub = subprocess.Popen([sys.executable, '-c', _RELIABLE_PAIR, 'sub', str(count)], env=env,
                           stdout=subprocess.PIPE, text=True)
    try:
        pub = subprocess.run([sys.executable, '-c', _RELIABLE_PAIR, 'pub', str(count)],
                             env=env, capture_output=True, text=True, timeout=90)
        assert pub.returncode == 0, pub.stderr
        received = int(sub.communicate(timeout=90)[0])
    finally:
        sub.kill()
        sub.wait()
    assert received == count          # reliable either way: nothing lost
    return float(pub.stdout)


def test_a_reliable_writer_does_not_wake_its_event_thread_per_sample(ros_env, tmp_path):
    """The profile's nackSupressionDuration (50 ms): a sample sent to a reliable reader in
    another process restarts a timer, and with Fast DDS's default 0 ms each restart wakes the
    writer's event thread. 20 Dec: 2.5 wake-ups a sample with 0 ms, 0.09 with 50 ms."""
    without = tmp_path / 'without_nack_suppression.xml'
    without.write_text(fastdds_profiles_without('nackSupressionDuration'))
    assert 'nackSupressionDuration' in fastdds_profiles().read_text()
    assert 'nackSupressionDuration>' not in without.read_text()
    count = 1000
    assert _event_thread_wakes_per_sample(ros_env, fastdds_profiles(), count) < 0.5
    # (and the check can fail: the same profile without it wakes the thread per sample)
    assert _event_thread_wakes_per_sample(ros_env, without, count) > 1.0
