"""A bag whose disk fills up: one line saying what it holds, the complete chunks kept, the file
cut back to the last one, and biped-bag-recover rebuilding it elsewhere.

The fault is made at the file layer, in-process: the storage file's write (``os.write`` of
whole chunks) writes part of the data and then raises ENOSPC once a byte budget is used up,
as a full disk does. Where the test may mount a filesystem (root), a 256 KiB tmpfs gives the
real ENOSPC too. The process-level case (biped-walk's recorder under a file size limit) is
tests/system/test_walk_recording_lost.py.
"""

from __future__ import annotations

import errno
import os
import subprocess
from pathlib import Path

import pytest

from biped_bag import bag_recover, bagio

from test_bagio import clock, joint_state, RELIABLE

TICKS = 3000


def _record(bag: Path, ticks: int = TICKS) -> tuple[bagio.BagWriter, bagio.BagWriteError | None]:
    """What the recorder writes: /clock and /joint_states each tick, 4 KiB chunks."""
    writer = bagio.BagWriter(bag, chunk_bytes=4096)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [RELIABLE])
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [RELIABLE])
    try:
        for k in range(ticks):
            writer.write('/clock', (k + 1) * 1_000_000, clock(k))
            writer.write('/joint_states', (k + 1) * 1_000_000, joint_state(k))
        writer.close()
    except bagio.BagWriteError as err:
        return writer, err
    return writer, None


def _disk_with(monkeypatch: pytest.MonkeyPatch, budget: int) -> None:
    """Storage files get ``budget`` bytes, then a partial write and ENOSPC."""
    real = bagio._WholeWriteFile.write

    def write(self: bagio._WholeWriteFile, data: bytes) -> int:
        room = budget - self.pos
        if len(data) > room:
            if room > 0:
                real(self, memoryview(data)[:room])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, data)

    monkeypatch.setattr(bagio._WholeWriteFile, 'write', write)


def test_disk_full_keeps_the_complete_chunks_and_says_what_the_bag_holds(tmp_path, monkeypatch,
                                                                         capsys):
    complete_bag = tmp_path / 'complete'
    assert _record(complete_bag)[1] is None
    complete = list(bagio.read_raw(complete_bag))

    _disk_with(monkeypatch, 100_000)
    bag = tmp_path / 'full'
    writer, err = _record(bag)
    assert err is not None and err.disk_full and err.errno == errno.ENOSPC
    line = str(err)
    assert '\n' not in line
    end_s = err.end_ns * 1e-9
    assert line == f'disk full after t = {end_s:.3f} s; the bag holds 0.001..{end_s:.3f} s'
    # cut back to the end of the last complete chunk, no summary, no metadata.yaml
    mcap = bag / 'full.mcap'
    assert mcap.stat().st_size <= 100_000
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(bagio.BagWriteError):   # later writes are refused, not lost silently
        writer.write('/clock', 10**12, clock(0))
    assert writer.close() == writer.counts   # what the complete chunks hold

    monkeypatch.undo()
    out = tmp_path / 'elsewhere'
    assert bag_recover.main([str(bag), '--output', str(out)]) == 0
    assert 'no record cut off' in capsys.readouterr().out   # cut back at a chunk's end
    recovered = list(bagio.read_raw(out))
    assert recovered == complete[:len(recovered)]          # the first part of the recording
    assert recovered[-1][1] == err.end_ns                  # up to X, exactly
    assert sum(writer.counts.values()) == len(recovered)
    assert 0 < len(recovered) < len(complete)


def test_disk_full_before_the_first_chunk(tmp_path, monkeypatch):
    _disk_with(monkeypatch, 600)   # the header fits, the first chunk does not
    _writer, err = _record(tmp_path / 'b', ticks=100)
    assert str(err) == 'disk full before the first chunk was written; the bag holds no message'


def test_other_write_errors_are_named(tmp_path, monkeypatch):
    def write(self: bagio._WholeWriteFile, data: bytes) -> int:
        if self.pos > 50_000:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        self.pos += len(data)
        return len(data)

    monkeypatch.setattr(bagio._WholeWriteFile, 'write', write)
    _writer, err = _record(tmp_path / 'b')
    assert not err.disk_full
    assert str(err).startswith('write failed (Input/output error) after t = ')


def _mount_tmpfs(where: Path, size: str) -> bool:
    if os.geteuid() != 0:
        return False
    where.mkdir()
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(where)],
                          capture_output=True)
    return done.returncode == 0


def test_a_real_full_tmpfs(tmp_path, capsys):
    disk = tmp_path / 'small'
    if not _mount_tmpfs(disk, '256k'):
        pytest.skip('cannot mount a tmpfs here (needs root and mount rights)')
    try:
        _writer, err = _record(disk / 'bag', ticks=20_000)
        assert err is not None and err.disk_full and str(err).startswith('disk full after t = ')
        # in place the rebuilt bag does not fit either: one line, suggesting --output
        assert bag_recover.main([str(disk / 'bag')]) == 1
        line = capsys.readouterr().err
        assert line.count('\n') == 1 and '--output' in line, line
        assert sorted(p.name for p in disk.iterdir()) == ['bag']   # nothing left behind
        out = tmp_path / 'rebuilt'
        assert bag_recover.main([str(disk / 'bag'), '--output', str(out)]) == 0
        assert bagio.open_bag(out).end_ns == err.end_ns
    finally:
        subprocess.run(['umount', str(disk)], check=False)
