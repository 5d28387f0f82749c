"""Separate hosts: the simulator (+ recorder) in one network namespace, the controller
and the gait-phase node in another, joined only by a veth pair; DDS discovers across it.

Each namespace has its own network stack (own loopback), so the nodes can talk only through the
veth link, like two machines on one subnet: discovery by multicast (ROS_AUTOMATIC_DISCOVERY_RANGE
SUBNET and a multicast route on the link) and data over UDPv4 (FASTDDS_BUILTIN_TRANSPORTS=UDPv4:
no shared memory, which would bypass the network). The lockstep protocol makes the run
deterministic, so the recorded bag must equal the single-host run message for message. Where
network namespaces cannot be created (not root, no iproute2, no CAP_NET_ADMIN) the test is
skipped with that reason. docs/faults.md explains the same set-up on two real machines.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from biped_common import topics
from ros_helpers import PATIENT
from test_faults import SIM_BASE, System

DURATION_S = 0.7          # stand 0.5 s, then the first lift-off: a short walk


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10)


@pytest.fixture
def namespaces():
    """Two namespaces joined by a veth pair; yields their names and addresses; always removed."""
    if shutil.which('ip') is None:
        pytest.skip('iproute2 (ip) is not installed')
    tag = f'{os.getpid() % 100000}'
    ns = (f'biped7s{tag}', f'biped7c{tag}')
    dev = (f'b7s{tag}', f'b7c{tag}')
    net = f'10.{200 + os.getpid() % 50}.{(os.getpid() // 50) % 250}'
    made = _ip('netns', 'add', ns[0])
    if made.returncode != 0:
        pytest.skip(f'network namespaces not permitted here: {made.stderr.strip()}')
    try:
        steps = [('netns', 'add', ns[1]),
                 ('link', 'add', dev[0], 'type', 'veth', 'peer', 'name', dev[1]),
                 ('link', 'set', dev[0], 'netns', ns[0]), ('link', 'set', dev[1], 'netns', ns[1])]
        for i in (0, 1):
            steps += [('-n', ns[i], 'addr', 'add', f'{net}.{i + 1}/24', 'dev', dev[i]),
                      ('-n', ns[i], 'link', 'set', 'lo', 'up'),
                      ('-n', ns[i], 'link', 'set', dev[i], 'up'),
                      # DDS discovery multicasts to 239.255.0.1: route it onto the link
                      ('-n', ns[i], 'route', 'add', '224.0.0.0/4', 'dev', dev[i])]
        for step in steps:
            res = _ip(*step)
            if res.returncode != 0:
                pytest.skip(f"cannot set up the namespaces ({' '.join(step)}): "
                            f'{res.stderr.strip()}')
        yield ns, (f'{net}.1', f'{net}.2')
    finally:
        for name in ns:
            _ip('netns', 'del', name)   # removes the veth pair with it


def _run(env: dict[str, str], tmp: Path, prefix: dict | None = None) -> Path:
    params = {'sim': {**SIM_BASE, 'min_subscribers': 2, 'duration': DURATION_S,
                      **PATIENT['sim']},
              # the recorder must be matched before the first command / phase (discovery
              # across the veth pair is slower than on loopback)
              'controller': {'min_command_readers': 2, **PATIENT['controller']},
              'gait_phase': {'min_phase_readers': 2, **PATIENT['gait_phase']}}
    with System(env, tmp, params, prefix=prefix) as sysm:
        sysm.start('recorder')
        sysm.start('gait_phase')
        sysm.start('controller')
        time.sleep(0.5)
        sim = sysm.start('sim')
        rc = sim.wait(60.0)
        assert rc == 0, sim.log()[-3000:]
        for label in ('gait_phase', 'controller'):
            assert sysm.procs[label].poll() is None, sysm.procs[label].log()[-2000:]
        log = sim.log()
    assert 'no /joint_commands' not in log
    return sysm.bag


def _by_stamp(bag: Path, topic: str) -> dict[int, tuple]:
    from biped_bag.bagio import read_messages
    out = {}
    for _, t, m in read_messages(bag, [topic]):
        out[t] = tuple(np.concatenate([m.position, m.velocity, m.effort]).tolist())
    return out


def test_separate_network_namespaces_walk_like_one_host(ros_env, tmp_path, namespaces):
    (ns_sim, ns_ctrl), (ip_sim, ip_ctrl) = namespaces
    net_env = dict(ros_env)
    net_env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    prefix = {'sim': ['ip', 'netns', 'exec', ns_sim], 'recorder': ['ip', 'netns', 'exec', ns_sim],
              'controller': ['ip', 'netns', 'exec', ns_ctrl],
              'gait_phase': ['ip', 'netns', 'exec', ns_ctrl]}
    split = _run(net_env, tmp_path / 'split', prefix)
    single = _run(ros_env, tmp_path / 'single')
    n_steps = int(round(DURATION_S * 1000))
    for topic in (topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.FOOT_CONTACTS):
        a, b = _by_stamp(split, topic), _by_stamp(single, topic)
        assert len(a) >= n_steps and sorted(a) == sorted(b), topic
        assert a == b, f'{topic} differs between the split and the single-host run'
    # it walked: the left foot left the ground (its pad load went to zero) after 0.5 s
    contacts = _by_stamp(split, topics.FOOT_CONTACTS)
    left_load = {t: v[8] + v[9] for t, v in contacts.items()}   # effort of l_heel, l_toe
    assert min(load for t, load in left_load.items() if t > 0.55e9) < 1.0
