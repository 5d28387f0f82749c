"""biped-walk: run the whole system (simulator, gait phase, controller, recorder) for one scenario.

Each node is a separate process on a private DDS domain (localhost only), so two walks on one
machine never hear each other. The simulator runs lockstep for ``--duration`` simulated seconds
and exits; the others are then stopped with SIGINT. The run is recorded to an MCAP bag
(``bags/<scenario>_<controller>_<time>/`` unless ``--bag`` says otherwise) together with a
``run.yaml`` describing it, and the metrics of ``biped-analyze`` are printed at the end.
However the run ends (a node or the recorder lost, a full disk, Ctrl-C), run.yaml is written
with its ``end``: the reason, the detail, and the command that recovers an incomplete bag.

Example::

    biped-walk --scenario flat --controller impedance --duration 12
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path
from typing import Any, Iterable, NoReturn

import yaml

from biped_common.cli import (
    EXIT_BAD_PARAMETER, EXIT_BROKEN_PIPE, EXIT_INCOMPLETE, EXIT_WRITE_FAILED, cpu_list,
    description, dir_location_error, finite_float, print_stdout, reserve_directory,
)
from biped_bringup.paths import config_dir
from biped_bringup.scenarios import SCENARIOS, get_scenario, scenario_params
from biped_common import topics
from biped_common.cpu_latency import CpuLatencyError, CpuLatencyRequest
from biped_common.dds import allocate_domain_id, isolated_env
from biped_impedance_controller.controller import MODES
from biped_sim.simulator import SimParams

NODE_EXECUTABLES = {
    'sim': ('biped_sim', 'biped_sim_node'),
    'gait_phase': ('biped_gait_phase', 'biped_gait_phase_node'),
    'controller': ('biped_impedance_controller', 'biped_impedance_controller_node'),
    'recorder': ('biped_bringup', 'biped-record'),
    'composed': ('biped_bringup', 'biped-system'),
}


def find_executable(key: str) -> str:
    """Path of a node executable: next to this Python (venv), on PATH, or in lib/<pkg>/."""
    package, name = NODE_EXECUTABLES[key]
    candidate = Path(sys.executable).parent / name
    if candidate.is_file():
        return str(candidate)
    found = shutil.which(name)
    if found:
        return found
    try:  # colcon install: ros2 run's layout
        from ament_index_python.packages import get_package_prefix
        candidate = Path(get_package_prefix(package)) / 'lib' / package / name
        if candidate.is_file():
            return str(candidate)
    except Exception:  # noqa: BLE001 -- package not in an ament index
        pass
    raise WalkError(f"executable '{name}' of package {package} not found; install the "
                    'workspace (make venv, or colcon build and source install/setup.bash)')


RECORDED_TOPICS = (
    topics.CLOCK, topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.FOOT_WRENCH['left'],
    topics.FOOT_WRENCH['right'], topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM,
    topics.GAIT_PHASE, topics.HEEL_STRIKE, topics.SIM_STATUS, topics.CONTROLLER_STATUS,
    topics.GAIT_PHASE_STATUS,
)


class WalkError(Exception):
    """A run could not be completed; the message is one line for the user.

    ``exit_code`` is biped-walk's: 2 for a usage error (a bad option or parameter value), 1
    for a run that failed. ``reason``: run.yaml's ``end.reason`` (:data:`END_REASONS`).
    """

    def __init__(self, message: str, exit_code: int = 1, reason: str = 'node_failed') -> None:
        super().__init__(message)
        self.exit_code = exit_code
        self.reason = reason


#: run.yaml ``end.reason``: what ended the walk
END_REASONS = {
    'completed': 'the simulator ran its duration',
    'interrupted': 'SIGINT or SIGTERM',
    'node_failed': 'a node of the loop exited or failed',
    'recorder_lost': 'the recorder exited before the end (killed, crashed)',
    'disk_full': 'the bag could not be written further: the disk is full',
    'write_failed': 'the bag could not be written further (a file size limit, an I/O error)',
    'timeout': 'the wall-clock limit (--timeout) ran out',
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='biped-walk', description=description(__doc__),
        epilog=f'Exit status: 0 a run whose bag is complete, {EXIT_INCOMPLETE} a run analysed '
               'from an incomplete bag (messages the recorder missed, a topic missing: one '
               'warning line each, as biped-analyze), 1 a failed run, 2 bad arguments.')
    p.add_argument('--scenario', default='flat', choices=sorted(SCENARIOS),
                   help='ground and gait (default flat)')
    p.add_argument('--controller', default='impedance', choices=MODES,
                   help='control mode (default impedance: the paper\'s modulated impedance)')
    p.add_argument('--duration', type=finite_float, default=12.0,
                   help='simulated seconds to run (default 12)')
    p.add_argument('--bag', type=Path, metavar='DIR',
                   help='bag directory to create (default bags/<scenario>_<controller>_<time>)')
    p.add_argument('--no-record', action='store_true', help='do not record a bag')
    p.add_argument('--compress', action='store_true',
                   help='zstd-compress the bag\'s MCAP chunks (about 5x smaller)')
    p.add_argument('--composed', action='store_true',
                   help='run simulator, gait phase and controller in one process (biped-system, '
                        'about 3x faster; same parameters and topics)')
    p.add_argument('--no-intra-process', dest='intra_process', action='store_false',
                   help='with --composed: pass the loop topics between the nodes over DDS '
                        'too, not directly (biped-system --no-intra-process)')
    p.add_argument('--sim-mode', default='lockstep', choices=('lockstep', 'realtime'),
                   help='simulator pacing (default lockstep: deterministic, as fast as possible)')
    p.add_argument('--low-latency', action='store_true',
                   help='keep idle cores polling while the walk runs (a CPU wake-up latency '
                        'bound of 0 us, Linux PM QoS; needs root): ~40 %% faster in 3 '
                        'processes on a VM; sets sim:cpu_latency_us:=0')
    p.add_argument('--cpus', type=cpu_list, metavar='LIST',
                   help='run every process of the walk on these CPUs only (e.g. 0 or 0,1; '
                        'inherited CPU affinity): to keep a run off cores used otherwise, or '
                        'one walk per core when walks run side by side (biped-sweep --pin); '
                        'a single walk is not faster on one core (docs/performance.md)')
    p.add_argument('--placement', choices=PLACEMENTS, default='auto',
                   help='CPUs of the 3-process layout: pair = simulator, controller and '
                        'recorder on one CPU (the latter two SCHED_BATCH), gait-phase node on '
                        'another (hand-overs on one CPU wake no other core: up to 25 %% '
                        'faster on a 2-core VM); none = the kernel places them; auto '
                        '(default) = pair when the walk may use exactly 2 CPUs and without '
                        '--low-latency, else none')
    p.add_argument('--loop-qos', choices=LOOP_QOS_CHOICES, default='best_effort',
                   help='reliability of the three nodes\' subscriptions to the loop topics '
                        '(their qos_reliability; the publishers stay reliable, the recorder: '
                        '--record-qos). '
                        'Default best_effort: every process of the walk runs on this host and '
                        'lockstep has one sample per topic in flight, so nothing can overflow, '
                        'and the reliability protocol (heartbeats, acknowledgements) cost 7-12 '
                        '%% of the speed in 3 processes; reliable: a lost sample is sent again, '
                        'the nodes\' own default (docs/performance.md)')
    p.add_argument('--record-qos', choices=RECORD_QOS_CHOICES, default=None,
                   help='reliability of the recorder\'s readers of the loop topics (biped-record '
                        '--reliability; latched status topics stay reliable). Default '
                        'reliable: a sample the recorder could not take in time is sent again. '
                        'best_effort: ~2 %% faster in 3 processes (5-18 %% before the Fast '
                        'DDS profile stopped a reliable reader from waking the writer\'s event '
                        'thread per sample), but a recorder starved for more than ~60 ms (walks '
                        'side by side, a loaded '
                        'machine) loses samples; they are counted and reported '
                        '(docs/performance.md)')
    p.add_argument('--timeout', type=finite_float, default=0.0,
                   help='wall-clock limit [s] (default 60 + 30 x duration)')
    p.add_argument('--json', action='store_true',
                   help='print the metrics as JSON (with --no-record: wall time and real-time '
                        'factor only)')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    p.add_argument('--set', action='append', default=[], metavar='NODE:PARAM:=VALUE',
                   help='extra parameter, e.g. controller:target_weight_fraction:=0.8')
    return p


def _yaml_scalar(item: str, text: str) -> Any:
    """The value of ``--set ...:=text`` as a ROS params file would read it."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        problem = str(getattr(exc, 'problem', None) or 'not YAML')
        raise WalkError(f'--set {item!r}: value {text!r} is not valid YAML ({problem})') from None
    if isinstance(value, dict):
        raise WalkError(f'--set {item!r}: value {text!r} is a mapping; set each parameter '
                        'on its own (NODE:GROUP.PARAM:=VALUE)')
    if text.lstrip()[:1] in ('"', "'"):
        return value      # quoted: a string, whatever it looks like
    return _yaml12_floats(value)


