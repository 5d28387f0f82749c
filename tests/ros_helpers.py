"""Helpers for process-level ROS tests: real executables as subprocesses, an in-test rclpy node.

* :class:`NodeProcess` starts an executable with a test's ``ros_env`` (own domain, localhost
  discovery), logs stdout/stderr to files, and always ends it: SIGINT, then SIGTERM, then
  SIGKILL, by pid (use it as a context manager, or call :meth:`stop` in ``finally``).
* :func:`run_to_exit` runs an executable that is expected to exit by itself (bad parameters).
* :class:`RosProbe` is an rclpy node in its own :class:`rclpy.Context` on the same domain as the
  subprocesses (``rclpy.init(context=..., domain_id=...)``; the conftest already set
  localhost-only discovery in ``os.environ``), with collectors, topic waits and spin helpers.
  It uses the SingleThreadedExecutor: the EventsExecutor installs process-wide SIGINT/SIGTERM
  handlers, which pytest must keep.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

VENV_BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / 'config'

#: Wall-clock fault timeouts for the walks a test compares exactly or judges by their metrics:
#: far above any stall of a loaded CI machine, so that a starved node never triggers a fallback
#: that changes the walk (the defaults, 0.5-1 s, suit a user's machine).
PATIENT = {'sim': {'command_timeout': 10.0},
           'controller': {'phase_timeout_s': 5.0, 'state_timeout_s': 10.0},
           'gait_phase': {'state_timeout_s': 10.0}}


def patient_sets() -> list[str]:
    """:data:`PATIENT` as ``biped-walk --set NODE:PARAM:=VALUE`` arguments."""
    return [arg for node, params in PATIENT.items() for name, value in params.items()
            for arg in ('--set', f'{node}:{name}:={value}')]


def executable(name: str) -> str:
    """Path of a console script installed in the test venv."""
    path = VENV_BIN / name
    if not path.exists():
        raise FileNotFoundError(f'{name} is not installed in {VENV_BIN}')
    return str(path)


class NodeProcess:
    """A ROS executable running as a subprocess of the test."""

    def __init__(self, name: str, args: Sequence[str] = (), env: dict[str, str] | None = None,
                 log_dir: str | Path | None = None) -> None:
        self.name = name
        log_dir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp())
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = log_dir / f'{name}.stdout'
        self.stderr_path = log_dir / f'{name}.stderr'
        self._out = open(self.stdout_path, 'w')
        self._err = open(self.stderr_path, 'w')
        self.cmd = [executable(name), *args]
        self.proc = subprocess.Popen(self.cmd, env=env, stdout=self._out, stderr=self._err,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def wait(self, timeout: float) -> int:
        """Wait for a self-terminating process; kills it and raises on timeout."""
        try:
            self.returncode = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop()
            raise AssertionError(f'{self.name} did not exit within {timeout} s:\n'
                                 f'{self.stderr()}') from None
        return self.returncode

    def stop(self, sig: int = signal.SIGINT, grace: float = 5.0) -> int:
        """End the process (``sig``, then SIGTERM, then SIGKILL) and return its exit code."""
        if self.proc.poll() is None:
            for s, wait in ((sig, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
                try:
                    self.proc.send_signal(s)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self.returncode = self.proc.wait()
        for f in (self._out, self._err):
            if not f.closed:
                f.close()
        return self.returncode

    def stdout(self) -> str:
        return self.stdout_path.read_text()

    def stderr(self) -> str:
        return self.stderr_path.read_text()

    def __enter__(self) -> 'NodeProcess':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def run_to_exit(name: str, args: Sequence[str], env: dict[str, str],
                timeout: float = 20.0) -> subprocess.CompletedProcess:
    """Run an executable to completion (killed and reported if it hangs)."""
    try:
        return subprocess.run([executable(name), *args], env=env, capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f'{name} {args} did not exit within {timeout} s: {exc.stderr}') \
            from None


def ros_args(params: dict[str, Any] | None = None, params_file: str | Path | None = None
             ) -> list[str]:
    """``--ros-args [--params-file f] -p name:=value ...`` (YAML spelling of the values)."""
    out = ['--ros-args']
    if params_file is not None:
        out += ['--params-file', str(params_file)]
    for name, value in (params or {}).items():
        out += ['-p', f'{name}:={yaml_value(value)}']
    return out


def yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(yaml_value(v) for v in value) + ']'
    return str(value)


class RosProbe:
    """An in-test rclpy node on the subprocesses' domain."""

    def __init__(self, env: dict[str, str], name: str = 'test_probe') -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list] = {}

    def close(self) -> None:
        try:
            self.executor.remove_node(self.node)
            self.node.destroy_node()
            self.executor.shutdown(timeout_sec=1.0)
        finally:
            rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> 'RosProbe':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ---------------------------------------------------------------- helpers
    def collect(self, topic: str, msg_type: type, qos: QoSProfile | int = 100,
                callback: Callable[[Any], None] | None = None) -> list:
        """Subscribe and append every message to ``self.messages[topic]`` (returned)."""
        store = self.messages.setdefault(topic, [])

        def on_msg(msg: Any) -> None:
            store.append(msg)
            if callback is not None:
                callback(msg)

        self.node.create_subscription(msg_type, topic, on_msg, qos)
        return store

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout: float,
                   what: str = 'condition', procs: Iterable[NodeProcess] = ()) -> None:
        """Spin until ``predicate()``; AssertionError (with the processes' stderr) on timeout.

        The predicate is checked every 10 ms of spinning, not after every callback: many are
        O(messages heard), and a probe checking them 1000s of times a second falls behind the
        nodes it watches. A process in ``procs`` that exits fails the wait only if the
        predicate is still false once what it sent before exiting has been taken.
        """
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                logs = '\n'.join(f'--- {p.name} stderr:\n{p.stderr()[-3000:]}' for p in procs)
                raise AssertionError(f'timed out after {timeout} s waiting for {what}\n{logs}')
            for p in procs:
                if p.poll() is not None:
                    self.spin_for(1.0)
                    if predicate():
                        return
                    raise AssertionError(f'{p.name} exited with {p.poll()} while waiting for '
                                         f'{what}:\n{p.stderr()[-3000:]}')
            batch_end = time.monotonic() + 0.01
            self.executor.spin_once(timeout_sec=0.02)
            while time.monotonic() < batch_end:
                self.executor.spin_once(timeout_sec=max(0.0, batch_end - time.monotonic()))

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topics(self, expected: dict[str, str], timeout: float,
                        procs: Iterable[NodeProcess] = ()) -> dict[str, list[str]]:
        """Wait until every ``topic: 'pkg/msg/Type'`` is visible in the graph."""
        def seen() -> bool:
            types = self.topic_types()
            return all(t in types.get(name, []) for name, t in expected.items())
        self.spin_until(seen, timeout, f'topics {sorted(expected)}', procs)
        return self.topic_types()


def reliable(depth: int = 100) -> QoSProfile:
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def stamp_ns(msg: Any) -> int:
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)
