"""The real controller node, losing or delaying some of its commands: fault injection, tests only.

``python tests/lossy_controller.py [--drop-fraction F] [--delay-fraction F] [--delay-s S]
[--seed N] --ros-args ...`` runs :class:`ControllerNode` (same name, parameters and topics)
with its :meth:`~ControllerNode.send_command` wrapped: a fraction of the computed commands is
not published, another fraction is published ``--delay-s`` wall seconds late (to exercise the
simulator's realtime missed-deadline and stale-command handling). ``/controller/status`` gains
``dropped_for_test`` and ``delayed_for_test``. Production code has no fault injection.
"""

from __future__ import annotations

import argparse
import random
import sys
import time

import numpy as np
from rclpy.clock import Clock, ClockType

from biped_common.main_ros import run_node
from biped_impedance_controller.controller_node import ControllerNode
from biped_impedance_controller.supervisor import ControllerStatus


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='lossy_controller', description=__doc__.splitlines()[0])
    p.add_argument('--drop-fraction', type=float, default=0.0,
                   help='fraction of the computed commands not published')
    p.add_argument('--delay-fraction', type=float, default=0.0,
                   help='fraction of the computed commands published --delay-s late')
    p.add_argument('--delay-s', type=float, default=0.01, help='wall-time delay [s]')
    p.add_argument('--seed', type=int, default=1, help='random seed of both choices')
    return p


class LossyControllerNode(ControllerNode):
    """:class:`ControllerNode` whose commands are dropped or delayed at random."""

    def __init__(self, options: argparse.Namespace) -> None:
        super().__init__()
        self.options = options
        self._rng = random.Random(options.seed)
        self.dropped_for_test = 0
        self.delayed_for_test = 0
        self._delayed: list[tuple[float, int, np.ndarray]] = []   # (wall due, stamp, torque)
        self.create_timer(0.001, self._release_delayed,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def send_command(self, stamp: int, tau: np.ndarray) -> None:
        o = self.options
        if o.drop_fraction > 0.0 and self._rng.random() < o.drop_fraction:
            self.dropped_for_test += 1
            return
        if o.delay_fraction > 0.0 and self._rng.random() < o.delay_fraction:
            self.delayed_for_test += 1
            self._delayed.append((time.monotonic() + o.delay_s, stamp, tau))
            return
        super().send_command(stamp, tau)

    def _release_delayed(self) -> None:
        now = time.monotonic()
        due = [d for d in self._delayed if d[0] <= now]
        if due:
            self._delayed = [d for d in self._delayed if d[0] > now]
            for _, stamp, tau in due:
                super().send_command(stamp, tau)

    def status(self, stamp: int) -> ControllerStatus:
        s = super().status(stamp)
        values = {**s.values, 'dropped_for_test': self.dropped_for_test,
                  'delayed_for_test': self.delayed_for_test}
        return ControllerStatus(s.stamp_ns, s.level, s.message, values)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    options = build_parser().parse_args(argv[1:cut])
    return run_node(lambda: LossyControllerNode(options), [argv[0], *argv[cut:]])


if __name__ == '__main__':
    raise SystemExit(main())
