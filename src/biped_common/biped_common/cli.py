"""Command-line helpers shared by the biped-* tools (no ROS import)."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
from pathlib import Path


#: exit code of a tool or node given invalid parameters (docs/interfaces.md)
EXIT_BAD_PARAMETER = 2
EXIT_BROKEN_PIPE = 141   #: 128 + SIGPIPE, what a C tool killed by the closed pipe returns
#: exit code of a recorder (biped-record, biped-system --record) whose bag could not be written
#: to the end (a full disk, a file size limit): the bag holds what was written before, for
#: biped-bag-recover (docs/faults.md)
EXIT_WRITE_FAILED = 3


def print_stdout(text: str) -> bool:
    """``print(text)``; False if the reader of stdout went away (``biped-analyze --json |
    head``), which then ends quietly: stdout is pointed at /dev/null so that Python's own
    flush at exit does not print a ``BrokenPipeError`` traceback either."""
    try:
        print(text, flush=True)
        return True
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return False


def description(doc: str | None) -> str:
    """A tool's ``--help`` description: the first paragraph of its module docstring, on one
    line, without reST markup (a first line alone cut some sentences in half)."""
    first = (doc or '').strip().split('\n\n', 1)[0]
    return ' '.join(first.replace('``', '').split())


def finite_float(text: str) -> float:
    """argparse ``type`` for a float option: a finite number, else the usual one-line usage
    error (``biped-play: error: argument --rate: 'nan' is not a finite number``, exit 2).

    ``float()`` alone accepts ``nan`` and ``inf``, which pass every ``<=`` range check and then
    loop forever, sleep for ever or raise deep inside (seen: ``--duration nan`` recorded for
    ever, ``--start nan`` raised a traceback).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def cpu_list(text: str) -> frozenset[int]:
    """argparse ``type`` for a CPU list (``0``, ``0,1``, ``0-3``): the CPUs, each one this
    process may run on (``os.sched_getaffinity``), else a usage error naming the bad one."""
    allowed = os.sched_getaffinity(0)
    cpus: set[int] = set()
    for part in text.split(','):
        lo, sep, hi = part.strip().partition('-')
        try:
            first, last = int(lo), int(hi if sep else lo)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'{text!r} is not a CPU list (e.g. 0 or 0,1 or 0-3)') from None
        if first < 0 or last < first:
            raise argparse.ArgumentTypeError(f'{text!r}: bad CPU range {part.strip()!r}')
        missing = [c for c in (first, last) if c not in allowed] or sorted(
            set(range(first, last + 1)) - allowed)   # (bounded now: last is a real CPU)
        if missing:
            raise argparse.ArgumentTypeError(
                f'{text!r}: CPU {missing[0]} is not available to this process (available: '
                f'{",".join(map(str, sorted(allowed)))})')
        cpus.update(range(first, last + 1))
    return frozenset(cpus)


#: Largest queue depth rclpy's ``QoSProfile`` accepts (its pybind binding takes a C ``int``;
#: 2**31 raised "incompatible constructor arguments" only once ROS had started).
QOS_DEPTH_MAX = 2**31 - 1
#: Longest timer period / wait a tool accepts [s]: one day. rclpy timers take int64 ns and
#: ``time.sleep`` a time_t, so 1e12 s raised deep inside (after the bag was created); nothing
#: sensible waits longer than this.
MAX_WAIT_S = 86400.0
#: Shortest timer period accepted [s]: below a millisecond a timer would busy the executor.
MIN_PERIOD_S = 1e-3


def range_error(option: str, value: float, low: float, high: float) -> str | None:
    """One-line reason ``value`` of ``option`` is outside ``[low, high]``, else None."""
    if low <= value <= high:
        return None

    def text(bound: float) -> str:   # an int bound in full (2147483647, not 2.14748e+09)
        return str(bound) if isinstance(bound, int) else f'{bound:g}'
    return f'{option} {value}: must be in [{text(low)}, {text(high)}]'


def regex(text: str) -> str:
    """argparse ``type`` for a regular expression: ``text`` unchanged if it compiles.

    Compiled here so that a bad pattern is a usage error naming it, not an ``re.error``
    traceback once the node runs. The text (not the pattern) is returned: ``''`` keeps its
    meaning "no pattern" for the caller.
    """
    try:
        re.compile(text)
    except re.error as err:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a valid regular expression ({err})') from None
    return text


def topic_name(text: str) -> str:
    """argparse ``type`` for a topic name: fully qualified (a relative name is taken in the
    root namespace, as the graph reports it), else a usage error naming it.

    An empty or malformed name was accepted and then silently matched no topic.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f'{text!r} is not a topic name (empty)')
    name = text if text.startswith('/') else '/' + text
    # imported here: this module stays free of ROS imports for the tools' --help
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name
    try:
        validate_full_topic_name(name)
    except InvalidTopicNameException as err:
        reason = str(err).splitlines()[0].removeprefix('Invalid topic name: ').rstrip(':')
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a valid topic name ({reason})') from None
    return name


def _oserror_text(err: OSError) -> str:
    return err.strerror or str(err)


def file_location_error(option: str, path: Path) -> str | None:
    """Why a file cannot be written at ``path`` (one line naming ``option``), else None.

    Probed by creating (and removing) a temporary file beside it, since ``os.access`` says
    yes to root everywhere (``/proc``). The probe has another name than ``path``: a watcher of
    ``path`` (a ready file) must not see it appear early.
    """
    if path.is_dir():
        return f'{option} {path}: is a directory'
    parent = path.parent
    if not parent.is_dir():
        return f'{option} {path}: no directory {parent}'
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f'.{path.name}.')
    except OSError as err:
        return f'{option} {path}: cannot write in {parent} ({_oserror_text(err)})'
    os.close(fd)
    os.unlink(probe)
    if path.exists() and not os.access(path, os.W_OK):
        return f'{option} {path}: not writable'
    return None


def dir_location_error(option: str, path: Path) -> str | None:
    """Why directory ``path`` (and missing parents) cannot be created, else None; probed
    with a temporary directory in its nearest existing ancestor (see above)."""
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f'{option} {path}: {ancestor} is not a directory'
    try:
        os.rmdir(tempfile.mkdtemp(dir=ancestor, prefix='.probe.'))
    except OSError as err:
        return f'{option} {path}: cannot create a directory in {ancestor} ({_oserror_text(err)})'
    return None


def reserve_directory(base: Path, *, numbered: bool = True, limit: int = 10_000) -> Path:
    """Create directory ``base`` (its missing parents too) and return it: a reservation.

    ``os.mkdir`` creates the directory or fails if it exists, atomically, so two processes
    that pick one name at the same moment never both get it. With ``numbered``, a taken
    ``base`` is followed by ``base_2``, ``base_3``, ... (the first one this call creates);
    without, ``FileExistsError``. Other ``OSError``s (no permission, a full disk) pass
    through.
    """
    base.parent.mkdir(parents=True, exist_ok=True)
    for n in range(1, limit + 1):
        path = base if n == 1 else base.with_name(f'{base.name}_{n}')
        try:
            os.mkdir(path)
            return path
        except FileExistsError:
            if not numbered:
                raise
    raise FileExistsError(f'{base}: {limit} numbered directories exist already')
