"""The default bag name is a reservation: concurrent walks in one directory get distinct bags.

Two walks started at the same moment used to pick the same ``_2`` suffix (chosen before the
directory existed), and one of them stopped with "exists already".
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from pathlib import Path

import pytest

from biped_common.cli import reserve_directory


def _reserve_in_process(base: str, start: multiprocessing.Event, out: multiprocessing.Queue
                        ) -> None:
    start.wait()
    out.put(str(reserve_directory(Path(base))))


def test_threads_reserving_one_name_at_once_get_distinct_directories(tmp_path):
    base = tmp_path / 'bags' / 'flat_impedance_20260101_000000'
    barrier = threading.Barrier(16)
    got: list[Path] = []

    def reserve() -> None:
        barrier.wait()
        got.append(reserve_directory(base))

    threads = [threading.Thread(target=reserve) for _ in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(got)) == 16
    assert {p.name for p in got} == {base.name} | {f'{base.name}_{n}' for n in range(2, 17)}
    assert all(p.is_dir() and not any(p.iterdir()) for p in got)


def test_processes_reserving_one_name_at_once_get_distinct_directories(tmp_path):
    base = tmp_path / 'run'
    ctx = multiprocessing.get_context('fork')
    start, out = ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=_reserve_in_process, args=(str(base), start, out))
             for _ in range(8)]
    for p in procs:
        p.start()
    start.set()
    names = [out.get(timeout=30) for _ in procs]
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    assert len(set(names)) == 8 and all(Path(n).is_dir() for n in names)


def test_without_numbering_a_taken_name_is_refused(tmp_path):
    reserve_directory(tmp_path / 'b', numbered=False)
    with pytest.raises(FileExistsError):
        reserve_directory(tmp_path / 'b', numbered=False)
    (tmp_path / 'f').write_text('a file, not a bag')
    assert reserve_directory(tmp_path / 'f') == tmp_path / 'f_2'


def test_recorder_and_walk_take_a_reserved_empty_directory_only(tmp_path):
    from biped_bag.recorder import build_parser, check_args
    from biped_bringup.walk import WalkError, reserve_bag
    reserved = reserve_directory(tmp_path / 'bag')
    args = build_parser().parse_args(['--output', str(reserved)])
    assert check_args(args, reserved) is None
    (reserved / 'bag.mcap').write_bytes(b'')
    assert 'exists already' in check_args(args, reserved)
    with pytest.raises(WalkError, match='exists already') as err:
        reserve_bag(reserved)
    assert err.value.exit_code == 2


def test_walks_in_the_same_second_get_distinct_default_bags(tmp_path, monkeypatch):
    from biped_bringup.walk import default_bag
    monkeypatch.chdir(tmp_path)
    bags = [default_bag('flat', 'impedance') for _ in range(3)]
    assert len(set(bags)) == 3 and all(b.is_dir() for b in bags)
    assert os.path.commonpath(bags) == 'bags'