#: a float in YAML 1.2 (and rcl's parser): PyYAML's YAML 1.1 wants a dot, so 1e-3 was a string
_FLOAT_1_2 = re.compile(r'[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?')


def _yaml12_floats(value: Any) -> Any:
    """``value`` with the strings that rcl reads as doubles (``1e-3``) made floats."""
    if isinstance(value, list):
        return [_yaml12_floats(v) for v in value]
    if isinstance(value, str) and _FLOAT_1_2.fullmatch(value):
        return float(value)
    return value


#: the nodes of the lockstep loop: walk key (``--set`` prefix) -> node name, which is also
#: the name of its parameter file in config/ and of its section there
LOOP_NODES = {'sim': 'biped_sim', 'controller': 'biped_impedance_controller',
              'gait_phase': 'biped_gait_phase'}
#: ``--loop-qos`` choices: the nodes' ``qos_reliability`` values (biped_common.qos_ros, which
#: imports rclpy; this driver does not)
LOOP_QOS_CHOICES = ('best_effort', 'reliable')
#: ``--record-qos`` -> ``biped-record --reliability``
RECORD_QOS = {'best_effort': 'best_effort', 'reliable': 'auto'}
RECORD_QOS_CHOICES = tuple(RECORD_QOS)
#: ``--record-qos`` when not given: a best-effort recorder lost 21 % of a sweep cell's
#: messages while two walks ran side by side (docs/performance.md)
DEFAULT_RECORD_QOS = 'reliable'


