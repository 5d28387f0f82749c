"""The real biped_gait_phase_node: replayed force data, and against the real simulator."""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import (diagnostic_values, fill_joint_state, gait_phase_from_msg,
                                      heel_strikes_from_msg)
from biped_gait_phase.detector import detect_trace
from biped_common.qos_ros import STATUS_QOS
from biped_model.params import JOINT_NAMES
from ros_helpers import CONFIG, NodeProcess, RosProbe, reliable, ros_args, stamp_ns

MS = 1_000_000


def contacts_msg(ns: int, left: float, right: float) -> JointState:
    # heel/toe split unevenly: the node must sum them
    return fill_joint_state(JointState(), ns, topics.CONTACT_POINT_NAMES,
                            position=[0.002] * 4, velocity=[0.0] * 4,
                            effort=[0.3 * left, 0.7 * left, 0.6 * right, 0.4 * right])


def test_replayed_force_trace(ros_env, tmp_path):
    n = 300
    t_ms = np.arange(n)
    left = np.where((t_ms >= 50) & (t_ms < 150), 0.0, 80.0)   # lift at 50 ms, strike at 150
    right = np.where(t_ms >= 250, 0.0, 80.0)                  # lift at 250 ms
    left[200] = math.nan                                       # one broken sample
    # a status report soon after the last sample, long before the silence that follows it
    # counts (a loaded machine pauses for seconds)
    args = ros_args({'status_period_s': 0.2, 'state_timeout_s': 30.0},
                    CONFIG / 'biped_gait_phase.yaml')
    with NodeProcess('biped_gait_phase_node', args, ros_env, tmp_path) as node, \
            RosProbe(ros_env) as p:
        phases = p.collect(topics.GAIT_PHASE, DiagnosticArray, reliable())
        strikes = p.collect(topics.HEEL_STRIKE, DiagnosticArray, reliable())
        status = p.collect(topics.GAIT_PHASE_STATUS, DiagnosticArray, STATUS_QOS)
        pub = p.node.create_publisher(JointState, topics.FOOT_CONTACTS, reliable())
        p.spin_until(lambda: p.node.count_subscribers(topics.FOOT_CONTACTS) > 0 and
                     p.node.count_publishers(topics.GAIT_PHASE) > 0 and
                     p.node.count_publishers(topics.HEEL_STRIKE) > 0, 10.0, 'gait node', [node])
        # the gait node's discovery of our publisher: matched (a reliable writer keeps no
        # sample for a reader it matches later)
        p.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, 'publisher matched',
                     [node])
        contacts_raw = fastcdr.encode_joint_state(0, topics.CONTACT_POINT_NAMES, [0.0] * 4,
                                                  [0.0] * 4, [80.0] * 4)
        for k in range(n):
            pub.publish(contacts_msg(k * MS, left[k], right[k]))
            p.spin_until(lambda: phases and stamp_ns(phases[-1]) == k * MS, 5.0,
                         f'/gait_phase for sample {k}', [node])
            if k == 130:  # bytes that are no JointState: ignored, nothing answered
                pub.publish(b'\x00\x01\x00\x00' + bytes(20))
                pub.publish(contacts_raw[:-4])   # DDS pads to 4 bytes: cut a word
                for sec, nanosec in ((-5, 0), (0, 4_000_000_000)):   # no simulation time
                    bad = contacts_msg(k * MS, 80.0, 80.0)
                    bad.header.stamp.sec, bad.header.stamp.nanosec = sec, nanosec
                    pub.publish(bad)
            if k == 120:
                pub.publish(contacts_msg(k * MS, 80.0, 80.0))       # repeated stamp
                p.spin_until(lambda: len(phases) == k + 2, 5.0, 'answer to repeat', [node])
                pub.publish(contacts_msg((k - 5) * MS, 80.0, 80.0))  # older stamp: dropped
        p.spin_until(lambda: len(strikes) >= 1, 2.0, 'heel strike')
        # the periodic report (every status_period_s) counts every sample
        p.spin_until(lambda: status and diagnostic_values(status[-1].status[0])['samples']
                     == str(n), 5.0, 'a /gait_phase/status counting every sample', [node])
        stderr = node.stderr()

    # one /gait_phase per accepted sample plus one for the repeated stamp; none for the older
    assert len(phases) == n + 1
    got = {stamp_ns(m): gait_phase_from_msg(m) for m in phases}
    assert sorted(got) == [k * MS for k in range(n)]
    # identical to the offline detector on the same data (one code path)
    offline = detect_trace(t_ms * 1e-3, left, right)
    for k in range(n):
        for leg in ('left', 'right'):
            assert got[k * MS][leg]['phase'] == offline[k].legs[leg].phase.value
            assert got[k * MS][leg]['contact'] == offline[k].legs[leg].contact
    assert got[10 * MS]['left']['phase'] == 'single_support'
    assert got[100 * MS]['left']['phase'] == 'swing'
    assert got[200 * MS]['left']['phase'] == 'weight_acceptance'
    assert got[299 * MS]['left']['phase'] == 'single_support'
    assert got[299 * MS]['right']['phase'] == 'swing'
    assert got[10 * MS]['left']['load_n'] == 80.0          # heel + toe
    assert abs(got[299 * MS]['right']['time_in_phase_s'] - 0.049) < 1e-9
    events = [e for m in strikes for e in heel_strikes_from_msg(m)]
    assert events == [('left', 0.15, 80.0)]
    assert stamp_ns(strikes[0]) == 152 * MS                # confirmed after the 2 ms hold
    assert 'ignored (out of order 1, repeated 1' in stderr
    assert 'non-finite foot load ignored' in stderr
    assert '/foot_contacts sample ignored: undecodable sensor_msgs/msg/JointState' in stderr
    # the same faults, as data: the two undecodable messages and the two without a simulation
    # time are ignored samples, one out of order, one repeat, one non-finite load: WARN
    report = status[-1].status[0]
    assert (report.name, report.level, report.message) == ('biped_gait_phase', bytes((1,)), 'ok')
    assert stamp_ns(status[-1]) == (n - 1) * MS
    values = diagnostic_values(report)
    assert {k: values[k] for k in ('ignored_samples', 'out_of_order', 'repeated', 'nan_loads',
                                   'restarts', 'state_lost', 'heel_strikes')} == {
        'ignored_samples': '4', 'out_of_order': '1', 'repeated': '1', 'nan_loads': '1',
        'restarts': '0', 'state_lost': 'false', 'heel_strikes': '1'}


