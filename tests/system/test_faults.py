"""Faults at process level -- a node killed, lost or late messages, colliding systems.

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

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from biped_common import topics
from biped_common.conversions import diagnostic_values, fill_joint_state
from biped_common.qos_ros import STATUS_QOS
from biped_model.params import JOINT_NAMES
from ros_helpers import CONFIG, NodeProcess, RosProbe, executable, reliable, ros_args, stamp_ns

PERIOD_NS = 1_000_000
CTRL = 'biped_impedance_controller'
TESTS = Path(__file__).resolve().parents[1]   # tests/: the test-only executables
#: the real controller node, losing or delaying a fraction of its commands (tests only)
LOSSY_CONTROLLER = 'lossy_controller.py'
EXE = {'sim': 'biped_sim_node', 'gait_phase': 'biped_gait_phase_node',
       'controller': 'biped_impedance_controller_node', 'recorder': 'biped-record'}
YAML = {'sim': 'biped_sim.yaml', 'gait_phase': 'biped_gait_phase.yaml',
        'controller': 'biped_impedance_controller.yaml'}
RECORDED = (topics.CLOCK, topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.FOOT_WRENCH['left'],
            topics.FOOT_WRENCH['right'], topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM,
            topics.GAIT_PHASE, topics.HEEL_STRIKE, topics.SIM_STATUS, topics.CONTROLLER_STATUS,
            topics.GAIT_PHASE_STATUS)
#: the scenario biped-walk runs for 'flat' (center_com: the robot starts balanced)
SIM_BASE = {'initial.center_com': True, 'progress_period': 0.0, 'timeout_fallback': 'damped_hold'}


class SysProc(NodeProcess):
    """A :class:`NodeProcess` with its own label (log file names) and a command prefix
    (``ip netns exec <ns>``)."""

    def __init__(self, label: str, exe: str, args: Sequence[str], env: dict[str, str],
                 log_dir: Path, prefix: Sequence[str] = ()) -> None:
        # a script of this folder (the fault-injecting controller) runs in the test's Python
        program = ([sys.executable, str(TESTS / exe)] if exe.endswith('.py')
                   else [executable(exe)])
        self.name = label
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = log_dir / f'{label}.stdout'
        self.stderr_path = log_dir / f'{label}.stderr'
        self._out = open(self.stdout_path, 'w')
        self._err = open(self.stderr_path, 'w')
        self.cmd = [*prefix, *program, *args]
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
                 envs: dict[str, dict[str, str]] | None = None,
                 controller_faults: Sequence[str] = ()) -> None:
        self.env = env
        #: options of tests/lossy_controller.py: the controller then drops / delays commands
        self.controller_faults = list(controller_faults)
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
            own = {'summary_file': str(self.summary_path(label))} if role == 'sim' else {}
            args = ros_args({**self.params.get(role, {}), **own, **(extra or {})},
                            CONFIG / YAML[role])
        exe = EXE[role]
        if role == 'controller' and self.controller_faults:
            exe, args = LOSSY_CONTROLLER, [*self.controller_faults, *args]
        proc = SysProc(label, exe, args, self.envs.get(role, self.env), self.tmp,
                       self.prefix.get(role, ()))
        self.procs[label] = proc
        return proc

    def summary_path(self, label: str = 'sim') -> Path:
        return self.tmp / f'{label}_summary.json'

    def summary(self, label: str = 'sim') -> dict[str, Any] | None:
        """The simulator's end-of-run summary (its ``summary_file``), None before the end."""
        try:
            return json.loads(self.summary_path(label).read_text())
        except (OSError, ValueError):
            return None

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


def messages(msgs: list, name: str) -> list[str]:
    """The messages of every status called ``name``, in order."""
    return [s.message for m in msgs for s in m.status if s.name == name]


def latest_stamp(msgs: list) -> int:
    return stamp_ns(msgs[-1]) if msgs else -1


