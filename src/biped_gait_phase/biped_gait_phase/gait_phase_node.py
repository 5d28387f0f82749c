"""Gait-phase node: /foot_contacts -> /gait_phase (every sample) and /heel_strike (events).

A thin shell around :class:`biped_gait_phase.supervisor.GaitPhaseCore` (the detector
:class:`~biped_gait_phase.detector.GaitPhaseDetector` and its fault supervision: restarts, the
silence watchdog; docs/faults.md). ``/gait_phase`` carries the stamp of the force sample it was
computed from, so in lockstep the controller pairs it with the simulator step. Parameters:
:mod:`biped_gait_phase.gait_phase_params`.

Messages (``fast_cdr``, default true): ``/foot_contacts`` is taken raw and decoded by
:mod:`biped_common.fastcdr`, and ``/gait_phase`` is published as CDR bytes written there,
instead of rclpy message objects (docs/performance.md); the messages are the same.
``fast_cdr: false`` uses rclpy messages.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import MessageError, set_stamp
from biped_common.intra_ros import create_loop_publisher, create_loop_subscription, send
from biped_common.main_ros import run_node, wait_for_readers
from biped_common.params_ros import build_dataclass, declare_parameters, default_use_sim_time
from biped_common.qos_ros import EVENT_QOS, LOCKSTEP_QOS, loop_subscription_qos
from biped_common.stamp_clock_ros import StampClock
from biped_gait_phase.detector import LEGS, DetectorOutput, DetectorParams
from biped_gait_phase.gait_phase_params import (ALL_SPECS, DETECTOR_SPECS, NODE_NAME,
                                                SUPERVISOR_SPECS)
from biped_gait_phase.supervisor import GaitPhaseCore, GaitPhaseSupervision

_VALUE_KEYS = ('contact', 'load_n', 'time_in_phase_s', 'liftoffs', 'liftoffs_total')


class GaitPhaseNode(Node):
    """ROS shell of the detector (parameters: see ``config/biped_gait_phase.yaml``)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        default_use_sim_time(self, True)
        self.sim_clock = StampClock(self)  # sim time from the sample stamps, no /clock
        values = declare_parameters(self, ALL_SPECS)
        self.params: DetectorParams = build_dataclass(DetectorParams, DETECTOR_SPECS, values)
        supervision = build_dataclass(GaitPhaseSupervision, SUPERVISOR_SPECS, values)
        self.core = GaitPhaseCore(self.params, supervision)
        self._min_phase_readers = values['min_phase_readers']
        self.fast_cdr: bool = values['fast_cdr']
        self._phase_published = False
        self._pub_phase = create_loop_publisher(self, DiagnosticArray, topics.GAIT_PHASE,
                                                LOCKSTEP_QOS)
        self._pub_strike = self.create_publisher(DiagnosticArray, topics.HEEL_STRIKE, EVENT_QOS)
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
        contacts_qos = loop_subscription_qos(values['qos_reliability'])
        create_loop_subscription(self, JointState, topics.FOOT_CONTACTS, self._on_contacts,
                                 contacts_qos,
                                 on_bytes=self._on_contacts_cdr if self.fast_cdr else None)
        # Wall clock: with use_sim_time a ROS timer would stop with the simulator's /clock.
        self.create_timer(min(0.1, supervision.state_timeout_s / 2.0), self._on_watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'gait phase: make {self.params.make_threshold_n} N, break '
            f'{self.params.break_threshold_n} N, hold {self.params.min_hold_s} s, bounce timeout '
            f'{self.params.bounce_timeout_s} s')

    def _log_events(self) -> None:
        logger = self.get_logger()
        for level, text in self.core.events:
            if level == 'info':   # (one rclpy call site per severity)
                logger.info(text)
            else:
                logger.warning(text)
        self.core.events.clear()

    def _on_watchdog(self) -> None:
        self.core.tick(time.monotonic())
        if self.core.events:
            self._log_events()

    def _on_contacts_cdr(self, data: bytes) -> None:
        """``/foot_contacts`` as raw bytes (fast_cdr): decode, then :meth:`_on_contacts`."""
        try:
            msg = fastcdr.decode_joint_state(data)
        except MessageError as exc:
            self.core.ignored(str(exc), time.monotonic())
            self._log_events()
            return
        self._on_contacts(msg)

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
