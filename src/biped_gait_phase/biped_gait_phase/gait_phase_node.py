"""Gait-phase node: /foot_contacts -> /gait_phase (every sample) and /heel_strike (events).

A thin shell around :class:`biped_gait_phase.supervisor.GaitPhaseCore` (the detector
:class:`~biped_gait_phase.detector.GaitPhaseDetector` and its fault supervision: restarts, the
silence watchdog; docs/faults.md). ``/gait_phase`` carries the stamp of the force sample it was
computed from, so in lockstep the controller pairs it with the simulator step;
``/gait_phase/status`` is the core's health report, from the wall-clock watchdog. Parameters:
:mod:`biped_gait_phase.gait_phase_params`.

Messages (``fast_cdr``, default true): ``/foot_contacts`` is taken raw and decoded by
:mod:`biped_common.fastcdr`, and ``/gait_phase`` is published as CDR bytes written there,
instead of rclpy message objects (docs/performance.md); the messages are the same.
``fast_cdr: false`` uses rclpy messages.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import MessageError, set_stamp
from biped_common.intra_ros import create_loop_publisher, create_loop_subscription, send
from biped_common.main_ros import run_node, wait_for_readers
from biped_common.node_ros import StatusPublisher, drain_events, raw_input, wall_timer
from biped_common.params_ros import declare_parameters, default_use_sim_time
from biped_common.qos_ros import EVENT_QOS, LOCKSTEP_QOS, loop_subscription_qos
from biped_common.stamp_clock_ros import StampClock
from biped_gait_phase.detector import LEGS, DetectorOutput
from biped_gait_phase.gait_phase_params import ALL_SPECS, NODE_NAME, build_params
from biped_gait_phase.supervisor import GaitPhaseCore

_VALUE_KEYS = ('contact', 'load_n', 'time_in_phase_s', 'liftoffs', 'liftoffs_total')


class GaitPhaseNode(Node):
    """ROS shell of the detector (parameters: see ``config/biped_gait_phase.yaml``)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        default_use_sim_time(self, True)
        self.sim_clock = StampClock(self)  # sim time from the sample stamps, no /clock
        values = declare_parameters(self, ALL_SPECS)
        self.params, supervision = build_params(values)
        self.core = GaitPhaseCore(self.params, supervision)
        self._min_phase_readers = values['min_phase_readers']
        self.fast_cdr: bool = values['fast_cdr']
        self._phase_published = False
        self._pub_phase = create_loop_publisher(self, DiagnosticArray, topics.GAIT_PHASE,
                                                LOCKSTEP_QOS)
        self._pub_strike = self.create_publisher(DiagnosticArray, topics.HEEL_STRIKE, EVENT_QOS)
        self._status = StatusPublisher(self, topics.GAIT_PHASE_STATUS, NODE_NAME)
        # One message reused for every sample: the rosidl setters' checks dominate otherwise.
        self._phase_msg = DiagnosticArray()
        self._statuses = {}
        for leg in LEGS:
            status = DiagnosticStatus(level=DiagnosticStatus.OK,
                                      name=topics.LEG_STATUS_NAME[leg],
                                      hardware_id=f'{leg}_foot_force',
                                      message='swing')
            status.values = [KeyValue(key=k, value='') for k in _VALUE_KEYS]
            self._statuses[leg] = status
        self._phase_msg.status = [self._statuses[leg] for leg in LEGS]
        on_bytes = raw_input(fastcdr.decode_joint_state, self._on_contacts, self._on_undecodable)
        create_loop_subscription(self, JointState, topics.FOOT_CONTACTS, self._on_contacts,
                                 loop_subscription_qos(values['qos_reliability']),
                                 on_bytes=on_bytes if self.fast_cdr else None)
        wall_timer(self, min(0.1, supervision.state_timeout_s / 2.0), self._on_watchdog)
        self.get_logger().info(
            f'gait phase: make {self.params.make_threshold_n} N, break '
            f'{self.params.break_threshold_n} N, hold {self.params.min_hold_s} s, bounce timeout '
            f'{self.params.bounce_timeout_s} s')
        self._publish_status()

    def _log_events(self) -> None:
        drain_events(self.get_logger(), self.core.events)

    def _on_watchdog(self) -> None:
        self.core.tick(time.monotonic())
        if self.core.events:
            self._log_events()
        self._publish_status()

    def _publish_status(self) -> None:
        if self.core.status_due(time.monotonic()):
            self._status.publish(self.core.status())

    def _on_undecodable(self, _data: bytes, exc: MessageError) -> None:
        """``/foot_contacts`` bytes that do not decode (fast_cdr): counted, ignored."""
        self.core.ignored(str(exc), time.monotonic())
        self._log_events()

    def _on_contacts(self, msg: JointState) -> None:
        core = self.core
        answer = core.sample(msg, time.monotonic())
        self.sim_clock.advance(core.stamp_ns)
        if answer is not None:
            self._publish_phase(answer.stamp_ns, answer.out)
            if answer.out.heel_strikes:
                self._publish_strikes(answer.stamp_ns, answer.out)
        if core.events:
            self._log_events()

    def _publish_phase(self, ns: int, out: DetectorOutput) -> None:
        statuses = []   # (level, name, phase, hardware_id, values) per leg
        for leg in LEGS:
            state = out.legs[leg]
            status = self._statuses[leg]
            texts = ('true' if state.contact else 'false', repr(state.load_n),
                     repr(state.time_in_phase_s), str(state.liftoffs), str(state.liftoffs_total))
            statuses.append((status.level, status.name, state.phase.value, status.hardware_id,
                             tuple(zip(_VALUE_KEYS, texts))))
        if not self._phase_published:
            self._phase_published = True
            wait_for_readers(self._pub_phase, self._min_phase_readers)
        if self.fast_cdr:
            send(self._pub_phase, 'diagnostic_array', ns, statuses)
            return
        set_stamp(self._phase_msg.header.stamp, ns)
        for leg, (_, _, phase, _, values) in zip(LEGS, statuses):
            status = self._statuses[leg]
            status.message = phase
            for kv, (_, text) in zip(status.values, values):
                kv.value = text
        self._pub_phase.publish(self._phase_msg)

    def _publish_strikes(self, ns: int, out: DetectorOutput) -> None:
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, ns)
        arr.status = [
            DiagnosticStatus(level=DiagnosticStatus.OK, name=topics.LEG_STATUS_NAME[e.leg],
                             message='heel_strike', hardware_id=f'{e.leg}_foot_force',
                             values=[KeyValue(key='t_strike_s', value=repr(e.t_strike)),
                                     KeyValue(key='load_n', value=repr(e.load_n))])
            for e in out.heel_strikes]
        self._pub_strike.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_gait_phase_node``."""
    return run_node(GaitPhaseNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
