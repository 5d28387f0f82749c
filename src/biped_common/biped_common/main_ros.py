"""The ``main()`` every biped node shares: init, executor, clean exit on signals and bad params.

Jazzy idiom (ros2/demos ``demo_nodes_py/topics/talker.py`` @ jazzy): spin, treat
``KeyboardInterrupt`` / ``ExternalShutdownException`` as a normal exit, then ``destroy_node`` and
``rclpy.try_shutdown`` (exit code 0, no traceback). SIGINT and SIGTERM set a flag that ends the
spin loop.
A node that finishes by itself (e.g. the simulator after ``duration``) exposes a future ``done``
whose result is the exit code.

Measured here (rclpy 7.1.6): ``EventsExecutor.spin()`` keeps a core ~35 % busy while idle and
ignores SIGTERM, so the loop below calls ``spin_until_future_complete(done, timeout_sec=0.1)``
instead.
"""

from __future__ import annotations

import ast
import gc
import re
import signal
import sys
import time
from pathlib import Path
from typing import Callable, NoReturn, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.task import Future
from rclpy.utilities import remove_ros_args

from biped_common.dds import use_fastdds_profiles
from biped_common.params_files import ParamsFileError, check_params_files
from biped_common.params_ros import (EXIT_BAD_PARAMETER, ParameterError, check_params_files_of,
                                     exit_on_parameter_error)


#: longest total wait for subscribers' acknowledgements when a node finishes by itself [s]
ACK_WAIT_S = 3.0


def wait_for_acks(nodes: Sequence[Node], timeout_s: float = ACK_WAIT_S) -> bool:
    """Let reliable subscribers acknowledge what ``nodes`` published before they go away.

    A reliable writer's unacknowledged samples die with the process, so a recorder lagging
    behind would lose the end of the run (seen: the last 0.65 s of /joint_commands when the
    controller was stopped right after the simulator). The wait is bounded in total over all
    publishers: a SIGKILLed reader stays matched until its DDS lease expires and never
    acknowledges (and depth 1000 caps any real lag). True if all acknowledged in time.
    """
    from rclpy.duration import Duration
    deadline = time.monotonic() + timeout_s
    ok = True
    for node in nodes:
        for pub in list(node.publishers):
            left = max(0.0, deadline - time.monotonic())
            try:
                ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
            except Exception:  # noqa: BLE001 -- best effort while shutting down
                return False
    return ok


def wait_for_readers(publisher, count: int, timeout_s: float = 5.0) -> bool:
    """Block until ``publisher`` is matched with ``count`` readers (at most ``timeout_s``).

    For a node's *first* message only: a reader the graph already lists (which the simulator's
    start gate sees) may not be matched with this writer yet, and a reliable writer does not
    keep a sample for a reader it matches later. Matching runs in the DDS threads, so a short
    wait inside a callback is safe. True when matched.
    """
    deadline = time.monotonic() + timeout_s
    waited = False
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            return False
        waited = True
        time.sleep(0.005)
    if waited:
        time.sleep(0.2)  # matched here; let the reader's side of discovery finish too
    return True


def freeze_heap() -> None:
    """Move everything allocated so far (modules, numpy, rclpy, the node) out of the garbage
    collector's reach before the loop starts.

    The loop allocates many short-lived objects (messages, lists), so generation-0 collections
    come often and an occasional full collection walks the whole start-up heap; frozen objects
    are never scanned again (``gc.freeze``, CPython's recommendation for this pattern).
    """
    gc.collect()
    gc.freeze()


