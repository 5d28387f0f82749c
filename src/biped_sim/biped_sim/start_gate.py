"""When the simulator publishes its first state: every reader there, and settled. No rclpy.

The node counts the readers in the graph (every state topic, ``/joint_commands``,
``/gait_phase`` and ``/clock``: :meth:`biped_sim.sim_node.SimNode._subscribers_ready`);
this gate adds the time. A reader matched on the writer's side is not yet matched on the
reader's, and a reliable writer keeps no sample for a reader it matches later, so the first
state waits ``settle_s`` after the readers were first all seen.
"""

from __future__ import annotations

from dataclasses import dataclass

#: between "every reader is there" and the first state [s]
START_SETTLE_S = 0.5


@dataclass
class StartGate:
    """The start-up gate of ``min_subscribers`` readers per topic.

    Attributes
    ----------
    need : int
        Readers each state topic must have (``min_subscribers``); 0 or less: no gate.
    settle_s : float
        Wall time the readers must have been there before the gate opens [s].
    since_s : float or None
        Wall time the readers were first all seen [s]; None: not yet.
    said_waiting : bool
        The wait was announced (once, the first time the gate stayed shut).
    """

    need: int
    settle_s: float = START_SETTLE_S
    since_s: float | None = None
    said_waiting: bool = False

    def open(self, readers_there: bool, now_s: float) -> bool:
        """Whether the first state may go out at wall time ``now_s`` [s], given whether the
        readers are all there now."""
        if not readers_there:
            return False
        self.since_s = self.since_s or now_s
        return now_s - self.since_s >= self.settle_s

    def announce_wait(self) -> bool:
        """True the first time it is asked (the node says once what it is waiting for)."""
        first, self.said_waiting = not self.said_waiting, True
        return first
