"""Simulator node: the ROS shell of :class:`biped_sim.supervisor.SimSupervisor`.

Publishes the state topics after every step (``/foot_contacts`` first, ``/clock`` last when due,
:mod:`biped_sim.clock_rate`) and ``/sim/status`` (its final one carries ``run_summary``, JSON);
subscribes ``/joint_commands`` (docs/interfaces.md). When a step runs and with which torque,
command loss, the status and the run summary (``summary_file``) are the supervisor's; when the
first state goes out is :class:`biped_sim.start_gate.StartGate`'s. This shell decodes and
validates commands, counts subscribers and publishers, runs the wall-clock timers
(:mod:`biped_common.node_ros`) and logs the supervisor's events. ``fast_cdr: false`` publishes
rclpy objects instead of CDR bytes.
"""

from __future__ import annotations

import os
import time
from typing import Callable

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from biped_common import fastcdr, messages_ros, topics
from biped_common.conversions import MessageError, checked_stamp_ns, validate_joint_command
from biped_common.intra_ros import (create_loop_publisher, create_loop_subscription, send,
                                    subscriber_count)
from biped_common.main_ros import run_node
from biped_common.node_ros import (StatusPublisher, log_event, loop_publisher_counts, raw_input,
                                   wall_timer)
from biped_common.params_ros import ParameterError, build_dataclass, declare_parameters
from biped_common.qos_ros import CLOCK_QOS, LOCKSTEP_QOS, loop_subscription_qos
from biped_model.params import JOINT_NAMES
from biped_sim.clock_rate import ClockSchedule
from biped_sim.sensors import ForceSensor, SensorParams
from biped_sim.sim_node_params import (ALL_SPECS, NODE_NAME, SENSOR_SPECS, build_simulation,
                                       cpu_latency_request)
from biped_sim.start_gate import StartGate
from biped_sim.state_messages import STATE_TOPICS, state_messages
from biped_sim.supervisor import (EXIT_COMMAND_LOSS, Event, Finished, Progress, Rejected,
                                  SimSupervisor)

__all__ = ['SimNode', 'main', 'EXIT_COMMAND_LOSS']
_LINGER_S = 0.3         # kept alive after the last state so subscribers receive it [s]


