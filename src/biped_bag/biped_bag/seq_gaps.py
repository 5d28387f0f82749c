"""Samples a recorder never got, from the writers' publication sequence numbers.

A DDS writer numbers its samples 1, 2, 3, ... and every sample a reader takes carries that
number (rmw ``publication_sequence_number``). A forward jump is samples this reader did not get
after it matched: lost in transport (which a best-effort reader also hears of as a DDS
``message_lost`` event) or dropped from its own keep-last queue because it took them too late,
which no DDS event reports. A jump back is a new writer (a restarted node): counting starts
again. With more than one writer on a topic the numbers interleave and say nothing, so a
topic is only counted while it has exactly one writer.
"""

from __future__ import annotations


class SequenceGaps:
    """Per topic: the last publication sequence number taken and the samples missed."""

    def __init__(self) -> None:
        self._last: dict[str, int] = {}
        self.missed: dict[str, int] = {}

    def observe(self, topic: str, seq: int | None, single_writer: bool) -> None:
        """Note the sample numbered ``seq`` (None: the rmw gives no number) on ``topic``."""
        if seq is None or not single_writer:
            self._last.pop(topic, None)   # no baseline across another writer's samples
            return
        last = self._last.get(topic)
        if last is not None and seq > last + 1:
            self.missed[topic] = self.missed.get(topic, 0) + seq - last - 1
        self._last[topic] = seq
