"""``biped-system``: simulator, gait-phase detector and controller as three nodes in ONE process.

The same node classes as the three executables (:class:`biped_sim.sim_node.SimNode`,
:class:`biped_gait_phase.gait_phase_node.GaitPhaseNode`,
:class:`biped_impedance_controller.controller_node.ControllerNode`), with the same node names,
parameters and topics, on one executor (ros2/examples ``rclpy/executors/.../composed.py``). Only
the transport changes: the loop topics (states, phase, commands) go from node to node inside the
process (:mod:`biped_common.intra_ros`, what rclcpp's intra-process communication does for
composed C++ nodes), and every message is still published on DDS, so a recorder or any other
process sees the same traffic as from three processes. ``--no-intra-process`` sends the loop
over DDS too (the three nodes then share one participant). The process exits when the
simulator's ``done`` future completes (``duration`` reached: code 0; diverged: 1), like
``biped_sim_node``.

Parameters: give every node's parameter file on one command line. rcl applies a parameter file
to every node of the context, and each node takes the ``<node_name>: ros__parameters:`` block
addressed to it (plus ``/**:``), so one file holding the blocks of all three nodes works as well::

    biped-system --ros-args --params-file config/biped_sim.yaml \\
        --params-file config/biped_gait_phase.yaml \\
        --params-file config/biped_impedance_controller.yaml --params-file scenario.yaml

Options before ``--ros-args``: ``--executor events|single`` (default events),
``--nodes sim,gait_phase,controller`` (a subset, e.g. to test a node against a separate one:
a loop topic no node of the process publishes is subscribed over DDS), ``--no-intra-process``.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Callable, NoReturn, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from biped_common.cli import EXIT_WRITE_FAILED, description, topic_name
from biped_common import intra_ros as intra
from biped_common.dds import use_fastdds_profiles
from biped_common.main_ros import (argv_without_ros_args, create_node, exit_on_bad_parameter,
                                   freeze_heap, make_executor,
                                   reject_params_files_that_do_nothing, wait_for_acks)
from biped_common.params_ros import ParameterError

#: node key -> factory; the simulator comes last so that its first state finds the subscribers
NODE_ORDER = ('gait_phase', 'controller', 'sim')
#: the ROS names of those nodes
NODE_NAMES = ('biped_gait_phase', 'biped_impedance_controller', 'biped_sim')


def _factories() -> dict[str, Callable[[], Node]]:
    # Imported here so that ``--help`` does not pay for three node modules.
    from biped_gait_phase.gait_phase_node import GaitPhaseNode
    from biped_impedance_controller.controller_node import ControllerNode
    from biped_sim.sim_node import SimNode
    return {'gait_phase': GaitPhaseNode, 'controller': ControllerNode, 'sim': SimNode}


def build_parser() -> argparse.ArgumentParser:
    """Options of ``biped-system`` (ROS arguments go after ``--ros-args``)."""
    p = argparse.ArgumentParser(prog='biped-system', description=description(__doc__))
    p.add_argument('--executor', choices=('events', 'single'), default='events',
                   help='rclpy executor (events: rclpy.experimental.EventsExecutor, faster)')
    p.add_argument('--nodes', default=','.join(NODE_ORDER),
                   help='comma-separated subset of sim,gait_phase,controller (default: all)')
    p.add_argument('--no-intra-process', dest='intra_process', action='store_false',
                   help='deliver the loop topics over DDS between the nodes of this process '
                        'too (default: directly, and on DDS for other processes)')
    p.add_argument('--record', type=Path, metavar='DIR',
                   help='also record a bag in this process (biped-record\'s recorder; the '
                        'loop topics are taken as they are published, the others over DDS)')
    p.add_argument('--record-topics', nargs='+', metavar='TOPIC', type=topic_name,
                   help='with --record: only these topics (default: every topic)')
    p.add_argument('--record-stats', type=Path, metavar='FILE',
                   help='with --record: per-topic counts as JSON when the bag is closed')
    p.add_argument('--record-compress', action='store_true',
                   help='with --record: zstd-compress the MCAP chunks')
    return p


def recorder_args(ns: argparse.Namespace) -> argparse.Namespace | None:
    """``biped-record`` options for ``--record`` (None without it); ValueError (one line) if
    the bag exists already, cannot be created or its stats file cannot be written, or if a
    ``--record-*`` option comes without ``--record``.

    Checked before any node starts: a bad location used to fail with a traceback when the
    recorder was created or, for the stats, at shutdown after the whole run.
    """
    if ns.record is None:
        given = [flag for flag, value in (('--record-topics', ns.record_topics),
                                          ('--record-stats', ns.record_stats),
                                          ('--record-compress', ns.record_compress)) if value]
        if given:   # silently ignored before: the user expected a recording
            raise ValueError(f'{", ".join(given)}: only with --record DIR')
        return None
    if ns.record.exists() and not (ns.record.is_dir() and not any(ns.record.iterdir())):
        # (an empty directory is a reservation: biped-walk's default bag name)
        raise ValueError(f'--record {ns.record}: exists already, refusing to overwrite it')
    from biped_bag.recorder import build_parser as recorder_parser, check_args
    argv = ['--output', str(ns.record)]
    argv += ['--topics', *ns.record_topics] if ns.record_topics else []
    argv += ['--stats', str(ns.record_stats)] if ns.record_stats else []
    argv += ['--compress'] if ns.record_compress else []
    record = recorder_parser().parse_args(argv)
    problem = check_args(record, ns.record, {'output': '--record', 'stats': '--record-stats'})
    if problem:
        raise ValueError(problem)
    return record


def bare_parameter_names(args: Sequence[str]) -> set[str]:
    """Names set by ``-p name:=value`` (or ``--param``) without a ``node:`` prefix after
    ``--ros-args``: rcl gives those to every node of the process."""
    names: set[str] = set()
    in_ros = False
    for flag, item in zip(args, [*args[1:], '']):
        if flag == '--ros-args':
            in_ros = True
        elif flag == '--':
            in_ros = False
        elif in_ros and flag in ('-p', '--param') and ':=' in item:
            name = item.split(':=', 1)[0]
            if ':' not in name:
                names.add(name)
    return names


def with_bare_parameter_hint(exc: Exception, args: Sequence[str]) -> Exception:
    """``exc``, or for a parameter unknown to one node that came from a bare ``-p``, the same
    error saying how to address it to the node that has it."""
    if (isinstance(exc, ParameterError) and exc.reason.startswith('unknown parameter of node')
            and exc.name in bare_parameter_names(args)):
        return ParameterError(exc.name, exc.value,
                              f'{exc.reason} (biped-system gives a bare -p to every node: '
                              f'address it to the one that has it, -p <node>:{exc.name}:=VALUE '
                              f'with <node> one of {", ".join(NODE_NAMES)})')
    return exc


def parse_nodes(text: str) -> list[str]:
    """``'sim,controller'`` -> the keys in start order; ValueError naming an unknown key."""
    wanted = [s.strip() for s in text.split(',') if s.strip()]
    unknown = sorted(set(wanted) - set(NODE_ORDER))
    if unknown or not wanted:
        raise ValueError(f"--nodes {text!r}: expected a subset of {','.join(NODE_ORDER)}")
    return [k for k in NODE_ORDER if k in wanted]


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str],
              executor: str = 'events', intra_process: bool = True,
              record: argparse.Namespace | None = None) -> int:
    """Create every node in one context, spin them on one executor, return the exit code.

    The run ends on SIGINT / SIGTERM, on context shutdown, or when a node's ``done`` future
    completes (its result is the exit code); in that last case the process first waits for
    every reliable subscriber to acknowledge what was published (:func:`wait_for_acks`). The
    same pattern as :func:`biped_common.main_ros.run_node` (a spin loop with a timeout, own
    signal handlers), which it generalises to several nodes; it spins ``spin_once`` because
    the intra-process queue is drained between executor turns. With ``intra_process`` the loop
    topics' intra-process queue is drained between executor turns (see :func:`_spin`).
    ``record`` (``biped-record`` options): a recorder node in the same process, its bag closed
    whatever ends the run.
    """
    use_fastdds_profiles()
    rclpy.init(args=list(args))
    nodes: list[Node] = []
    code = 0
    ex = None
    bus = intra.enable() if intra_process else None
    recorder = None
    t0 = time.monotonic()
    try:
        def bad_parameter(exc: Exception) -> NoReturn:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
            exit_on_bad_parameter(with_bare_parameter_hint(exc, args))

        for factory in factories:
            nodes.append(create_node(factory, bad_parameter))
        reject_params_files_that_do_nothing(args, nodes)
        if record is not None:
            from biped_bag.bagio import BagError
            from biped_bag.recorder import Recorder, drain as drain_recorder
            # after the other nodes, so that it finds their publishers; before connect(), so
            # that it takes what they published while being created
            try:
                recorder = Recorder(record, record.output, intra=bus)
            except BagError as exc:
                print(f'biped-system: error: --record {record.output}: {exc}', file=sys.stderr)
                raise SystemExit(2) from None
        if bus is not None:
            routes = bus.connect()
            for node in nodes:
                core = getattr(node, 'core', None)   # the simulator's realtime catch-up
                if hasattr(core, 'between_steps'):
                    core.between_steps = bus.drain
            if routes and nodes:
                nodes[0].get_logger().info(
                    'loop topics: ' + ', '.join(f'{t} {r}' for t, r in sorted(routes.items())))
        ex = make_executor(executor)
        for node in nodes + ([recorder] if recorder is not None else []):
            ex.add_node(node)
        freeze_heap()
        futures = [f for f in (getattr(n, 'done', None) for n in nodes) if f is not None]
        stop: list[int] = []
        # installed after the executor: the EventsExecutor sets process-wide handlers of its own
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, _frame: stop.append(signum))
        while (not stop and rclpy.ok() and not any(f.done() for f in futures)
               and (recorder is None or recorder.write_error is None)):
            _spin(ex, bus)   # (a bag that cannot be written ends the run: nothing to record)
        for f in futures:
            if f.done():
                result = f.result()
                code = int(result) if result is not None else 0
                break
        if not stop:
            wait_for_acks(nodes)
        if recorder is not None:
            drain_recorder(recorder, ex, quiet_s=0.2, max_s=2.0)  # its DDS topics (status)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if recorder is not None:
            try:
                summary = recorder.finish(record.output, time.monotonic() - t0, record.stats)
                if recorder.write_error is None:   # else the error line says what it holds
                    print(summary, file=sys.stderr)
                if recorder.write_error is not None:   # the bag holds the chunks before it
                    from biped_bag.recorder import recover_command
                    print(f'biped-system: error: --record: {recorder.write_error}; recover it '
                          f'with: {recover_command(recorder.write_error)}', file=sys.stderr)
                    code = EXIT_WRITE_FAILED
                elif recorder.error:   # e.g. the stats file: the bag itself is complete
                    print(f'biped-system: error: --record: {recorder.error}', file=sys.stderr)
                    code = code or 1
            finally:
                recorder.destroy_node()
        for node in reversed(nodes):
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 -- tearing down after a signal must not trace
                pass
        rclpy.try_shutdown()
        intra.disable()
    return code


def _spin(ex, bus: intra.IntraProcess | None) -> None:
    """One turn: a batch of intra-process deliveries, then one executor event.

    In lockstep the intra-process queue never runs dry (each command makes the next state), so
    the executor gets a zero-timeout turn after every batch: its timers (watchdogs, realtime
    pacing) and DDS inputs from other processes still run every few ticks.
    """
    if bus is not None and bus.queue:
        bus.drain()
        ex.spin_once(timeout_sec=0.0)
    else:
        ex.spin_once(timeout_sec=0.1)


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-system``."""
    argv = list(sys.argv if argv is None else argv)
    ns = build_parser().parse_args(argv_without_ros_args('biped-system', argv)[1:])
    try:
        keys = parse_nodes(ns.nodes)
        record = recorder_args(ns)
    except ValueError as exc:
        print(f'biped-system: error: {exc}', file=sys.stderr)
        return 2
    table = _factories()
    t0 = time.monotonic()
    code = run_nodes([table[k] for k in keys], argv, ns.executor, ns.intra_process, record)
    print(f'biped-system: {"+".join(keys)} ran {time.monotonic() - t0:.1f} s wall, exit {code}',
          file=sys.stderr)
    return code


if __name__ == '__main__':
    raise SystemExit(main())
