"""ROS 2 node of the walking controller: pairs the inputs of one simulation step, answers it.

Subscribes ``/joint_states``, ``/ground_truth/odom``, ``/l_foot/wrench``, ``/r_foot/wrench`` and
``/gait_phase``, and hands each input with its wall time to
:class:`~biped_impedance_controller.supervisor.ControllerCore`, which pairs them by stamp, calls
the control law for a complete step and supervises the faults (docs/faults.md). The node
publishes what the core returns: ``/joint_commands`` stamped with the step's stamp (nothing
else is published for a step, so in the simulator's lockstep mode the loop is deterministic)
and ``/controller/status``; it logs the core's events. Parameters:
:mod:`biped_impedance_controller.controller_params`.

Messages (``fast_cdr``, default true): the five inputs are taken raw and decoded by
:mod:`biped_common.fastcdr`, and ``/joint_commands`` is published as CDR bytes written there,
instead of rclpy message objects (docs/performance.md); the messages are the same.
``fast_cdr: false`` uses rclpy messages. An input whose bytes do not decode counts as an invalid
input: its step (known from the leading stamp) is answered with zero torque like a step with
invalid values; without even a readable stamp it is counted and dropped.
``qos_reliability: best_effort`` subscribes the five inputs best effort.
"""

from __future__ import annotations

import sys
import time
from functools import partial
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import MessageError, fill_joint_state
from biped_common.intra_ros import create_loop_publisher, create_loop_subscription, send
from biped_common.main_ros import run_node, wait_for_readers
from biped_common.node_ros import (StatusPublisher, drain_events, loop_publisher_counts,
                                   raw_input, wall_timer)
from biped_common.params_ros import (EXIT_BAD_PARAMETER, ParameterError, declare_parameters,
                                     default_use_sim_time)
from biped_common.qos_ros import LOCKSTEP_QOS, loop_subscription_qos
from biped_common.stamp_clock_ros import StampClock
from biped_model.params import JOINT_NAMES

from biped_impedance_controller.controller_params import (ALL_SPECS, NODE_NAME,
                                                          build_controller, build_params,
                                                          slow_plan_notice)
from biped_impedance_controller.supervisor import (Command, ControllerCore, ControllerStatus,
                                                   Undecodable)

#: wall period of the fault watchdog (state silence, missing gait phase, collisions) [s]
_WATCHDOG_S = 0.02


class ControllerNode(Node):
    """ROS shell of :class:`ControllerCore` (parameters: ``controller_params``)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        default_use_sim_time(self)
        self.sim_clock = StampClock(self)  # sim time from the input stamps, no /clock
        self.values = values = declare_parameters(self, ALL_SPECS)
        self.params, self.gait, supervision = build_params(values)
        self.fast_cdr: bool = values['fast_cdr']
        notice = slow_plan_notice(self.gait)
        if notice:
            self.get_logger().info(notice)
        controller = build_controller(self.params, self.gait)
        self.core = ControllerCore(self.params, self.gait, supervision, controller,
                                   now=time.monotonic())
        #: completes with the exit code when the node must stop (a period mismatch: 2)
        self.done = Future()
        self._commands_sent = 0
        self.pub = create_loop_publisher(self, JointState, topics.JOINT_COMMANDS, LOCKSTEP_QOS)
        self._status = StatusPublisher(self, topics.CONTROLLER_STATUS, NODE_NAME)
        qos = loop_subscription_qos(values['qos_reliability'])
        inputs = (
            ('joint_states', JointState, topics.JOINT_STATES, fastcdr.decode_joint_state),
            ('odom', Odometry, topics.GROUND_TRUTH_ODOM, fastcdr.decode_odometry),
            ('left_wrench', WrenchStamped, topics.FOOT_WRENCH['left'],
             fastcdr.decode_wrench_stamped),
            ('right_wrench', WrenchStamped, topics.FOOT_WRENCH['right'],
             fastcdr.decode_wrench_stamped),
            ('gait_phase', DiagnosticArray, topics.GAIT_PHASE, fastcdr.decode_diagnostic_array),
        )
        for kind, msg_type, topic, decode in inputs:
            on_msg = partial(self._on_input, kind)
            on_error = partial(self._on_undecodable, kind)
            create_loop_subscription(self, msg_type, topic, on_msg, qos,
                                     raw_input(decode, on_msg, on_error) if self.fast_cdr
                                     else None)
        wall_timer(self, _WATCHDOG_S, self._on_watchdog)
        self.get_logger().info(f'controller ready: mode={self.params.mode}, '
                               f'period={self.params.control_period_s} s')

    # ------------------------------------------------------------------ inputs
    def _on_undecodable(self, kind: str, data: bytes, exc: MessageError) -> None:
        """Input bytes that do not decode (fast_cdr): their step, if the stamp is readable, is
        an invalid input; else they are counted and dropped."""
        try:
            msg = Undecodable(fastcdr.leading_stamp_ns(data), str(exc))
        except MessageError:
            self.core.invalid(kind, str(exc), time.monotonic())
            self._log_events()
            return
        self._on_input(kind, msg)

    def _on_input(self, kind: str, msg: Any) -> None:
        core = self.core
        out = core.offer(kind, msg, time.monotonic())
        if kind == 'joint_states':
            self.sim_clock.advance(core.state_ns)
        if out:
            self._publish(out)
        if core.events:
            self._log_events()
        if core.stop is not None:   # the simulator's period is not ours: answer nothing more
            self._stop_on_period_mismatch(core.stop)

    def _on_watchdog(self) -> None:
        core = self.core
        now = time.monotonic()
        out = core.tick(now)
        if out:
            self._publish(out)
        if core.stop is not None:
            self._stop_on_period_mismatch(core.stop)
        if core.collision_check.due(now):
            core.publishers(loop_publisher_counts(self))
        if core.events:
            self._log_events()

    # ------------------------------------------------------------------ outputs
    def _log_events(self) -> None:
        drain_events(self.get_logger(), self.core.events)

    def _publish(self, out: Sequence[Any]) -> None:
        for item in out:
            if type(item) is Command:
                self.send_command(item.stamp_ns, item.effort)
            else:
                self.publish_status(self.status(item.stamp_ns))

    def send_command(self, stamp: int, tau: np.ndarray) -> None:
        """Publish ``/joint_commands`` for step ``stamp`` [ns] (a test wrapper overrides it)."""
        effort = [float(x) for x in tau]
        if self._commands_sent == 0:
            wait_for_readers(self.pub, self.values['min_command_readers'])
            # That wait (up to seconds on a loaded machine) is ours, not the simulator's
            # silence: a re-published state 0 queued meanwhile must not look like a restart.
            self.core.alive(time.monotonic())
        self._commands_sent += 1
        if self.fast_cdr:
            send(self.pub, 'joint_state', stamp, JOINT_NAMES, effort=effort)
        else:
            self.pub.publish(fill_joint_state(JointState(), stamp, JOINT_NAMES, effort=effort))

    def status(self, stamp: int) -> ControllerStatus:
        """The core's status report (a test wrapper adds its own counters)."""
        return self.core.status(stamp)

    def publish_status(self, status: ControllerStatus) -> None:
        self._status.publish(status)

    def _stop_on_period_mismatch(self, problem: str) -> None:
        """A control law discretised with the wrong period: stop, one line, exit code 2."""
        if self.done.done():
            return
        period = self.params.control_period_s
        print(ParameterError('control_period_s', period,
                             f"{problem}: set it to the simulator's dt x steps_per_control"),
              file=sys.stderr, flush=True)
        self.done.set_result(EXIT_BAD_PARAMETER)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_impedance_controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