class SimNode(Node):
    """ROS shell of the simulator; see the module docstring and ``config/biped_sim.yaml``."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.values = values = declare_parameters(self, ALL_SPECS)
        self.sim, sup = build_simulation(values)
        self.sensor = ForceSensor(build_dataclass(SensorParams, SENSOR_SPECS, values),
                                  self.sim.params.control_period,
                                  0.5 * self.sim.model.params.foot_length)
        try:
            self.core = SimSupervisor(self.sim, sup, self._publish_state, time.monotonic(),
                                      os.environ.get('ROS_DOMAIN_ID', '0'))
        except ValueError as exc:
            raise ParameterError('dt', self.sim.params.dt, str(exc)) from None
        self.mode, self.fast_cdr = sup.mode, values['fast_cdr']
        self._cpu_latency = cpu_latency_request(values['cpu_latency_us'])  # the last check
        if self._cpu_latency is not None:
            self.get_logger().info(f"holding a CPU wake-up latency bound of "
                                   f"{values['cpu_latency_us']} us "
                                   f'({self._cpu_latency.device}) while running')
        self.done = Future()
        self._send = send if self.fast_cdr else messages_ros.send_msg
        self._clock_msg = fastcdr.encode_clock if self.fast_cdr else messages_ros.clock
        self._clock_schedule = ClockSchedule(int(round(values['clock_period'] * 1e9)),
                                             self.core.final_ns)
        lp = create_loop_publisher
        self._pub_clock = lp(self, ClockMsg, topics.CLOCK, CLOCK_QOS)
        types = {'left': WrenchStamped, 'right': WrenchStamped, 'odom': Odometry}
        self._pubs = {key: lp(self, types.get(key, JointState), topic, LOCKSTEP_QOS)
                      for key, topic in STATE_TOPICS.items()}
        self._status = StatusPublisher(self, topics.SIM_STATUS, NODE_NAME)
        on_bytes = raw_input(fastcdr.decode_joint_state, self._on_command,
                             lambda _data, exc: self._events(self.core.reject(str(exc))))
        create_loop_subscription(self, JointState, topics.JOINT_COMMANDS, self._on_command,
                                 loop_subscription_qos(values['qos_reliability']),
                                 on_bytes=on_bytes if self.fast_cdr else None)
        watch = min(0.05, sup.command_timeout / 4.0, sup.startup_republish_period / 2.0)
        wall_timer(self, watch, self._on_watchdog)
        self._lost_timer = wall_timer(self, values['lost_step_period'],
                                      lambda: self._tick(self.core.lost_tick))
        self._lost_timer.cancel()
        if self.mode == 'realtime':
            wall_timer(self, self.sim.params.control_period / sup.real_time_factor,
                       lambda: self._tick(self.core.realtime_tick))
        self.get_logger().info(self.core.describe())
        self._gate = StartGate(values['min_subscribers'])
        if self._subscribers_ready():
            self.core.publish_initial()
        self._publish_status(force=True)

    def _subscribers_ready(self) -> bool:
        """Start-up gate (:class:`StartGate`): every state topic has ``min_subscribers``
        subscribers, and has had them for a moment."""
        need = self._gate.need
        if need <= 0 or self.core.started:
            return True
        ready = all(p.get_subscription_count() >= need for p in self._pubs.values())
        # /joint_commands and /gait_phase are published by other nodes: count their subscribers
        # in the graph, so a recorder misses neither the first commands nor the first phases;
        # /clock has one reader fewer (the loop nodes take sim time from the stamps)
        ready = (ready and all(subscriber_count(self, t) >= need
                               for t in (topics.JOINT_COMMANDS, topics.GAIT_PHASE))
                 and self._pub_clock.get_subscription_count() >= need - 1)
        ready = self._gate.open(ready, time.monotonic())
        if not ready and self._gate.announce_wait():
            self.get_logger().info(f'waiting for {need} subscriber(s) on every state topic')
        return ready

    def destroy_node(self) -> None:
        if getattr(self, '_cpu_latency', None) is not None:
            self._cpu_latency.release()
        super().destroy_node()

    # ------------------------------------------------------------------ inputs
    def _on_command(self, msg: JointState) -> None:
        tau, why = validate_joint_command(msg, JOINT_NAMES)
        try:
            stamp = checked_stamp_ns(msg.header.stamp) if tau is not None else None
        except MessageError as exc:
            stamp, why = None, str(exc)
        events = (self.core.reject(why) if stamp is None else
                  self.core.command(stamp, tau, time.monotonic()))
        if events:
            self._events(events)

    def _on_watchdog(self) -> None:
        core, now = self.core, time.monotonic()
        if core.finished:
            if now - core.finish_wall >= _LINGER_S and not self.done.done():
                self.done.set_result(core.exit_code)
            return
        if core.collision_check_due(now):
            events, changed = core.publisher_counts(**loop_publisher_counts(self))
            self._events(events, force=changed)
        self._publish_status()
        if core.startup_republish_due(now) and self._subscribers_ready():
            core.publish_initial()
        self._events(core.watchdog_tick(now))

    def _tick(self, tick: Callable[[float], list[Event]]) -> None:
        self._events(tick(time.monotonic()))

    def _events(self, events: list[Event], force: bool = False) -> None:
        """Log the supervisor's events; a fault event (or ``force``) sends the status at once."""
        log = self.get_logger()
        for e in events:   # (rclpy throttles per call site: this one is the rejections')
            if isinstance(e, Rejected):
                log.warning(e.text(), throttle_duration_sec=1.0)
                continue
            log_event(log, e.level, e.text())
            force = force or not isinstance(e, Progress)
            if isinstance(e, Finished):
                failed = self.core.save_summary(self.values['summary_file'])
                if failed:
                    log.error(failed)
        if self.core.lost_stepping != (not self._lost_timer.is_canceled()):
            self._lost_timer.reset() if self.core.lost_stepping else self._lost_timer.cancel()
        if events or force:
            self._publish_status(force)

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> float:
        """State k on the five state topics, then ``/clock`` when due, all stamped t_k.
        Returns the wall time after publishing [s] (the supervisor's deadline starts then)."""
        ns, send_, pubs = self.core.k_ns, self._send, self._pubs
        # what the foot sensors report (noise, delay): published, never fed to the physics
        reading = self.sensor.read(ns, self.sim.contact_reading())
        for key, kind, args in state_messages(self.sim, ns, reading):
            send_(pubs[key], kind, *args)
        if self._clock_schedule.due(ns):   # last: only observers read /clock
            self._pub_clock.publish(self._clock_msg(ns))
        return time.monotonic()

    def _publish_status(self, force: bool = False) -> None:
        status = self.core.status(time.monotonic(), force)
        if status is not None:
            self._status.publish(status)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_sim_node``."""
    return run_node(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
