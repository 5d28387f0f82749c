"""Issue 7: faults at process level -- a node killed, lost or late messages, colliding systems.

Every test starts the real executables (as biped-walk does: one process per node, a private DDS
domain from the ``ros_env`` fixture) and watches them with an in-test probe node. The facts
checked are behavioural: the simulator notices a lost controller within its command timeout,
says so once, applies the documented fallback torque, keeps stepping (or stops with exit code
3) and hands control back to a restarted controller; the controller and the gait-phase node
publish nothing while the simulator is gone and start afresh when it returns; the controller
bridges a missing gait phase and then holds the joints; realtime mode counts missed deadlines;
a second simulator or controller on one domain is warned about once. See docs/faults.md.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from biped_common import topics
from biped_common.conversions import diagnostic_values, fill_joint_state
from biped_model.params import JOINT_NAMES
from ros_helpers import CONFIG, NodeProcess, RosProbe, executable, reliable, ros_args, stamp_ns

PERIOD_NS = 1_000_000
EXE = {'sim': 'biped_sim_node', 'gait_phase': 'biped_gait_phase_node',
       'controller': 'biped_impedance_controller_node', 'recorder': 'biped-record'}
YAML = {'sim': 'biped_sim.yaml', 'gait_phase': 'biped_gait_phase.yaml',
        'controller': 'biped_impedance_controller.yaml'}
RECORDED = (topics.CLOCK, topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.FOOT_WRENCH['left'],
            topics.FOOT_WRENCH['right'], topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM,
            topics.GAIT_PHASE, topics.HEEL_STRIKE, topics.SIM_STATUS, topics.CONTROLLER_STATUS)
#: the scenario biped-walk runs for 'flat' (center_com: the robot starts balanced)
SIM_BASE = {'initial.center_com': True, 'progress_period': 0.0}


class SysProc(NodeProcess):
    """A :class:`NodeProcess` with its own label (log file names) and a command prefix
    (``ip netns exec <ns>``)."""

    def __init__(self, label: str, exe: str, args: Sequence[str], env: dict[str, str],
                 log_dir: Path, prefix: Sequence[str] = ()) -> None:
        self.name = label
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = log_dir / f'{label}.stdout'
        self.stderr_path = log_dir / f'{label}.stderr'
        self._out = open(self.stdout_path, 'w')
        self._err = open(self.stderr_path, 'w')
        self.cmd = [*prefix, executable(exe), *args]
        self.proc = subprocess.Popen(self.cmd, env=env, stdout=self._out, stderr=self._err,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.returncode = None

    def log(self) -> str:
        return self.stderr() + self.stdout()


class System:
    """The nodes of one run as processes; ``close()`` always ends every one of them."""

    def __init__(self, env: dict[str, str], tmp: Path,
                 params: dict[str, dict[str, Any]] | None = None,
                 prefix: dict[str, Sequence[str]] | None = None,
                 envs: dict[str, dict[str, str]] | None = None) -> None:
        self.env = env
        self.tmp = tmp
        self.params = params or {}
        self.prefix = prefix or {}
        self.envs = envs or {}
        self.procs: dict[str, SysProc] = {}
        self.bag: Path | None = None

    def start(self, role: str, label: str | None = None,
              extra: dict[str, Any] | None = None) -> SysProc:
        label = label or role
        if role == 'recorder':
            self.bag = self.tmp / 'bag'
            args = ['--output', str(self.bag), '--topics', *RECORDED]
        else:
            args = ros_args({**self.params.get(role, {}), **(extra or {})},
                            CONFIG / YAML[role])
        proc = SysProc(label, EXE[role], args, self.envs.get(role, self.env), self.tmp,
                       self.prefix.get(role, ()))
        self.procs[label] = proc
        return proc

    def kill(self, label: str) -> None:
        """SIGKILL, as a crash would."""
        self.procs[label].proc.send_signal(signal.SIGKILL)
        self.procs[label].proc.wait(5.0)

    def close(self) -> None:
        order = sorted(self.procs, key=lambda k: (k.startswith('recorder'), not
                                                  k.startswith('sim'), k))
        for label in order:
            proc = self.procs[label]
            if label.startswith('recorder'):
                time.sleep(0.3)  # let the last messages reach it
                proc.stop(signal.SIGTERM, grace=15.0)
            else:
                proc.stop()

    def __enter__(self) -> 'System':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def last_values(msgs: list, name: str) -> dict[str, str]:
    """Values of the latest status called ``name`` in a list of DiagnosticArrays."""
    for m in reversed(msgs):
        for s in m.status:
            if s.name == name:
                return diagnostic_values(s)
    return {}


def latest_stamp(msgs: list) -> int:
    return stamp_ns(msgs[-1]) if msgs else -1


def wait_stamp(probe: RosProbe, msgs: list, t_s: float, timeout: float, procs) -> None:
    probe.spin_until(lambda: latest_stamp(msgs) >= int(t_s * 1e9), timeout,
                     f'simulated time {t_s} s', procs)


# ------------------------------------------------------------------ controller killed
def test_controller_killed_mid_walk_fallback_bag_and_takeover(ros_env, tmp_path):
    """SIGKILL the controller in the first swing; restart it; record everything."""
    timeout = 0.5
    params = {'sim': {**SIM_BASE, 'min_subscribers': 2, 'command_timeout': timeout,
                      'timeout_fallback': 'damped_hold', 'on_command_loss': 'continue',
                      'lost_step_period': 0.01},
              'controller': {'status_period_steps': 50}}
    with System(ros_env, tmp_path, params) as sysm, RosProbe(ros_env) as p:
        sim_status = p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(100))
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        commands = p.collect(topics.JOINT_COMMANDS, JointState, reliable(1000))
        odom = p.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable(1000))
        sysm.start('recorder')
        sysm.start('gait_phase')
        sysm.start('controller')
        time.sleep(0.5)
        sim = sysm.start('sim')
        procs = [sim, sysm.procs['gait_phase'], sysm.procs['controller']]
        wait_stamp(p, states, 0.65, 25.0, procs)    # first swing: 0.5 .. 0.9 s
        sysm.kill('controller')
        t_kill = time.monotonic()
        lost = lambda: last_values(sim_status, 'biped_sim').get('command_lost') == 'true'  # noqa
        p.spin_until(lost, timeout + 3.0, 'command loss reported', [sim])
        detect_s = time.monotonic() - t_kill
        k_lost = latest_stamp(states)
        p.spin_for(1.0)                                # simulated on, on the fallback
        fallback_k = latest_stamp(states)
        ctrl2 = sysm.start('controller', 'controller_restarted')
        back = lambda: last_values(sim_status, 'biped_sim').get('recoveries') == '1'  # noqa
        p.spin_until(back, 15.0, 'the restarted controller taking over', [sim, ctrl2])
        k_back = latest_stamp(states)
        fallback_at_recovery = last_values(sim_status, 'biped_sim')['fallback_steps']
        wait_stamp(p, states, k_back / 1e9 + 0.2, 15.0, [sim, ctrl2])
        p.spin_for(0.2)
        sim_log = sim.log()
        ctrl2_log = ctrl2.log()
    status = last_values(sim_status, 'biped_sim')
    # noticed within the command timeout (plus scheduling slack), said once, simulated on
    assert detect_s < timeout + 1.5
    assert sim_log.count('no /joint_commands stamped') == 1
    assert 'applying damped_hold' in sim_log and 'on_command_loss=continue' in sim_log
    assert sim_log.count('commands are back') == 1
    assert status['timeouts'] == '1' and status['recoveries'] == '1'
    assert fallback_k - k_lost > 30 * PERIOD_NS       # kept simulating while the controller was gone
    assert int(status['fallback_steps']) >= (fallback_k - k_lost) // PERIOD_NS
    assert status['fallback_steps'] == fallback_at_recovery   # none after the take-over
    assert status['command_lost'] == 'false'
    by = {stamp_ns(m): m for m in states}
    cmd = {stamp_ns(m): np.array(m.effort) for m in commands}
    # damped_hold: applied torque = last command - 5 N m s/rad x joint velocity (step before)
    last_cmd_ns = max(s for s in cmd if s < k_lost)
    for k in range(last_cmd_ns + 3 * PERIOD_NS, fallback_k, 7 * PERIOD_NS):
        expected = np.clip(cmd[last_cmd_ns] - 5.0 * np.array(by[k - PERIOD_NS].velocity),
                           -300.0, 300.0)
        np.testing.assert_allclose(by[k].effort, expected, rtol=1e-9, atol=1e-9)
    # take-over: after the recovery every state's applied torque is the new controller's answer
    # to the state before it (lockstep again), and the controller says how it took over
    assert 'joined a running simulation' in ctrl2_log
    # (the probe may discover the new controller later than the simulator did)
    first_new = min(s for s in cmd if s > k_lost)
    after = sorted(s for s in by if s > max(first_new, k_back))
    assert len(after) > 100
    for k in after:
        np.testing.assert_array_equal(by[k].effort, np.clip(cmd[k - PERIOD_NS], -300, 300))
    # nothing stale or non-finite anywhere, and the states are contiguous in time
    stamps = sorted(by)
    assert stamps == list(range(0, stamps[-1] + 1, PERIOD_NS))
    assert all(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.effort))
               for m in states)
    # the bag is valid and shows the loss at its simulated time
    from biped_bringup.bagio import open_bag, read_messages
    info = open_bag(sysm.bag)
    assert info.topics[topics.JOINT_STATES].count >= len(after)
    lost_at = [(t, diagnostic_values(m.status[0])) for _, t, m in
               read_messages(sysm.bag, [topics.SIM_STATUS])]
    first_lost = next(t for t, v in lost_at if v['command_lost'] == 'true')
    assert abs(first_lost - last_cmd_ns) <= 2 * PERIOD_NS
    assert any(v['recoveries'] == '1' and v['command_lost'] == 'false' for _, v in lost_at)
    print(f'loss detected after {detect_s:.2f} s wall; fallback {fallback_k - k_lost} ns; '
          f'joints at loss {np.round(by[k_lost].position, 3)} at end '
          f'{np.round(by[stamps[-1]].position, 3)} hip z {odom[-1].pose.pose.position.z:.3f} '
          f'pitch {odom[-1].pose.pose.orientation.y:.3f} t_end {stamps[-1]/1e9}')
