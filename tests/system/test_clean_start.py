"""A normal walk starts cleanly: the controller and the gait-phase node log nothing at warning
level, the controller counts no late input (the simulator's start-up re-publication of
state 0 is a repeat, not a fault) and the gait-phase node reports OK. Read from ``/rosout``
records, ``/controller/status`` and ``/gait_phase/status`` data, never from log text."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from biped_common import topics
from biped_common.conversions import diagnostic_values
from biped_common.qos_ros import STATUS_QOS
from ros_helpers import RosProbe, stamp_ns
from walk_helpers import started_walk

#: what rcl publishes /rosout with: a late reader still gets the records of the last 10 s
ROSOUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
NODES = ('biped_impedance_controller', 'biped_gait_phase')


def test_walk_logs_no_warning():
    argv = ['--duration', '30', '--no-record', '--placement', 'none', '--quiet']
    with started_walk(argv) as w:
        with RosProbe(w.env) as probe:
            records = probe.collect('/rosout', Log, ROSOUT_QOS)
            status = probe.collect(topics.CONTROLLER_STATUS, DiagnosticArray, STATUS_QOS)
            phase_status = probe.collect(topics.GAIT_PHASE_STATUS, DiagnosticArray, STATUS_QOS)
            # (records older than 10 s expire: on a loaded machine the start-up ones may be
            # gone; the gait-phase node's heel strikes, logged at info level, show that /rosout
            # is heard)
            probe.spin_until(lambda: bool(status) and stamp_ns(status[-1]) >= 2_000_000_000
                             and bool(phase_status)
                             and stamp_ns(phase_status[-1]) >= 2_000_000_000
                             and any(r.name == 'biped_gait_phase' for r in records), 90.0,
                             'controller and gait-phase statuses after 2 s and a record of the '
                             'gait-phase node')
            probe.spin_for(0.3)
    values = diagnostic_values(status[-1].status[0])
    assert values['late_inputs'] == '0' and values['sim_restarts'] == '0', values
    assert int(values['commands']) >= 2000
    phase = phase_status[-1].status[0]
    assert (phase.name, phase.level, phase.message) == ('biped_gait_phase', bytes((0,)), 'ok')
    phase_values = diagnostic_values(phase)
    assert phase_values['restarts'] == '0' and int(phase_values['samples']) >= 2000
    assert int(phase_values['heel_strikes']) >= 1
    warned = [(r.name, r.msg) for r in records if r.name in NODES and r.level >= Log.WARN]
    assert warned == []
