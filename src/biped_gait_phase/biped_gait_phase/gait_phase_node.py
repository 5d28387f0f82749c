"""Gait-phase node: /foot_contacts -> /gait_phase (every sample) and /heel_strike (events).

A thin shell around :class:`biped_gait_phase.detector.GaitPhaseDetector`. The load of a foot is
the heel + toe vertical pad force (the ``effort`` of ``/foot_contacts``). ``/gait_phase`` carries
the stamp of the force sample it was computed from, so in lockstep the controller pairs it with
the simulator step; a repeated stamp (the simulator re-publishing state 0 at start-up) is answered
again with the unchanged phases, an older stamp is dropped with a throttled warning.

Faults (docs/faults.md): no ``/foot_contacts`` for ``state_timeout_s`` wall seconds is logged
once (the simulator is gone; nothing is published meanwhile, since every /gait_phase answers a
received sample); a stamp going back to 0, or back after such a silence, is a new simulator
run: the detector starts afresh. Bytes on ``/foot_contacts`` that are no JointState, like a
sample without the contact names, are ignored with a throttled warning.

Messages (``fast_cdr``, default true): ``/foot_contacts`` is taken raw and decoded by
:mod:`biped_common.fastcdr`, and ``/gait_phase`` is published as CDR bytes written there,
instead of rclpy message objects (docs/performance.md); the messages are the same.
``fast_cdr: false`` uses rclpy messages.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import MessageError, checked_stamp_ns, foot_loads, set_stamp
from biped_common.intra_ros import create_loop_publisher, create_loop_subscription, send
from biped_common.main_ros import run_node, wait_for_readers
from biped_common.params_ros import (ParamSpec, build_dataclass, declare_parameters,
                                     default_use_sim_time)
from biped_common.qos_ros import (
    EVENT_QOS, LOCKSTEP_QOS, RELIABILITY_CHOICES, loop_subscription_qos,
)
from biped_common.stamp_clock_ros import StampClock
from biped_gait_phase.detector import LEGS, DetectorOutput, DetectorParams, GaitPhaseDetector
from biped_gait_phase.gait_phase_params import PARAM_SPECS, PARAM_TABLE  # noqa: F401 -- tests

NODE_NAME = 'biped_gait_phase'

NODE_SPECS = [ParamSpec('min_phase_readers', 1, 'before the first /gait_phase, wait (up to 5 s) '
                        'until this many readers are matched (2 with a recorder)', low=0,
                        high=100),
              ParamSpec('state_timeout_s', 1.0, 'wall time without /foot_contacts after which '
                        'the simulator is reported gone [s]', low=1e-3, high=3600.0),
              ParamSpec('fast_cdr', True, 'decode /foot_contacts from raw bytes and publish '
                        '/gait_phase as CDR bytes (biped_common.fastcdr); false: rclpy message '
                        'objects (same messages, slower)'),
              ParamSpec('qos_reliability', 'reliable', 'subscription to /foot_contacts: '
                        'reliable, or best_effort (realtime over a lossy link: lost samples '
                        'are not retransmitted; publishers stay reliable)',
                        choices=RELIABILITY_CHOICES)]
_VALUE_KEYS = ('contact', 'load_n', 'time_in_phase_s', 'liftoffs', 'liftoffs_total')


class GaitPhaseNode(Node):
    """ROS shell of the detector (parameters: see ``config/biped_gait_phase.yaml``)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        default_use_sim_time(self, True)
        self.sim_clock = StampClock(self)  # sim time from the sample stamps, no /clock
        values = declare_parameters(self, PARAM_SPECS + NODE_SPECS)
        self.params: DetectorParams = build_dataclass(DetectorParams, PARAM_SPECS, values)
        self.detector = GaitPhaseDetector(self.params)
        self._last_ns: int | None = None
        self._state_timeout = values['state_timeout_s']
        self._min_phase_readers = values['min_phase_readers']
        self.fast_cdr: bool = values['fast_cdr']
        self._phase_published = False
        self._last_wall: float | None = None
        self._lost = False
        self.restarts = 0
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
        self.create_timer(min(0.1, self._state_timeout / 2.0), self._on_watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'gait phase: make {self.params.make_threshold_n} N, break '
            f'{self.params.break_threshold_n} N, hold {self.params.min_hold_s} s, bounce timeout '
            f'{self.params.bounce_timeout_s} s')

    def _on_watchdog(self) -> None:
        # Armed once the simulator has stepped (state 0 is re-published slowly at start-up).
        if self._last_wall is None or self._lost or not self._last_ns:
            return
        if time.monotonic() - self._last_wall > self._state_timeout:
            self._lost = True
            last = self._last_ns / 1e9 if self._last_ns is not None else 0.0
            self.get_logger().warning(
                f'no /foot_contacts for {self._state_timeout} s (last t = {last:.3f} s): '
                'simulator gone? publishing nothing until samples return')

    def _on_contacts_cdr(self, data: bytes) -> None:
        """``/foot_contacts`` as raw bytes (fast_cdr): decode, then :meth:`_on_contacts`."""
        try:
            msg = fastcdr.decode_joint_state(data)
        except MessageError as exc:
            self.get_logger().warning(f'/foot_contacts sample ignored: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._on_contacts(msg)

    def _on_contacts(self, msg: JointState) -> None:
        try:
            ns = checked_stamp_ns(msg.header.stamp)
        except MessageError as exc:
            self.get_logger().warning(f'/foot_contacts sample ignored: {exc}',
                                      throttle_duration_sec=1.0)
            return
        now = time.monotonic()
        # since the last *accepted* sample: a stream of rejected ones (all behind one sample
        # stamped in the future, say) is no sign of life and ends in a restart
        silent = math.inf if self._last_wall is None else now - self._last_wall
        if self._last_ns is not None and ns < self._last_ns and (
                ns == 0 or silent >= self._state_timeout):
            self.restarts += 1
            self.get_logger().warning(
                f'simulator restarted (stamp went back from {self._last_ns / 1e9:.3f} s to '
                f'{ns / 1e9:.3f} s): detector reset')
            self.detector.reset()
            self._last_ns = None
        self.sim_clock.advance(ns)
        try:
            left, right = foot_loads(msg)
        except (KeyError, IndexError, ValueError) as exc:
            self.get_logger().warning(f'/foot_contacts sample ignored: {exc}',
                                      throttle_duration_sec=1.0)
            return
        out = self.detector.update(ns / 1e9, left, right)
        if not out.accepted:
            if self._last_ns is not None and ns == self._last_ns:
                self._publish_phase(ns, out)  # answer a re-published state again
                return
            s = self.detector.stats
            self.get_logger().warning(
                f'/foot_contacts sample at {ns / 1e9:.6f} s ignored (out of order '
                f'{s.out_of_order}, repeated {s.repeated}, bad stamps {s.bad_stamp})',
                throttle_duration_sec=1.0)
            return
        self._last_ns = ns
        self._last_wall = now
        if self._lost:
            self._lost = False
            self.get_logger().info(f'/foot_contacts are back (t = {ns / 1e9:.3f} s)')
        if not (math.isfinite(left) and math.isfinite(right)):
            self.get_logger().warning(
                f'non-finite foot load ignored ({self.detector.stats.nan_loads} so far)',
                throttle_duration_sec=1.0)
        self._publish_phase(ns, out)
        if out.heel_strikes:
            self._publish_strikes(ns, out)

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
        for e in out.heel_strikes:
            self.get_logger().info(f'heel strike {e.leg} at {e.t_strike:.4f} s, '
                                   f'load {e.load_n:.1f} N')


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_gait_phase_node``."""
    return run_node(GaitPhaseNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