def record_qos(args: argparse.Namespace) -> str:
    """The walk's ``--record-qos``, :data:`DEFAULT_RECORD_QOS` when not given."""
    return args.record_qos or DEFAULT_RECORD_QOS


def apply_sets(params: dict[str, Any], sets: list[str]) -> None:
    """Merge ``--set node:param:=value`` items into ``params`` (WalkError on bad syntax, or on
    a name that is a group in ``params`` where a value is set, or the other way round)."""
    for item in sets:
        try:
            node, rest = item.split(':', 1)
            name, value = rest.split(':=', 1)
        except ValueError:
            raise WalkError(f"--set {item!r}: expected NODE:PARAM:=VALUE") from None
        if node not in LOOP_NODES:
            raise WalkError(f"--set {item!r}: unknown node '{node}' (expected "
                            f"{', '.join(LOOP_NODES)})")
        *groups, leaf = name.split('.')
        if not all((*groups, leaf)):
            raise WalkError(f'--set {item!r}: empty name in {name!r}')
        block = params.setdefault(LOOP_NODES[node], {'ros__parameters': {}})['ros__parameters']
        for depth, g in enumerate(groups):
            block = block.setdefault(g, {})
            if not isinstance(block, dict):
                prefix = '.'.join(groups[:depth + 1])
                raise WalkError(f"--set {item!r}: '{prefix}' is a parameter, not a group")
        if isinstance(block.get(leaf), dict):
            raise WalkError(f"--set {item!r}: '{name}' is a group of parameters; set its "
                            f"members ({name}.<name>:=...)")
        block[leaf] = _yaml_scalar(item, value)


def _merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid on top, mappings merged key by key (as rcl merges params
    files), anything else replaced."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def walk_params(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario's parameter overrides with the ``--set`` items merged in (WalkError)."""
    params = scenario_params(get_scenario(args.scenario), args.controller, args.duration,
                             args.sim_mode)
    if args.low_latency:   # before the --set items: an explicit sim:cpu_latency_us wins
        params['biped_sim']['ros__parameters']['cpu_latency_us'] = 0
    for node in LOOP_NODES.values():   # before the --set items too
        params.setdefault(node, {}).setdefault('ros__parameters', {})['qos_reliability'] = (
            args.loop_qos)
    apply_sets(params, args.set)
    _follow_control_period(params)
    return params


def _follow_control_period(params: dict[str, Any]) -> None:
    """A ``--set`` of the simulator's ``dt`` or ``steps_per_control`` changes the control
    period; give the controller the same ``control_period_s`` unless it was set too (the
    controller checks the state stamps and stops on a mismatch)."""
    sim = params.get('biped_sim', {}).get('ros__parameters', {})
    ctl = params.setdefault('biped_impedance_controller',
                            {'ros__parameters': {}})['ros__parameters']
    if ('dt' not in sim and 'steps_per_control' not in sim) or 'control_period_s' in ctl:
        return
    dt, steps = sim.get('dt', SimParams.dt), sim.get('steps_per_control',
                                                     SimParams.steps_per_control)
    if isinstance(dt, (int, float)) and isinstance(steps, int) and not isinstance(steps, bool):
        ctl['control_period_s'] = float(dt) * steps   # (a bad type: the simulator says so)


def check_bag_location(bag: Path) -> None:
    """The bag directory can be created: it does not exist and its nearest existing ancestor
    takes a new directory. WalkError (a usage error) otherwise, before any process starts."""
    if bag.exists():
        raise WalkError(f'{bag} exists already; choose another --bag', exit_code=2)
    problem = dir_location_error('--bag', bag)
    if problem:
        raise WalkError(problem, exit_code=2)


def check_cpu_latency() -> None:
    """``--low-latency`` can be honoured: a bound can be requested (and is released at
    once; the simulator holds its own). WalkError (exit 2) naming the cause otherwise."""
    try:
        CpuLatencyRequest(0).release()
    except CpuLatencyError as exc:
        raise WalkError(f'--low-latency: {exc}', exit_code=2) from None


def default_bag(scenario: str, controller: str) -> Path:
    """Create (reserve) ``bags/<scenario>_<controller>_<time>`` in the working directory (as
    ``ros2 bag record`` names its bags there) and return it; a run started in the same
    second as another gets ``_2``, ``_3``, ... The directory is created with one
    ``os.mkdir`` (:func:`~biped_common.cli.reserve_directory`), so two walks started at the
    same moment get two names; the recorder takes the empty directory."""
    stamp = datetime.now().strftime('%Y%m%d_%H%M%S')
    return reserve_directory(Path('bags') / f'{scenario}_{controller}_{stamp}')


