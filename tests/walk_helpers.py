"""A biped-walk run inside a test: started, waited for until its loop runs, always stopped."""

from __future__ import annotations

import contextlib
import threading
import time
from typing import Iterator

from biped_bringup import walk
from biped_bringup.sim_status_ros import SimStatusWatch


@contextlib.contextmanager
def started_walk(argv: list[str]) -> Iterator[walk.Walk]:
    """Start ``biped-walk argv`` (its Walk, in this process, waited for in a thread) and yield
    it at once; stop it and remove its logs afterwards."""
    w = walk.Walk(walk.build_parser().parse_args(argv))

    def wait() -> None:   # returns when the simulator exits
        try:
            w.wait()
        except walk.WalkError:
            pass   # stopped by the test
    waiting = threading.Thread(target=wait, daemon=True)
    try:
        w.start()
        waiting.start()
        yield w
    finally:
        w.stop()
        waiting.join(30.0)
        w.remove_logs()


@contextlib.contextmanager
def running_walk(argv: list[str], sim_s: float = 1.0,
                 timeout_s: float = 60.0) -> Iterator[walk.Walk]:
    """:func:`started_walk`, yielded once the simulator's ``/sim/status`` says ``sim_s``
    simulated seconds (every node up and matched)."""
    with started_walk(argv) as w:
        watch = SimStatusWatch(w.domain, w.env)
        try:
            t_end = time.monotonic() + timeout_s
            while (watch.sim_time_s or 0.0) < sim_s:
                assert time.monotonic() < t_end, 'the walk did not start'
                assert all(p.poll() is None for p in w.procs.values()), 'a node exited'
                time.sleep(0.1)
        finally:
            watch.close()
        yield w