def make_executor(kind: str = 'events'):
    """``'events'``: rclpy.experimental.EventsExecutor (about 2x lower latency here: a
    JointState round trip of ~345 us against ~580 us); ``'single'``: SingleThreadedExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f"unknown executor kind '{kind}' (expected 'events' or 'single')")


def argv_without_ros_args(prog: str, argv: list[str]) -> list[str]:
    """``argv`` minus its ROS arguments; bad ROS arguments exit 2 with one line
    (``<prog>: error: unknown ROS argument(s) after --ros-args: --bogus``).

    rcl parses them here already (``remove_ros_args``), so checking before ``rclpy.init``
    keeps it from failing with ``UnknownROSArgsError`` / ``RCLError`` tracebacks.
    """
    try:
        return remove_ros_args(argv)
    except _rclpy.UnknownROSArgsError as err:
        # str(err) is the list's repr, e.g. "['--bogus']"
        try:
            unknown = ' '.join(ast.literal_eval(str(err)))
        except (ValueError, SyntaxError, TypeError):
            unknown = str(err)
        msg = f'unknown ROS argument(s) after --ros-args: {unknown}'
    except _rclpy.RCLInvalidROSArgsError as err:
        # drop rcl's ", at /path/file.c:123" source locations and its own prefix
        text = re.sub(r', at \S+:\d+', '', str(err).splitlines()[0])
        msg = 'invalid ROS arguments: ' + text.removeprefix('Failed to parse ROS arguments: ')
    print(f'{prog}: error: {msg}', file=sys.stderr)
    raise SystemExit(2)


#: what creating a node raises for a bad parameter: ours, a params file that sets nothing for it,
#: and rclpy's own ``Node`` checks (``use_sim_time:=1`` is an ``InvalidParameterTypeException``)
BAD_PARAMETER_ERRORS = (ParameterError, ParamsFileError, ParameterException)


def exit_on_bad_parameter(exc: ParameterError | ParamsFileError | ParameterException
                          ) -> NoReturn:
    """One line on stderr, exit code 2 (no traceback), for any kind of
    :data:`BAD_PARAMETER_ERRORS`."""
    if isinstance(exc, ParameterError):
        exit_on_parameter_error(exc)
    if isinstance(exc, ParamsFileError):
        print(str(exc), file=sys.stderr, flush=True)
        raise SystemExit(EXIT_BAD_PARAMETER)
    # rclpy's text is "<what>: <name>"; name first, as in ParameterError's line
    what, _, name = str(exc).rpartition(': ')
    print(f"error: parameter '{name}': {what}", file=sys.stderr, flush=True)
    raise SystemExit(EXIT_BAD_PARAMETER)


def create_node(factory: Callable[[], Node],
                on_bad_parameter: Callable[[Exception], NoReturn] = exit_on_bad_parameter
                ) -> Node:
    """``factory()``; a bad parameter goes to ``on_bad_parameter`` (by default
    :func:`exit_on_bad_parameter`: exit 2 with one line).

    A signal while the node is being made (the controller plans a long walk for seconds)
    shuts the context down under it, and its next rcl call fails: that is
    ``ExternalShutdownException``, a quiet stop, not a traceback.
    """
    try:
        return factory()
    except BAD_PARAMETER_ERRORS as exc:
        on_bad_parameter(exc)
    except Exception:
        if rclpy.ok():
            raise
        raise ExternalShutdownException() from None


def reject_params_files_that_do_nothing(argv: Sequence[str], nodes: Sequence[Node]) -> None:
    """Every ``--params-file`` of ``argv`` must set a parameter of one of ``nodes``
    (:func:`biped_common.params_files.check_params_files`); else one line on stderr and
    exit 2 (the caller's ``finally`` destroys the nodes)."""
    try:
        check_params_files(argv, [n.get_fully_qualified_name() for n in nodes])
    except ParamsFileError as exc:
        print(str(exc), file=sys.stderr, flush=True)
        raise SystemExit(EXIT_BAD_PARAMETER) from None


def _reject_plain_arguments(argv: list[str]) -> None:
    """A node takes only ROS arguments: ``--help`` prints how to pass them, anything else
    exits 2 (a simulator started by ``biped_sim_node --duration 1`` ran for ever)."""
    prog = Path(argv[0]).name if argv else 'node'
    rest = argv_without_ros_args(prog, argv)[1:]
    if not rest:
        return
    if rest in (['-h'], ['--help']):
        print(f'usage: {prog} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE ...]]\n'
              'A ROS 2 node: its parameters are set with ROS arguments (the shipped defaults are '
              "in config/<node>.yaml; 'ros2 param describe' documents each one).")
        raise SystemExit(0)
    print(f'{prog}: error: unexpected argument(s) {" ".join(rest)}: a node takes ROS '
          'arguments only (--ros-args -p NAME:=VALUE, --params-file FILE)', file=sys.stderr)
    raise SystemExit(2)


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
             executor: str = 'events') -> int:
    """Create the node with ``factory`` and spin it until shutdown or its ``done`` future.

    Returns the exit code (0 unless the node's ``done`` future says otherwise); a bad
    parameter exits with code 2 and one line on stderr (:func:`create_node`), and so do
    arguments that are not ROS arguments (``--help`` prints how to pass them).
    The process loads the system's Fast DDS profile unless the user chose one
    (:func:`biped_common.dds.use_fastdds_profiles`).
    """
    argv = list(args) if args is not None else sys.argv
    _reject_plain_arguments(argv)
    profile = use_fastdds_profiles()
    rclpy.init(args=argv)
    check_params_files_of(argv)    # each --params-file must set one of the node's parameters
    if profile is not None:
        get_logger('biped_common').debug(f'Fast DDS profile: {profile}')
    node = None
    code = 0
    try:
        node = create_node(factory)
        ex = make_executor(executor)
        ex.add_node(node)
        freeze_heap()
        done = getattr(node, 'done', None)
        # Our own handlers, installed after the executor (the EventsExecutor sets asio handlers
        # of its own): the default ones raise KeyboardInterrupt anywhere, even inside a
        # __del__, which prints "Exception ignored" tracebacks on Ctrl-C.
        stop: list[int] = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, _frame: stop.append(signum))
        # spin_until_future_complete with a timeout in a loop, not spin(): in rclpy 7.1
        # EventsExecutor.spin() burns ~35 % of a core while idle and does not return on
        # SIGTERM. This is idle-quiet and lets the signal flag be checked every 0.1 s, and it
        # dispatches the events of those 0.1 s in C++: 15.5 us of CPU per message against 21
        # for a Python loop of spin_once (benchmarks/bench_executor.py: 5 raw topics, 1 kHz).
        until = done if done is not None else Future()
        ok, finished, spin = node.context.ok, until.done, ex.spin_until_future_complete
        while not stop and ok() and not finished():
            spin(until, timeout_sec=0.1)
        if done is not None and done.done():
            result = done.result()
            code = int(result) if result is not None else 0
        if rclpy.ok():
            wait_for_acks([node])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 -- tearing down after a signal must not trace
                pass
        rclpy.try_shutdown()
        check_params_files_of([])   # a later node of this interpreter (a test) has other args
    return code
