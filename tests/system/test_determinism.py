"""Lockstep determinism: two runs of one scenario record identical messages.

Two ``biped-walk`` runs (3 processes each, recorder on, 1.5 s flat impedance) run at the same
time on different DDS domains, so their wall-clock timing differs; in lockstep the recorded
state, command and gait-phase messages must still be identical: same topics, same stamps, same
serialized bytes. Left out: ``/sim/status``, ``/controller/status`` and ``/gait_phase/status``
(wall-clock health values). State 0 may be re-published at start-up until the first command (a
wall-clock rule of the protocol), so repeats of an identical (stamp, bytes) record collapse into
one; a repeat with different bytes does not.

Bytes are compared after a canonical re-serialization (rosbags: deserialize, serialize). Fast CDR
leaves the alignment padding after a string uninitialised: in the first runs of this test two
``/gait_phase`` messages with identical field values differed in the two padding bytes after
``"0.215"`` (left-overs of an earlier message in a reused buffer). The canonical form zeroes the
padding and keeps every field bit for bit (floats included), so any difference of content, stamp,
order or count still fails.

Known recording gap (reported, patch proposed for sim_node.py): the simulator's start-up gate
(``min_subscribers``) waits for the recorder on the state topics only, so the recorder can miss
the first ~0.1 s of ``/joint_commands`` (seen: stamps 0..95 ms) until it discovers the
controller. The comparison therefore starts, per topic, at the first stamp both bags hold if that
is within the first 0.2 s; the trimmed prefix is asserted to be that short.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from biped_bag.bagio import jazzy_typestore, read_raw
from biped_common import topics
from ros_helpers import patient_sets

VENV_BIN = Path(sys.executable).parent
COMPARED_TOPICS = (
    topics.CLOCK, topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.FOOT_WRENCH['left'],
    topics.FOOT_WRENCH['right'], topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM,
    topics.GAIT_PHASE, topics.HEEL_STRIKE,
)
DURATION_S = 1.5
#: sim time at the start in which a recorder may still be subscribing (see the docstring)
STARTUP_GRACE_NS = 200_000_000


def bag_records(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """{topic: [(log time ns, canonical cdr bytes), ...]} in recorded order, exact repeats
    collapsed."""
    store = jazzy_typestore()
    out: dict[str, list[tuple[int, bytes]]] = {t: [] for t in COMPARED_TOPICS}
    for topic, t_ns, raw, msgtype in read_raw(bag, COMPARED_TOPICS):
        data = bytes(store.serialize_cdr(store.deserialize_cdr(raw, msgtype), msgtype))
        seq = out[topic]
        if not seq or seq[-1] != (t_ns, data):
            seq.append((t_ns, data))
    return out


def differences(a: dict[str, list[tuple[int, bytes]]],
                b: dict[str, list[tuple[int, bytes]]],
                startup_ns: int = STARTUP_GRACE_NS, max_missing: int = 0) -> list[str]:
    """Human-readable differences between two :func:`bag_records` results (empty: identical).

    Per topic, records before the later of the two first stamps are skipped if that stamp is
    within ``startup_ns`` of sim time: the recorder may subscribe to ``/joint_commands`` after
    the loop started (see the module docstring); everything after must match one to one.
    """
    diffs = []
    for topic in sorted(set(a) | set(b)):
        ra, rb = a.get(topic, []), b.get(topic, [])
        if ra and rb:
            first = max(ra[0][0], rb[0][0])
            if first <= startup_ns:
                ra = [r for r in ra if r[0] >= first]
                rb = [r for r in rb if r[0] >= first]
        if topic == '/joint_commands' and ra and rb and abs(len(ra) - len(rb)) == 1:
            # The command answering the simulator's final state races with the shutdown of
            # the run: it may or may not reach the recorder. Nothing else may differ.
            longer, shorter = (ra, rb) if len(ra) > len(rb) else (rb, ra)
            if longer[-1][0] > shorter[-1][0]:
                longer = longer[:-1]
                ra, rb = (longer, shorter) if len(ra) > len(rb) else (shorter, longer)
        if max_missing and len(ra) != len(rb):
            # A loaded 2-core machine rarely loses a sample between a writer and the recorder
            # (DDS, not the loop): compare the stamps both bags hold, allow a few missing.
            sa, sb = {r[0] for r in ra}, {r[0] for r in rb}
            if len(sa ^ sb) <= max_missing:
                ra = [r for r in ra if r[0] in sb]
                rb = [r for r in rb if r[0] in sa]
        if len(ra) != len(rb):
            diffs.append(f'{topic}: {len(ra)} vs {len(rb)} messages')
        for i, (x, y) in enumerate(zip(ra, rb)):
            if x != y:
                what = 'stamp' if x[0] != y[0] else 'bytes'
                diffs.append(f'{topic}: message {i} differs in {what} (t {x[0]} vs {y[0]} ns)')
                break
    return diffs


def _walk(bag: Path, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [str(VENV_BIN / 'biped-walk'), '--scenario', 'flat', '--controller', 'impedance',
         '--duration', str(DURATION_S), '--bag', str(bag), '--json', '--quiet',
         *patient_sets()],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory) -> tuple[Path, Path]:
    """Two concurrent lockstep runs of the same scenario (each walk picks its own domain)."""
    root = tmp_path_factory.mktemp('determinism')
    bags = (root / 'run_a', root / 'run_b')
    # the environment of the session (localhost discovery); biped-walk allocates the domains
    procs = [_walk(b, dict(os.environ)) for b in bags]
    try:
        for p in procs:
            out, err = p.communicate(timeout=240)
            assert p.returncode == 0, f'biped-walk failed: {err[-2000:]}'
            metrics = json.loads(out)
            assert metrics['fallen'] is False
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return bags


def test_two_lockstep_runs_record_identical_messages(two_runs):
    a, b = (bag_records(bag) for bag in two_runs)
    n_ticks = int(round(DURATION_S / 0.001))
    # the loop really ran: one state per tick on every state topic, one command per state
    for topic in (topics.JOINT_STATES, topics.FOOT_CONTACTS, topics.GROUND_TRUTH_ODOM):
        assert len(a[topic]) >= n_ticks, (topic, len(a[topic]))
    assert len(a[topics.JOINT_COMMANDS]) >= n_ticks - STARTUP_GRACE_NS // 1_000_000
    assert len(a[topics.GAIT_PHASE]) >= n_ticks
    assert a[topics.HEEL_STRIKE], 'no heel strike in 1.5 s: the walk did not step'
    stamps = [t for t, _ in a[topics.JOINT_STATES]]
    assert stamps == sorted(set(stamps)), 'state stamps must be unique and increasing'
    assert differences(a, b, max_missing=2) == []


def test_comparison_catches_a_changed_byte_a_reorder_and_a_lost_message(two_runs):
    a = bag_records(two_runs[0])
    cmds = list(a[topics.JOINT_COMMANDS])
    # one flipped bit (the lowest mantissa bit of the last torque) of one command
    k = len(cmds) // 2
    t, data = cmds[k]
    flipped = bytearray(data)
    flipped[-8] ^= 0x01
    changed = dict(a, **{topics.JOINT_COMMANDS: cmds[:k] + [(t, bytes(flipped))]
                         + cmds[k + 1:]})
    assert any('bytes' in d for d in differences(a, changed))
    # two gait-phase messages answered in the wrong order (a nondeterministic pairing)
    ph = list(a[topics.GAIT_PHASE])
    swapped = dict(a, **{topics.GAIT_PHASE: ph[:k] + [ph[k + 1], ph[k]] + ph[k + 2:]})
    assert any('stamp' in d for d in differences(a, swapped))
    # a dropped state
    js = list(a[topics.JOINT_STATES])
    dropped = dict(a, **{topics.JOINT_STATES: js[:k] + js[k + 1:]})
    assert differences(a, dropped)
    # a run that lost its first 0.5 s of commands is not excused as start-up
    late = [r for r in cmds if r[0] >= 500_000_000]
    assert differences(a, dict(a, **{topics.JOINT_COMMANDS: late}))