def spin_until_quiet(probe: RosProbe, arrivals: list, quiet_s: float, timeout: float) -> None:
    """Spin until nothing was appended to ``arrivals`` for ``quiet_s`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        n = len(arrivals)
        probe.spin_for(quiet_s)
        if len(arrivals) == n:
            return
    raise AssertionError(f'still hearing messages after {timeout} s')


def wait_stamp(probe: RosProbe, msgs: list, t_s: float, timeout: float, procs) -> None:
    probe.spin_until(lambda: latest_stamp(msgs) >= int(t_s * 1e9), timeout,
                     f'simulated time {t_s} s', procs)


# ------------------------------------------------------------------ controller killed
def test_controller_killed_mid_walk_fallback_bag_and_takeover(ros_env, tmp_path):
    """SIGKILL the controller in the first swing; restart it; record everything."""
    # (1.5 s: a loaded 2-core machine can starve the loop for a fraction of a second, which
    # must not count as a loss before the kill)
    timeout = 1.5
    params = {'sim': {**SIM_BASE, 'min_subscribers': 2, 'command_timeout': timeout,
                      'timeout_fallback': 'damped_hold', 'on_command_loss': 'continue',
                      'lost_step_period': 0.01},
              # readers of /joint_commands: simulator, recorder and this test's probe
              'controller': {'status_period_steps': 50, 'min_command_readers': 3}}
    with System(ros_env, tmp_path, params) as sysm, RosProbe(ros_env) as p:
        sim_status = p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(100))
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        commands = p.collect(topics.JOINT_COMMANDS, JointState, reliable(1000))
        odom = p.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable(1000))
        c_status = p.collect(topics.CONTROLLER_STATUS, DiagnosticArray, reliable(100))
        sysm.start('recorder')
        sysm.start('gait_phase')
        sysm.start('controller')
        time.sleep(0.5)
        sim = sysm.start('sim')
        procs = [sim, sysm.procs['gait_phase'], sysm.procs['controller']]
        wait_stamp(p, states, 0.6, 25.0, procs)     # first swing: 0.5 .. 0.9 s
        sysm.kill('controller')
        t_kill = time.monotonic()
        lost = lambda: last_values(sim_status, 'biped_sim').get('command_lost') == 'true'  # noqa
        p.spin_until(lost, timeout + 5.0, 'command loss reported', [sim])
        detect_s = time.monotonic() - t_kill
        k_lost = latest_stamp(states)
        p.spin_for(0.6)                                # simulated on, on the fallback
        fallback_k = latest_stamp(states)
        ctrl2 = sysm.start('controller', 'controller_restarted')
        back = lambda: last_values(sim_status, 'biped_sim').get('recoveries') == '1'  # noqa
        p.spin_until(back, 15.0, 'the restarted controller taking over', [sim, ctrl2])
        # the stamp of the state the new controller's first answer ended the loss at: the status
        # saying so carries it (the probe's latest state may lag behind on another topic)
        k_back = min(stamp_ns(m) for m in sim_status
                     if any(st.name == 'biped_sim' and diagnostic_values(st).get('recoveries')
                            == '1' for st in m.status))
        fallback_at_recovery = last_values(sim_status, 'biped_sim')['fallback_steps']
        # (the probe may discover the new controller later than the simulator did)
        p.spin_until(lambda: sum(1 for m in commands if stamp_ns(m) > k_back) >= 150, 20.0,
                     'the probe hearing the new controller', [sim, ctrl2])
        p.spin_for(0.2)
        sim_log = sim.log()
    status = last_values(sim_status, 'biped_sim')
    # noticed within the command timeout (plus the watchdog's 50 ms period and scheduling
    # slack: a CI machine once starved the simulator for 0.5 s), said once, simulated on; the
    # probe hears it later still on a loaded machine
    lost_values = next(v for v in (diagnostic_values(st) for m in sim_status for st in m.status
                                   if st.name == 'biped_sim') if v['command_lost'] == 'true')
    quiet_s = float(lost_values['command_loss_quiet_s'])
    assert timeout <= quiet_s < timeout + 3.0
    assert detect_s < timeout + 5.0
    assert sim_log.count('no /joint_commands stamped') == 1
    assert 'applying damped_hold' in sim_log and 'on_command_loss=continue' in sim_log
    assert sim_log.count('commands are back') == 1
    assert status['timeouts'] == '1' and status['recoveries'] == '1'
    # The simulator held the answer to the state before the one it waited for in vain (its
    # status names that one; the probe's latest state at detection may lag behind it). That
    # state carries the held command as its applied torque: the command in flight when the
    # controller was killed may have reached the simulator only, not the recorder or the probe.
    waited_ns = round(float(lost_values['command_loss_since_s']) * 1e9)
    last_cmd_ns = waited_ns - PERIOD_NS
    assert fallback_k - waited_ns > 30 * PERIOD_NS  # simulated on while the controller was gone
    assert int(status['fallback_steps']) >= (fallback_k - waited_ns) // PERIOD_NS
    assert status['fallback_steps'] == fallback_at_recovery   # none after the take-over
    assert status['command_lost'] == 'false'
    # What the probe heard, completed from the bag: on a loaded 2-core machine a reader in the
    # test process may fall behind and lose samples that the recorder kept (and vice versa)
    from biped_bag.bagio import open_bag, read_messages
    by = {stamp_ns(m): m for m in states}
    cmd = {stamp_ns(m): np.array(m.effort) for m in commands}
    for topic, _, m in read_messages(sysm.bag, [topics.JOINT_STATES, topics.JOINT_COMMANDS]):
        k = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        if topic == topics.JOINT_STATES:
            by.setdefault(k, m)
        else:
            cmd.setdefault(k, np.array(m.effort))
    # damped_hold: applied torque = last command - c_j x joint velocity of the step before,
    # 0 < c_j <= 5 N m s/rad (capped on the light foot): a pure damper on top of the hold,
    # which dissipates; 5 N m s/rad exactly on hips and knees
    held = np.array(by[waited_ns].effort)
    if last_cmd_ns in cmd:
        np.testing.assert_array_equal(held, np.clip(cmd[last_cmd_ns], -300, 300))
    hip_knee = [0, 1, 3, 4]
    missing = []   # stamps neither the probe nor the recorder heard: at most 2 tolerated
    for k in range(last_cmd_ns + 3 * PERIOD_NS, fallback_k, PERIOD_NS):
        if k not in by or k - PERIOD_NS not in by:
            missing.append(k)
            continue
        v_prev = np.array(by[k - PERIOD_NS].velocity)
        damper = held - np.array(by[k].effort)
        assert np.all(damper * v_prev >= -1e-9)                        # opposes the motion
        assert np.all(np.abs(damper) <= 5.0 * np.abs(v_prev) + 1e-9)
        np.testing.assert_allclose(damper[hip_knee], 5.0 * v_prev[hip_knee], atol=1e-9)
    # and the fallback is calm: no torque saturates, the joints slow down
    fb = [by[k] for k in range(last_cmd_ns + 2 * PERIOD_NS, fallback_k, PERIOD_NS) if k in by]
    assert max(np.max(np.abs(m.effort)) for m in fb) < 300.0
    assert np.max(np.abs(fb[-1].velocity)) < np.max(np.abs(fb[0].velocity)) + 0.5
    # take-over: after the recovery every state's applied torque is the new controller's answer
    # to the state before it (lockstep again), and the controller says how it took over
    assert any(m.startswith('joint hold: joined a running simulation')
               for m in messages(c_status, 'biped_impedance_controller'))
    assert last_values(c_status, 'biped_impedance_controller')['holding'] == 'true'
    first_new = min(s for s in cmd if s > k_lost)
    after = sorted(s for s in by if s > max(first_new, k_back))
    assert len(after) > 100
    for k in after:
        if k - PERIOD_NS not in cmd:
            missing.append(k)
            continue
        np.testing.assert_array_equal(by[k].effort, np.clip(cmd[k - PERIOD_NS], -300, 300))
    # nothing stale or non-finite anywhere, and the states are contiguous in time
    stamps = sorted(by)
    grid = set(range(0, stamps[-1] + 1, PERIOD_NS))
    assert set(stamps) <= grid
    missing += sorted(grid - set(stamps))
    assert len(missing) <= 2, f'the probe missed {len(missing)} samples: {missing[:10]}'
    assert all(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.effort))
               for m in states)
    # the bag is valid and shows the loss at its simulated time
    info = open_bag(sysm.bag)
    assert info.topics[topics.JOINT_STATES].count >= len(after)
    lost_at = [(t, diagnostic_values(m.status[0])) for _, t, m in
               read_messages(sysm.bag, [topics.SIM_STATUS])]
    first_lost = next(t for t, v in lost_at if v['command_lost'] == 'true')
    assert abs(first_lost - last_cmd_ns) <= 2 * PERIOD_NS
    assert any(v['recoveries'] == '1' and v['command_lost'] == 'false' for _, v in lost_at)
    # (no balance claim: a swing leg held in the air cannot balance the robot, it tips slowly;
    # docs/faults.md. The base pose stays a number.)
    from biped_common.conversions import odom_planar
    pose, _ = odom_planar(odom[-1])
    assert np.all(np.isfinite(pose))
    print(f'loss detected after {detect_s:.2f} s wall; fallback {fallback_k - k_lost} ns; '
          f'joints at loss {np.round(by[k_lost].position, 3)} at end '
          f'{np.round(by[stamps[-1]].position, 3)} hip z {odom[-1].pose.pose.position.z:.3f} '
          f'pitch {odom[-1].pose.pose.orientation.y:.3f} t_end {stamps[-1]/1e9}')


def test_command_loss_with_on_command_loss_stop_exits_3(ros_env, tmp_path):
    """``on_command_loss: stop``: after the timeout the simulator ends by itself, code 3."""
    # (2 s: the probe answering the first 20 states may itself be starved for a moment)
    params = {'sim': {**SIM_BASE, 'command_timeout': 2.0, 'on_command_loss': 'stop'}}
    with System(ros_env, tmp_path, params) as sysm, RosProbe(ros_env) as p:
        status = p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(100))
        pub = p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())

        def answer(msg: JointState) -> None:    # a controller that dies after 20 steps
            if stamp_ns(msg) < 20 * PERIOD_NS:
                pub.publish(fill_joint_state(JointState(), stamp_ns(msg), JOINT_NAMES,
                                             effort=[0.0] * 6))

        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000), callback=answer)
        sim = sysm.start('sim')
        p.spin_until(lambda: sim.poll() is not None, 20.0, 'the simulator to stop')
        t_end = time.monotonic()
        p.spin_for(0.3)
        assert time.monotonic() - t_end < 5.0
        log = sim.log()
    summary = sysm.summary()
    assert sim.poll() == 3
    assert latest_stamp(states) == 20 * PERIOD_NS     # no step after the loss
    final = last_values(status, 'biped_sim')
    assert status[-1].status[0].message == 'stopped: commands lost'
    assert final['timeouts'] == '1' and final['command_lost'] == 'true'
    assert log.count('no /joint_commands stamped 0.020000 s') == 1
    assert 'stopping (on_command_loss=stop)' in log
    assert summary['steps'] == 20 and summary['exit_code'] == 3, summary
    assert summary['end'] == 'stopped: commands lost' and summary['command_losses'] == 1
    assert json.loads(final['run_summary']) == summary   # the final status carries it
    assert 'Traceback' not in log


# ------------------------------------------------------------------ simulator killed
def test_simulator_killed_nodes_publish_nothing_then_resume(ros_env, tmp_path):
    params = {'controller': {'state_timeout_s': 1.5}, 'gait_phase': {'state_timeout_s': 1.5},
              'sim': SIM_BASE}
    with System(ros_env, tmp_path, params) as sysm, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        arrivals: list[tuple[float, str, int]] = []
        for topic, kind in ((topics.JOINT_COMMANDS, JointState),
                            (topics.GAIT_PHASE, DiagnosticArray)):
            p.collect(topic, kind, reliable(1000),
                      callback=lambda m, t=topic: arrivals.append((time.monotonic(), t,
                                                                   stamp_ns(m))))
        c_status = p.collect(topics.CONTROLLER_STATUS, DiagnosticArray, STATUS_QOS)
        gp = sysm.start('gait_phase')
        ctrl = sysm.start('controller')
        sim = sysm.start('sim')
        wait_stamp(p, states, 0.1, 20.0, [sim, gp, ctrl])
        p.spin_until(lambda: {t for _, t, s in arrivals if s > 0.05e9} ==
                     {topics.JOINT_COMMANDS, topics.GAIT_PHASE}, 10.0, 'the probe hearing both')
        sysm.kill('sim')
        t_kill = time.monotonic()
        # both nodes noticed, and the in-flight messages are through (on a loaded machine the
        # probe's own queue can take a second to drain): from here on nothing at all may come
        lost = lambda: last_values(c_status, CTRL).get('state_lost') == 'true'  # noqa: E731
        p.spin_until(lost, 15.0, 'the controller noticing', [gp, ctrl])
        # (the gait-phase node's own timeout is as long: its rules are tests/unit's)
        spin_until_quiet(p, arrivals, 1.0, 15.0)
        n_quiet = len(arrivals)
        p.spin_for(0.5)
        quiet = arrivals[n_quiet:]
        last_state = latest_stamp(states)               # the dead simulator's last state
        quiet_status = last_values(c_status, CTRL)
        t_restart = time.monotonic()
        sim2 = sysm.start('sim', 'sim_restarted')
        p.spin_until(lambda: any(t > t_restart and s >= 50 * PERIOD_NS
                                 and topic == topics.JOINT_COMMANDS
                                 for t, topic, s in arrivals), 20.0,
                     'commands for the new simulator', [sim2, gp, ctrl])
        p.spin_until(lambda: last_values(c_status, CTRL).get('sim_restarts') == '1'
                     and last_values(c_status, CTRL).get('state_lost') == 'false', 10.0,
                     'the controller reporting the new run', [sim2, ctrl])
    # nothing published once the in-flight messages are through, never a stamp not sent and
    # no stamp twice (a node that re-published or extrapolated its last output would show here)
    assert [(t - t_kill, topic, s) for t, topic, s in quiet] == []
    before_restart = [(topic, s) for t, topic, s in arrivals if t < t_restart]
    walked = [(topic, s) for topic, s in before_restart if s > 0]  # state 0 is re-published
    assert len(set(walked)) == len(walked)
    # Every command answers a phase of its step (the gait-phase node lives on, so the probe hears
    # all of them), and every phase a state the simulator sent. The probe's own latest state may
    # lag the dead simulator's last one: samples still in flight to it die with the simulator.
    last_command = max(s for topic, s in before_restart if topic == topics.JOINT_COMMANDS)
    last_phase = max(s for topic, s in before_restart if topic == topics.GAIT_PHASE)
    assert last_command <= last_phase
    assert last_phase <= last_state + 100 * PERIOD_NS
    # one episode; then the new run, answered from its first state on by both nodes (the
    # gait-phase node answers stamps behind its last one only after starting afresh)
    assert quiet_status['state_timeouts'] == '1' and quiet_status['state_lost'] == 'true'
    after = last_values(c_status, CTRL)
    assert after['sim_restarts'] == '1' and after['state_lost'] == 'false'
    new = sorted(s for t, topic, s in arrivals if t > t_restart and
                 topic == topics.JOINT_COMMANDS)
    assert new[0] == 0 and new[-1] >= 50 * PERIOD_NS
    # (a loaded machine's probe may miss some of them; stamps behind the old run's last state
    # are answered only by a detector that started afresh)
    new_phases = {s for t, topic, s in arrivals if t > t_restart and topic == topics.GAIT_PHASE}
    assert len({s for s in new_phases if 0 < s < min(last_state, 50 * PERIOD_NS)}) >= 10


# ------------------------------------------------------------------ gait-phase node killed
def test_gait_phase_killed_controller_bridges_then_holds(ros_env, tmp_path):
    # (phase timeout 1 s: a gait-phase node starved for a moment must not count as gone; a
    # long stand, so that the kill lands before the first lift even if the probe lags behind)
    params = {'sim': {**SIM_BASE, 'command_timeout': 5.0},
              'controller': {'status_period_steps': 20, 'phase_timeout_s': 1.0,
                             'phase_hold_s': 0.05, 'gait.stand_time_s': 2.0}}
    with System(ros_env, tmp_path, params) as sysm, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        odom = p.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable(1000))
        c_status = p.collect(topics.CONTROLLER_STATUS, DiagnosticArray, reliable(100))
        s_status = p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(100))
        gp = sysm.start('gait_phase')
        sim = sysm.start('sim')
        # the simulator re-publishes state 0 until the first command: once the probe hears it,
        # it will hear every state (a loaded machine can take a second to discover)
        wait_stamp(p, states, 0.0, 20.0, [sim, gp])
        ctrl = sysm.start('controller')
        wait_stamp(p, states, 0.25, 20.0, [sim, gp, ctrl])   # standing, before the first lift
        sysm.kill('gait_phase')
        k_kill = latest_stamp(states)
        wait_stamp(p, states, k_kill / 1e9 + 0.4, 20.0, [sim, ctrl])
        p.spin_until(lambda: int(last_values(c_status, 'biped_impedance_controller')
                                 .get('hold_steps', 0)) > 200, 10.0, '200 steps of hold',
                     [sim, ctrl])
    c = last_values(c_status, CTRL)
    assert c['phase_timeouts'] == '1'                   # one episode
    assert 45 <= int(c['phase_held_steps']) <= 52       # 0.05 s of last-known phases
    assert int(c['hold_steps']) > 200
    assert messages(c_status, CTRL)[-1].startswith('joint hold: no /gait_phase since')
    # the simulator never lost its commands: the controller kept answering every state
    assert last_values(s_status, 'biped_sim')['timeouts'] == '0'
    stamps = sorted({stamp_ns(m) for m in states})
    # the phases stopped while standing: the hold latched (a status then) before the lift
    latched = min(stamp_ns(m) for m in c_status
                  if diagnostic_values(m.status[0]).get('holding') == 'true')
    assert latched < 1.95e9
    missing = sorted(set(range(0, stamps[-1] + 1, PERIOD_NS)) - set(stamps))
    assert set(stamps) <= set(range(0, stamps[-1] + 1, PERIOD_NS)) and len(missing) <= 2
    # and the hold keeps the robot standing
    from biped_common.conversions import odom_planar
    pose, twist = odom_planar(odom[-1])
    assert pose[1] > 0.54 and abs(pose[2]) < 0.2 and np.max(np.abs(twist)) < 0.2, (pose, twist)


# ------------------------------------------------------------------ realtime, lossy
def test_realtime_dropped_commands_held_counted_then_fallback(ros_env, tmp_path):
    """5 % of the commands never arrive; later the controller dies: hold, then fall back."""
    params = {'sim': {**SIM_BASE, 'mode': 'realtime', 'real_time_factor': 0.05,
                      'duration': 0.45, 'realtime_max_hold_steps': 40,
                      'command_timeout': 5.0},
              'controller': {'status_period_steps': 20}}
    with System(ros_env, tmp_path, params, controller_faults=['--drop-fraction', '0.05']) \
            as sysm, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        commands = p.collect(topics.JOINT_COMMANDS, JointState, reliable(1000))
        c_status = p.collect(topics.CONTROLLER_STATUS, DiagnosticArray, reliable(100))
        gp = sysm.start('gait_phase')
        ctrl = sysm.start('controller')
        sim = sysm.start('sim')
        wait_stamp(p, states, 0.3, 25.0, [sim, gp, ctrl])
        p.spin_until(lambda: stamp_ns(c_status[-1]) >= 0.28e9 if c_status else False, 3.0,
                     'controller status')
        dropped = int(last_values(c_status, 'biped_impedance_controller')['dropped_for_test'])
        answered = int(last_values(c_status, 'biped_impedance_controller')['commands'])
        sysm.kill('controller')
        # (not the exit: run_node then waits for every reader's acknowledgement, and the killed
        # controller's readers stay matched until their DDS lease expires; see
        # test_simulator_exits_promptly_after_a_reader_was_killed)
        p.spin_until(lambda: sysm.summary() is not None, 15.0, 'the realtime run to end',
                     [sim])
        p.spin_for(0.3)
        log = sim.log()
    st = sysm.summary()   # the simulator's own counters (no probe can miss them)
    steps, missed = st['steps'], st['missed_deadlines']
    held, fallback = st['held_steps'], st['fallback_steps']
    assert steps == 450
    assert dropped >= 5 and answered > 250
    # every step either used its answer, or held the latest command (missed deadline), or,
    # once that was 40 periods old, fell back
    assert missed == held + fallback
    assert fallback > 50                     # after the kill
    assert held >= dropped                   # every dropped answer was bridged by the hold
    k_last = max(stamp_ns(m) for m in commands)
    # the 40 after the kill, and a minority of other misses: at 20 ms of wall time per step a
    # loaded 2-core machine still makes the wall-clock pacing miss some answers (CI saw 15 %,
    # this machine running two test suites at once 38 %)
    assert held <= dropped + 40 + 0.5 * steps
    by = {stamp_ns(m): np.array(m.effort) for m in states}
    # After the kill the last command is held as the applied torque for the 40-period bound,
    # then the fallback takes over. Found in the states themselves: the probe may not have
    # heard the controller's very last commands (in flight when it was killed).
    ks = sorted(k for k in by if k > k_last)
    runs, start = [], 0
    for i in range(1, len(ks) + 1):
        if i == len(ks) or not np.array_equal(by[ks[i]], by[ks[start]]):
            runs.append((start, i - start))
            start = i
    held_runs = [(i, n) for i, n in runs if n >= 38]
    assert held_runs, 'no hold of the last command after the kill'
    i, n = held_runs[0]
    assert n <= 42                                  # the bound, then the fallback
    assert i + n < len(ks)                          # and the fallback follows
    assert not np.array_equal(by[ks[i + n]], by[ks[i]])
    assert log.count('older than state') == 1
    assert st['mode'] == 'realtime' and st['end'] == 'finished'


def test_realtime_best_effort_with_late_and_lost_commands(ros_env, tmp_path):
    """Best-effort subscriptions, 4 % of the commands lost and 4 % late (beyond a period)."""
    # hold bound 400 periods (2 s): far beyond the 15 ms delays, and beyond the stalls a loaded
    # CI machine gives the controller (once ~100 ms: one fallback step with a 20-period bound)
    params = {'sim': {**SIM_BASE, 'mode': 'realtime', 'real_time_factor': 0.2,
                      'duration': 0.5, 'realtime_max_hold_steps': 400, 'command_timeout': 5.0,
                      'qos_reliability': 'best_effort'},
              'gait_phase': {'qos_reliability': 'best_effort'},
              'controller': {'status_period_steps': 10, 'qos_reliability': 'best_effort'}}
    faults = ['--drop-fraction', '0.04', '--delay-fraction', '0.04', '--delay-s', '0.015']
    with System(ros_env, tmp_path, params, controller_faults=faults) as sysm, \
            RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        # (transient local, like the publisher: on a loaded machine the probe may discover it
        # late, and the latest report is what counts; the simulator's counters come from its
        # own run summary, which no probe can miss)
        c_status = p.collect(topics.CONTROLLER_STATUS, DiagnosticArray, STATUS_QOS)
        gp = sysm.start('gait_phase')
        ctrl = sysm.start('controller')
        sim = sysm.start('sim')
        p.spin_until(lambda: sysm.summary() is not None, 40.0, 'the realtime run to end',
                     [sim, gp, ctrl])
        p.spin_until(lambda: bool(last_values(c_status, 'biped_impedance_controller')), 10.0,
                     'a controller status')
        p.spin_for(0.5)
    st = sysm.summary()
    c = last_values(c_status, 'biped_impedance_controller')
    steps, missed = st['steps'], st['missed_deadlines']
    held, fallback = st['held_steps'], st['fallback_steps']
    dropped, delayed = int(c['dropped_for_test']), int(c['delayed_for_test'])
    assert steps == 500
    assert dropped >= 5 and delayed >= 5
    # each lost or late answer is a missed deadline, bridged by holding the latest command
    assert missed == held + fallback and missed >= dropped + delayed - 2
    # a late command arrives after a newer one: counted stale, never applied
    assert st['stale_commands'] >= delayed - 2
    # 15 ms late at 5 ms a period: far inside the 400-period bound, so no fallback
    assert fallback == 0
    assert all(np.all(np.isfinite(m.effort)) for m in states)


# ------------------------------------------------------------------ two systems, one machine
def test_two_systems_isolated_and_collisions_warned(ros_env, tmp_path):
    from biped_common.dds import allocate_domain_id, isolated_env
    other_env = isolated_env(allocate_domain_id())
    quiet = {**SIM_BASE, 'initial.center_com': False, 'status_period': 0.2}
    with System(ros_env, tmp_path / 'shared', {'sim': quiet}) as shared, \
            System(other_env, tmp_path / 'own', {'sim': quiet}) as own, \
            RosProbe(ros_env) as p, RosProbe(other_env, 'probe_own') as q:
        a = shared.start('sim', 'sim_a', {'initial.hip_height': 0.58})
        b = shared.start('sim', 'sim_b', {'initial.hip_height': 0.57})
        c = own.start('sim', 'sim_c', {'initial.hip_height': 0.56})
        p_odom = p.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable())
        q_odom = q.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable())
        status = p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(100))
        # a second "controller" on the shared domain (the probe itself publishes commands)
        p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        p.spin_until(lambda: all(x.log().count('publishers on /joint_commands') == 1
                                 and x.log().count('publishers on /joint_states') == 1
                                 for x in (a, b)), 15.0, 'collision warnings', [a, b])
        # several checks later (2.5 s at least): still once; and both probes heard their
        # simulators' odometry (re-published every 0.5 s until a command comes)
        start = time.monotonic()
        while time.monotonic() - start < 2.5 or not (
                q_odom and len({round(m.pose.pose.position.z, 6) for m in p_odom}) == 2):
            assert time.monotonic() - start < 20.0, 'no odometry heard by the probes'
            p.spin_for(0.1)
            q.spin_for(0.05)
        logs = {x.name: x.log() for x in (a, b, c)}
    for name in ('sim_a', 'sim_b'):
        assert logs[name].count('another simulator runs on ROS_DOMAIN_ID') == 1
        assert logs[name].count('two controllers command this simulator') == 1
    assert 'publishers on' not in logs['sim_c']
    collided = [diagnostic_values(m.status[0]) for m in status]
    assert any(v['topic_collisions'] == '2' and v['state_publishers'] == '2' for v in collided)
    # no cross-talk: the probe of the other domain hears its own simulator only
    assert {round(m.pose.pose.position.z, 6) for m in q_odom} == {0.56}
    assert {round(m.pose.pose.position.z, 6) for m in p_odom} == {0.58, 0.57}


def test_simulator_exits_promptly_after_a_reader_was_killed(ros_env, tmp_path):
    """A finished simulator must not hang on the acknowledgements of a dead subscriber."""
    params = {'sim': {**SIM_BASE, 'mode': 'realtime', 'realtime_wait_for_command': False,
                      'duration': 1.5}}
    with System(ros_env, tmp_path, params) as sysm:
        sysm.start('gait_phase')
        sim = sysm.start('sim')
        end = time.monotonic() + 20.0
        while 'gait phase' not in sysm.procs['gait_phase'].log() and time.monotonic() < end:
            time.sleep(0.1)
        time.sleep(0.5)                      # matched: the gait-phase node reads the contacts
        sysm.kill('gait_phase')
        while sysm.summary() is None and time.monotonic() < end:
            time.sleep(0.1)
        t_done = time.monotonic()
        # (the acknowledgement wait is bounded at 3 s; a DDS lease runs 20 s)
        while sim.poll() is None and time.monotonic() < t_done + 10.0:
            time.sleep(0.1)
        assert sysm.summary() is not None
        assert sim.poll() == 0, 'still running 10 s after the end of the run'
