"""biped-bag-recover in place scans a damaged file once: the check that finds it damaged hands
its scan to the recovery, which gives the same bag as a recovery that scans afresh."""

from __future__ import annotations

import shutil

from damaged_bags import REF, read_reference, rewrite, zero_chunk_and_recover

from biped_bag import bag_recover
from biped_bag.bagio import read_raw

CT = REF.parent / 'flat_computed_torque'


def test_main_scans_once_and_recovers_as_a_fresh_scan(tmp_path, monkeypatch):
    bag = rewrite(read_reference(CT), tmp_path / 'bag', ref=CT)
    shutil.copytree(bag, tmp_path / 'fresh')
    calls = []
    scan = bag_recover.scan_mcap
    monkeypatch.setattr(bag_recover, 'scan_mcap', lambda f: calls.append(f) or scan(f))
    zero_chunk_and_recover(bag, 1.0)          # main: the check, then the recovery
    assert len(calls) == 1
    monkeypatch.undo()
    fresh = tmp_path / 'fresh'
    mcap = fresh / 'fresh.mcap'
    (fresh / 'bag.mcap').rename(mcap)
    damaged = bag / 'bag.mcap.damaged'
    mcap.write_bytes(damaged.read_bytes())
    bag_recover.recover(fresh)                # scans afresh
    assert list(read_raw(bag)) == list(read_raw(fresh))