def reserve_bag(bag: Path) -> Path:
    """Create (reserve) the ``--bag`` directory; WalkError (exit 2) if it exists already."""
    try:
        return reserve_directory(bag, numbered=False)
    except FileExistsError:
        raise WalkError(f'{bag} exists already; choose another --bag', exit_code=2) from None
    except OSError as err:
        raise WalkError(f'--bag {bag}: cannot create it ({err.strerror or err})',
                        exit_code=2) from None


#: ``--placement`` choices
PLACEMENTS = ('auto', 'pair', 'none')
#: CPU slot of each process under ``--placement pair``: the simulator and the controller hand
#: the loop to each other and never compute at once, and the recorder takes their messages;
#: the gait-phase node works while the simulator is still publishing the state.
PAIR_SLOTS = {'sim': 0, 'controller': 0, 'recorder': 0, 'gait_phase': 1}
#: the processes that share the simulator's CPU run SCHED_BATCH under ``--placement pair``: a
#: batch thread that a message wakes does not preempt the running one, so the simulator
#: publishes its six state messages in one go and the controller (which needs all of them)
#: and the recorder run when it waits for the command. Recording: +14 % (docs/performance.md).
PAIR_BATCH = frozenset({'controller', 'recorder'})


def node_cpus(placement: str, allowed: Iterable[int], composed: bool,
              low_latency: bool) -> dict[str, frozenset[int]]:
    """CPUs of each process of a walk (empty: the kernel places them all).

    ``pair`` puts the :data:`PAIR_SLOTS` on the first two ``allowed`` CPUs (each process once
    it has started: :meth:`Walk._place`). On a VM a DDS message to a process sleeping on
    another CPU costs the sender an inter-processor interrupt (~50-90 us here), one on the
    same CPU does not. ``auto`` pairs when exactly two CPUs are allowed (a 2-core machine, or
    ``--cpus A,B``): with more, walks started side by side would all be paired onto the same
    two. With ``low_latency`` the idle cores poll and take wake-ups without an interrupt, and
    two CPUs working in parallel win (measured: docs/performance.md), so ``auto`` does not
    pair. One composed process is never split.
    """
    cpus = sorted(allowed)
    if composed or placement == 'none' or len(cpus) < 2:
        return {}
    if placement == 'auto' and (len(cpus) != 2 or low_latency):
        return {}
    return {key: frozenset({cpus[slot]}) for key, slot in PAIR_SLOTS.items()}


def set_process_affinity(pid: int, cpus: frozenset[int], batch: bool = False) -> None:
    """Run every thread of process ``pid`` on ``cpus``, and with ``batch`` as SCHED_BATCH
    (allowed without privileges; a thread the user gave another policy than SCHED_OTHER, a
    real-time one say, keeps it). Threads that end meanwhile are skipped; a thread started
    from an unmoved one during the first pass is moved by the second."""
    for _ in range(2):
        try:
            tids = os.listdir(f'/proc/{pid}/task')
        except OSError:
            return   # the process has ended
        for tid in tids:
            try:
                os.sched_setaffinity(int(tid), cpus)
                if batch and os.sched_getscheduler(int(tid)) == os.SCHED_OTHER:
                    os.sched_setscheduler(int(tid), os.SCHED_BATCH, os.sched_param(0))
            except OSError:   # ProcessLookupError included
                continue