def test_against_the_simulator_stand_then_lift_a_leg(ros_env, tmp_path):
    sim_args = ros_args({'command_timeout': 5.0}, CONFIG / 'biped_sim.yaml')
    gp_args = ros_args(params_file=CONFIG / 'biped_gait_phase.yaml')
    kp = np.array([300.0, 300.0, 30.0] * 2)
    kd = np.array([3.0, 3.0, 0.3] * 2)
    lift_at, steps = 150, 320
    with NodeProcess('biped_sim_node', sim_args, ros_env, tmp_path) as sim, \
            NodeProcess('biped_gait_phase_node', gp_args, ros_env, tmp_path) as gp, \
            RosProbe(ros_env) as p:
        phases = p.collect(topics.GAIT_PHASE, DiagnosticArray, reliable(1000))
        pub = p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        q_ref: list = []
        answered: dict[int, np.ndarray] = {}
        go: list = []   # answer only once the gait node is connected (sim holds state 0)

        def on_state(msg: JointState) -> None:
            # a PD hold of the initial joint angles; from lift_at the left hip and knee flex
            ns = stamp_ns(msg)
            k = ns // MS
            if k > steps or not go:
                return
            if ns not in answered:
                q, v = np.array(msg.position), np.array(msg.velocity)
                if not q_ref:
                    q_ref.append(q.copy())
                ref = q_ref[0].copy()
                if k >= lift_at:
                    ref[0] -= 0.3
                    ref[1] += 0.6
                answered[ns] = kp * (ref - q) - kd * v
            pub.publish(fill_joint_state(JointState(), ns, JOINT_NAMES, effort=answered[ns]))

        p.collect(topics.JOINT_STATES, JointState, reliable(), callback=on_state)
        p.spin_until(lambda: p.node.count_subscribers(topics.FOOT_CONTACTS) >= 1 and
                     p.node.count_publishers(topics.FOOT_CONTACTS) >= 1 and
                     p.node.count_publishers(topics.GAIT_PHASE) >= 1, 10.0,
                     'sim and gait node up', [sim, gp])
        # the gait node's own discovery of the simulator: it answers the re-published state 0
        p.spin_until(lambda: any(stamp_ns(m) == 0 for m in phases), 10.0,
                     'the gait phase of state 0', [sim, gp])
        go.append(True)
        p.spin_until(lambda: any(stamp_ns(m) >= steps * MS for m in phases), 20.0,
                     'gait phases up to the end', [sim, gp])

    got = {stamp_ns(m): gait_phase_from_msg(m) for m in phases}
    ks = sorted(k // MS for k in got if k <= steps * MS)   # (state steps + 1 may be heard too)
    # every simulator step has its /gait_phase, from state 0 on
    assert ks == list(range(steps + 1))
    standing = [got[k * MS] for k in range(lift_at)]
    assert all(g['left']['phase'] == g['right']['phase'] == 'single_support' for g in standing)
    assert all(g['left']['contact'] and g['right']['contact'] for g in standing)
    assert min(g['left']['load_n'] for g in standing) > 20.0
    end = got[steps * MS]
    assert end['left']['phase'] == 'swing' and not end['left']['contact']
    assert end['left']['load_n'] < 3.0
    assert end['right']['phase'] == 'single_support'
    lift_k = min(k for k in range(lift_at, steps + 1) if got[k * MS]['left']['phase'] == 'swing')
    assert lift_k - lift_at < 40          # the foot leaves within 40 ms of the command
