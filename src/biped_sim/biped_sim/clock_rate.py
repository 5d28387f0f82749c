"""Which states go out with a ``/clock`` sample: the simulator's ``clock_period``.

gazebo_ros publishes ``/clock`` at its ``publish_rate`` (10 Hz by default), not at every physics
update. Here no loop node reads ``/clock`` (they take simulation time from the state stamps), so
its samples serve observers only: a recorder, a visualiser, a node on ``use_sim_time``; and each
sample costs the simulator one more DDS write and wakes every one of them.
"""

from __future__ import annotations


class ClockSchedule:
    """Decides per published state whether ``/clock`` goes with it.

    Parameters
    ----------
    period_ns : int
        ``clock_period`` [ns] of simulated time; 0 = every state.
    final_ns : int or None
        Stamp of the last state of the run [ns] (``duration``), always with a ``/clock`` so
        that observers see the end time; None = unlimited run.
    """

    def __init__(self, period_ns: int, final_ns: int | None = None) -> None:
        if period_ns < 0:
            raise ValueError(f'clock period {period_ns} ns is negative')
        self.period_ns = period_ns
        self.final_ns = final_ns
        self.last_ns = -1   # stamp of the latest /clock [ns], -1 before the first

    def due(self, ns: int) -> bool:
        """Whether the state stamped ``ns`` [ns] goes out with a ``/clock`` (then noted).

        Due: the first state at or after each multiple of the period (state 0 included), the
        final state, and a state re-published (state 0 at start-up) as often as it goes out.
        """
        period = self.period_ns
        due = (period == 0 or ns == self.last_ns or ns == self.final_ns
               or ns // period > self.last_ns // period)
        if due:
            self.last_ns = ns
        return due
