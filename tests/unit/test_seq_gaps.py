"""Samples the recorder never got, from publication sequence numbers (biped_bag.seq_gaps)."""

from __future__ import annotations

from biped_bag.seq_gaps import SequenceGaps


def feed(gaps: SequenceGaps, topic: str, seqs: list[int | None], single: bool = True) -> None:
    for seq in seqs:
        gaps.observe(topic, seq, single)


def test_consecutive_numbers_miss_nothing_and_the_first_one_is_the_baseline():
    gaps = SequenceGaps()
    feed(gaps, '/a', [57, 58, 59, 60])   # matched late: 1..56 were before the reader
    assert gaps.missed == {}


def test_a_forward_jump_counts_the_samples_in_between_per_topic():
    gaps = SequenceGaps()
    feed(gaps, '/a', [1, 2, 5, 6, 10])
    feed(gaps, '/b', [1, 3])
    assert gaps.missed == {'/a': 2 + 3, '/b': 1}


def test_a_restarted_writer_starts_again():
    gaps = SequenceGaps()
    feed(gaps, '/a', [1, 2, 3, 900, 1, 2, 3])   # 3 -> 900 missed 896; 900 -> 1: a new writer
    assert gaps.missed == {'/a': 896}


def test_two_writers_or_no_numbers_count_nothing():
    gaps = SequenceGaps()
    feed(gaps, '/a', [1, 7, 2, 8, 3], single=False)
    feed(gaps, '/b', [None, None])
    feed(gaps, '/a', [20, 21])           # one writer again: a fresh baseline
    assert gaps.missed == {}