class Walk:
    """Start, watch and stop the processes of one run."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.scenario = get_scenario(args.scenario)
        # reserved first: the bag directory exists (empty) from here on, see release_bag()
        self.bag = None if args.no_record else (
            reserve_bag(args.bag) if args.bag is not None
            else default_bag(args.scenario, args.controller))
        self.domain = allocate_domain_id()
        self.env = isolated_env(self.domain)  # (each process loads the Fast DDS profile)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.tmp = Path(tempfile.mkdtemp(prefix='biped_walk_'))
        #: the simulator's end-of-run summary (its ``summary_file``: biped_sim.supervisor)
        self.summary_path = self.tmp / 'sim_summary.json'
        allowed = os.sched_getaffinity(0) if hasattr(os, 'sched_getaffinity') else set()
        self.cpus = node_cpus(args.placement, allowed, args.composed, args.low_latency)
        self.placed: set[str] = set()   #: the processes moved to their CPUs so far

    # -------------------------------------------------------------- processes
    def _start(self, key: str, argv: list[str]) -> None:
        log = self.tmp / f'{key}.log'
        self.logs[key] = log
        with open(log, 'wb') as fh:
            self.procs[key] = subprocess.Popen(argv, env=self.env, stdout=fh,
                                               stderr=subprocess.STDOUT,
                                               start_new_session=True)

    def _place(self) -> None:
        """Move each process to its :attr:`cpus` once it has started (its first log line).

        Not at its start: the imports, the gait planning and the simulator's set-up would run
        one after another on one CPU, which made a 2 s walk ~2 s longer. Every thread is moved,
        the DDS threads the node created included.
        """
        for key, cpus in self.cpus.items():
            proc = self.procs.get(key)
            if key in self.placed or proc is None or proc.poll() is not None:
                continue
            try:
                started = self.logs[key].stat().st_size > 0
            except OSError:
                started = False
            if started:
                set_process_affinity(proc.pid, cpus, batch=key in PAIR_BATCH)
                self.placed.add(key)

    def _tail(self, key: str, lines: int = 5) -> str:
        try:
            text = self.logs[key].read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return ' | '.join(text[-lines:])

    def _params_file(self, node_yaml: str) -> Path:
        """``config/<node_yaml>`` with this run's overrides merged in, as one file.

        One file, not the shipped one plus an overrides file: rcl silently keeps the first
        file's value when a later file gives the same parameter another type
        (``--set sim:torque_limit:=abc`` ran on 150.0), where a single file's wrong type is
        the node's one-line error.
        """
        shipped = yaml.safe_load((config_dir() / node_yaml).read_text()) or {}
        merged = {node: _merged(block, self.params.get(node) or {})
                  for node, block in shipped.items()}
        if 'biped_sim' in merged:   # the run's summary as data, read back by sim_summary()
            merged['biped_sim'].setdefault('ros__parameters', {})['summary_file'] = \
                str(self.summary_path)
        path = self.tmp / node_yaml
        path.write_text(yaml.safe_dump(merged, sort_keys=False))
        return path

    def _node_argv(self, key: str) -> list[str]:
        return [find_executable(key), '--ros-args', '--params-file',
                str(self._params_file(f'{LOOP_NODES[key]}.yaml'))]

    def start(self) -> None:
        params = walk_params(self.args)
        self.params = params
        if self.bag is not None:
            # The simulator holds its first state until the recorder (2nd subscriber) listens.
            params['biped_sim']['ros__parameters']['min_subscribers'] = 2
            # ... and the first command / phase wait until the recorder is matched, too
            params.setdefault('biped_impedance_controller', {'ros__parameters': {}})[
                'ros__parameters']['min_command_readers'] = 2
            params.setdefault('biped_gait_phase', {'ros__parameters': {}})[
                'ros__parameters']['min_phase_readers'] = 2
        record_in_process = self.records_in_process(self.args.composed)
        if self.bag is not None and not record_in_process:
            self._start('recorder', [find_executable('recorder'), '--output', str(self.bag),
                                     '--topics', *RECORDED_TOPICS,
                                     '--stats', str(self.tmp / 'recorder_stats.json'),
                                     '--ready-file', str(self.tmp / 'recorder.ready'),
                                     '--reliability',
                                     RECORD_QOS[record_qos(self.args)]]
                        + (['--compress'] if self.args.compress else []))
        if self.args.composed:
            # One process, one executor; the key 'sim' keeps progress and exit handling. With
            # the loop handed over in the process, the recorder runs there too: it takes the
            # loop topics as they are published instead of being a remote DDS reader of each.
            files = [self._params_file(f'{name}.yaml') for name in LOOP_NODES.values()]
            self._start('sim', [find_executable('composed'),
                                *([] if self.args.intra_process else ['--no-intra-process']),
                                *(self.record_options() if record_in_process else []),
                                '--ros-args',
                                *(arg for f in files for arg in ('--params-file', str(f)))])
            return
        self._start('gait_phase', self._node_argv('gait_phase'))
        self._start('controller', self._node_argv('controller'))
        # The recorder subscribes to topics as they appear; give it the subscribers' head start.
        time.sleep(0.5)
        self._start('sim', self._node_argv('sim'))

    def records_in_process(self, composed: bool) -> bool:
        """Whether this walk's bag is recorded inside a composed process (``--composed``
        with the loop handed over in the process) rather than by a separate recorder."""
        return self.bag is not None and composed and self.args.intra_process

    def record_options(self) -> list[str]:
        """``biped-system`` options recording this walk's bag in the composed process."""
        return (['--record', str(self.bag), '--record-topics', *RECORDED_TOPICS,
                 '--record-stats', str(self.tmp / 'recorder_stats.json')]
                + (['--record-compress'] if self.args.compress else []))

    def wait(self) -> None:
        args = self.args
        limit = args.timeout if args.timeout > 0 else 60.0 + 30.0 * args.duration
        t0 = time.monotonic()
        last_print = t0
        sim = self.procs['sim']
        watch = None if args.quiet else self._status_watch()
        try:
            self._wait_loop(sim, t0, last_print, limit, watch)
        finally:
            if watch is not None:
                watch.close()
        self.wall_s = time.monotonic() - t0
        if sim.returncode != 0:
            self._raise_exited('sim', 'exited')

    def _status_watch(self) -> Any:
        """A reader of the simulator's ``/sim/status`` on this walk's domain (progress lines),
        or None if it cannot be made (then there are none)."""
        try:
            from biped_bringup.sim_status_ros import SimStatusWatch
            return SimStatusWatch(self.domain, self.env)
        except Exception as exc:  # noqa: BLE001 -- progress is optional, the walk is not
            print(f'biped-walk: warning: no progress lines ({exc})', file=sys.stderr)
            return None

    def _wait_loop(self, sim: subprocess.Popen, t0: float, last_print: float, limit: float,
                   watch: Any) -> None:
        args = self.args
        while sim.poll() is None:
            now = time.monotonic()
            if len(self.placed) < len(self.cpus.keys() & self.procs.keys()):
                self._place()
            for key, proc in self.procs.items():
                if key != 'sim' and proc.poll() is not None:
                    self._raise_exited(key, 'exited early')
            if now - t0 > limit:
                raise WalkError(f'the run did not finish within {limit:.0f} s wall '
                                f'(simulator log: {self._tail("sim", 2)})', reason='timeout')
            if watch is not None and now - last_print >= 2.0:
                last_print = now
                t_sim = watch.sim_time_s
                if t_sim is not None:
                    print(f'biped-walk: t_sim {t_sim:6.2f} / {args.duration:.2f} s, '
                          f'real-time factor {t_sim / (now - t0):.2f}', file=sys.stderr,
                          flush=True)
            time.sleep(0.1)

    def _raise_exited(self, key: str, how: str) -> NoReturn:
        """A node ended the run; a parameter it rejected (``--set``) is a usage error, a bag
        that could not be written (the recorder's, or biped-system's with its recorder) is
        named by the recorder's stats."""
        code = self.procs[key].returncode
        write_error = (self.recorder_stats() or {}).get('write_error')
        if write_error and (key == 'recorder' or code == EXIT_WRITE_FAILED):
            reason = 'disk_full' if write_error.get('disk_full') else 'write_failed'
            raise WalkError(f"recording failed: {write_error.get('message')}", reason=reason)
        if key == 'recorder':
            raise WalkError(f'recorder {how} with code {code}: {self._tail(key, 2)}',
                            reason='recorder_lost')
        if code == EXIT_BAD_PARAMETER:
            # the node's own line; biped-system (composed) adds its summary line after it
            lines = [x.strip() for x in self._tail(key, 3).split(' | ')]
            bad = [x for x in lines if x.startswith('error: parameter ')]
            if bad:
                who = 'biped-system' if self.args.composed else key
                raise WalkError(f"{who}: {bad[-1][len('error: '):]}", exit_code=2)
        name = 'simulator' if key == 'sim' else key
        raise WalkError(f'{name} {how} with code {code}: {self._tail(key)}')

    def stop(self) -> None:
        order = ['sim', 'controller', 'gait_phase', 'recorder']
        for key in order:
            proc = self.procs.get(key)
            if proc is None or proc.poll() is not None:
                continue
            sig = signal.SIGINT
            if key == 'recorder':
                time.sleep(0.3)  # let the last messages of the run reach the recorder
                sig = signal.SIGTERM
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                continue
            try:
                # a node waits up to ACK_WAIT_S for a lagging recorder to take the run's end, the
                # recorder up to its drain bound (10 s) for the last messages to arrive
                proc.wait(timeout=25.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def remove_logs(self) -> None:
        """Delete the run's temporary directory (node logs, overrides, recorder stats)."""
        shutil.rmtree(self.tmp, ignore_errors=True)

    def recorder_stats(self) -> dict[str, Any] | None:
        path = self.tmp / 'recorder_stats.json'
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return None

    def sim_summary(self) -> dict[str, Any] | None:
        """The simulator's end-of-run summary (``summary_file``, biped_sim.supervisor.RunSummary
        as a dict); None if the run ended without one (interrupted, crashed)."""
        try:
            return json.loads(self.summary_path.read_text())
        except (OSError, ValueError):
            return None

    def realtime_summary(self) -> dict[str, Any] | None:
        """The simulator's deadline counters of a realtime run (:func:`realtime_summary`);
        None in lockstep or without a summary."""
        if self.args.sim_mode != 'realtime':
            return None
        summary = self.sim_summary()
        return realtime_summary(summary) if summary is not None else None

    def release_bag(self) -> None:
        """Remove the reserved bag directory if nothing was recorded into it."""
        if self.bag is not None:
            try:
                self.bag.rmdir()   # only if empty
            except OSError:
                pass

    def recover_command(self) -> str | None:
        """The command that rebuilds this walk's bag, None if it is a valid one (after
        :meth:`stop`). On a full disk the rebuilt bag goes elsewhere (``--output``)."""
        if self.bag is None or not any(self.bag.glob('*.mcap')):
            return None
        from biped_bag.bagio import BagError, open_bag
        try:
            open_bag(self.bag, require_messages=False)
            return None
        except BagError:
            pass
        write_error = (self.recorder_stats() or {}).get('write_error') or {}
        return write_error.get('recover') or f'biped-bag-recover {self.bag}'

    def write_run_yaml(self, end: dict[str, Any] | None = None) -> str | None:
        """Write ``run.yaml`` beside the bag (what the run was, ``end``: why it ended and the
        recovery command if the bag needs one); a reserved directory that got no bag is
        removed instead. The one-line reason it could not be written, else None."""
        if self.bag is None or not self.bag.is_dir():
            return None
        if not any(self.bag.iterdir()):
            self.release_bag()   # nothing was recorded (a node failed to start)
            return None
        info = {'scenario': self.args.scenario, 'controller': self.args.controller,
                'recorder': self.recorder_stats(),
                'duration_s': self.args.duration, 'sim_mode': self.args.sim_mode,
                'composed': bool(self.args.composed),
                'cpus': sorted(self.args.cpus) if self.args.cpus else None,
                'node_cpus': {k: sorted(self.cpus[k]) for k in sorted(self.placed)} or None,
                'wall_s': round(getattr(self, 'wall_s', 0.0), 3), 'ros_domain_id': self.domain,
                'realtime': self.realtime_summary(),
                'end': end or {'reason': 'completed', 'detail': None,
                               'recover': self.recover_command()},
                'parameters': getattr(self, 'params', None)}
        try:
            (self.bag / 'run.yaml').write_text(yaml.safe_dump(info, sort_keys=False))
        except OSError as err:
            return f'run.yaml could not be written ({err.strerror or err})'
        return None

    def end_run(self, reason: str, detail: str | None) -> str:
        """After :meth:`stop`: write run.yaml with how the run ended; the text to add to the
        error line (where run.yaml is, how to recover the bag)."""
        recover = self.recover_command()
        problem = self.write_run_yaml({'reason': reason, 'detail': detail, 'recover': recover})
        parts = [problem] if problem else []
        if self.bag is not None and (self.bag / 'run.yaml').is_file() and not problem:
            parts.append(f'run.yaml written in {self.bag}')
        if recover:
            parts.append(f'recover the bag with: {recover}')
        return ''.join(f'; {p}' for p in parts)


def realtime_summary(summary: dict[str, Any]) -> dict[str, Any] | None:
    """The deadline counters of a realtime simulator's run summary (its ``summary_file``):
    ``steps``, ``missed_deadlines`` (steps that went without the answer to their state),
    ``missed_deadline_percent`` (to 0.1 %), ``held_steps`` (of those, steps on the last command
    held) and ``overruns`` (times the simulator fell more than its catch-up bound behind the
    wall clock and restarted its pacing). None for a lockstep summary."""
    if summary.get('mode') != 'realtime' or summary.get('missed_deadlines') is None:
        return None
    return {'steps': int(summary['steps']),
            'missed_deadlines': int(summary['missed_deadlines']),
            'missed_deadline_percent': round(float(summary['missed_deadline_percent']), 1),
            'held_steps': int(summary['held_steps']), 'overruns': int(summary['overruns'])}


#: what ``biped-walk --json`` adds for a realtime run
REALTIME_JSON_KEYS = ('missed_deadlines', 'missed_deadline_percent', 'held_steps', 'overruns')


def realtime_line(summary: dict[str, Any], composed: bool) -> str:
    """The terminal's line on a realtime run's deadlines."""
    line = (f"biped-walk: realtime: {summary['missed_deadlines']} of {summary['steps']} steps "
            f"missed their deadline ({summary['missed_deadline_percent']:.1f} %; "
            f"{summary['held_steps']} on the last command held), overruns "
            f"{summary['overruns']}")
    if summary['missed_deadlines'] and not composed:
        line += ('. The loop in one process (--composed) is about twice as fast as in 3 '
                 '(docs/performance.md)')
    return line


def recorder_missed(stats: dict[str, Any] | None) -> int | None:
    """Messages the recorder did not get (None: no stats). Per topic the larger of the two
    counts: a best-effort reader's loss shows in both, a queue overflow only in the sequence
    numbers, a loss on a topic with two publishers only in DDS's."""
    if stats is None:
        return None
    lost = stats.get('lost_reported_by_dds') or {}
    missed = stats.get('missed_by_sequence') or {}
    return sum(max(lost.get(t, 0), missed.get(t, 0)) for t in set(lost) | set(missed))


def lost_warning(stats: dict[str, Any] | None) -> str | None:
    """One line on the messages the recorder did not get (None if it got every one): those
    DDS reported lost, and those the publishers' sequence numbers show missing."""
    parts = []
    for key, what in (('lost_reported_by_dds', 'DDS reports {} lost'),
                      ('missed_by_sequence', 'the sequence numbers show {} missed')):
        counts = (stats or {}).get(key) or {}
        if counts:
            each = ', '.join(f'{topic} {n}' for topic, n in sorted(counts.items()))
            parts.append(f'{what.format(sum(counts.values()))} ({each})')
    if not parts:
        return None
    return ('biped-walk: warning: the recorder did not get every message: ' + '; '.join(parts)
            + '. The bag misses them')


def _interrupt(signum: int, _frame: Any) -> NoReturn:
    # the first SIGINT or SIGTERM stops the run; a second one (Ctrl-C plus a sweep's SIGTERM)
    # must not cut the nodes' shutdown short
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    raise KeyboardInterrupt(signum)


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``biped-walk``; SIGINT and SIGTERM stop the nodes, write
    run.yaml and exit 130 / 143."""
    args = build_parser().parse_args(argv)
    if not (0.0 < args.duration <= 3600.0):
        print(f'biped-walk: error: --duration {args.duration}: must be in (0, 3600] s',
              file=sys.stderr)
        return 2
    if args.timeout < 0:
        print(f'biped-walk: error: --timeout {args.timeout}: must be >= 0 (0: 60 + 30 x '
              'duration)', file=sys.stderr)
        return 2
    if not args.intra_process and not args.composed:
        print('biped-walk: error: --no-intra-process needs --composed', file=sys.stderr)
        return 2
    if args.no_record and (args.bag is not None or args.compress or args.record_qos):
        given = ('--bag' if args.bag is not None else '--compress' if args.compress
                 else '--record-qos')
        print(f'biped-walk: error: {given} has no effect with --no-record', file=sys.stderr)
        return 2
    try:   # usage errors, before anything starts
        walk_params(args)
        if args.bag is not None:
            check_bag_location(args.bag)
        if args.low_latency:
            check_cpu_latency()
    except WalkError as exc:
        print(f'biped-walk: error: {exc}', file=sys.stderr)
        return 2
    if args.cpus:
        os.sched_setaffinity(0, args.cpus)   # before any process starts: they all inherit it
    # SIGTERM (kill, timeout, a sweep being stopped) stops the nodes as Ctrl-C does: they run in
    # sessions of their own and would otherwise outlive biped-walk.
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args)
    except KeyboardInterrupt as exc:   # once the nodes are stopped (the analysis): just exit
        return 128 + (exc.args[0] if exc.args else signal.SIGINT)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run(args: argparse.Namespace) -> int:
    walk = None
    try:
        walk = Walk(args)
        walk.start()
        walk.wait()
    except WalkError as exc:
        # a failed run keeps its node logs for the user; a usage error has nothing to show
        logs = f' (node logs: {walk.tmp})' if walk is not None and exc.exit_code == 1 else ''
        ending = ''
        if walk is not None:
            walk.stop()
            if exc.exit_code == 1:
                ending = walk.end_run(exc.reason, str(exc))
            else:
                walk.release_bag()
                walk.remove_logs()
        print(f'biped-walk: error: {exc}{ending}{logs}', file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        signum = exc.args[0] if exc.args else signal.SIGINT
        name = signal.Signals(signum).name
        print(f'biped-walk: interrupted ({name}), stopping the nodes', file=sys.stderr)
        if walk is not None:
            walk.stop()
            ending = walk.end_run('interrupted', name)
            if walk.recover_command():
                print(f'biped-walk: the bag is incomplete{ending}', file=sys.stderr)
            walk.remove_logs()
        return 128 + signum
    walk.stop()
    write_error = (walk.recorder_stats() or {}).get('write_error')
    if write_error:   # the bag's end (its last chunk, summary, metadata) could not be written
        reason = 'disk_full' if write_error.get('disk_full') else 'write_failed'
        detail = f"recording failed: {write_error.get('message')}"
        print(f'biped-walk: error: {detail}{walk.end_run(reason, detail)}', file=sys.stderr)
        walk.remove_logs()
        return 1
    walk.write_run_yaml()
    stats = walk.recorder_stats() if walk.bag is not None else None
    warning = lost_warning(stats)
    realtime = walk.realtime_summary()
    walk.remove_logs()
    if warning:
        print(warning, file=sys.stderr)
    if realtime is not None:
        print(realtime_line(realtime, args.composed), file=sys.stderr)
    # a realtime run's JSON carries its deadline counters
    deadlines = {key: realtime[key] for key in REALTIME_JSON_KEYS} if realtime else {}
    if walk.bag is None:
        # without a bag there are no gait metrics, only the run's own figures
        if args.json:
            print(json.dumps({'bag': None, 'scenario': args.scenario,
                              'controller': args.controller, 'duration_s': args.duration,
                              'wall_s': round(walk.wall_s, 2),
                              'real_time_factor': round(args.duration / walk.wall_s, 3),
                              **deadlines}, indent=2))
        else:
            print(f'biped-walk: done in {walk.wall_s:.1f} s wall (not recorded)')
        return 0
    from biped_analysis.analyze import analyze_bag, format_table
    from biped_bag.bagio import BagError
    try:
        metrics = analyze_bag(walk.bag)
    except BagError as exc:
        print(f'biped-walk: error: the run finished but its bag is unreadable: {exc}',
              file=sys.stderr)
        return 1
    metrics['wall_s'] = round(walk.wall_s, 2)
    metrics['real_time_factor'] = round(args.duration / walk.wall_s, 3)
    metrics['recorder_missed'] = recorder_missed(stats)
    metrics.update(deadlines)
    for line in metrics['warnings']:   # the bag is incomplete: what cannot be known, and why
        print(f'biped-walk: warning: {line}', file=sys.stderr)
    text = (json.dumps(metrics, indent=2) if args.json
            else f'{format_table(metrics)}\nbag: {walk.bag}')
    if not print_stdout(text):
        return EXIT_BROKEN_PIPE
    return 0 if metrics['complete'] else EXIT_INCOMPLETE


if __name__ == '__main__':
    raise SystemExit(main())
