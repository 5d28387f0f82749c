"""biped-sweep: a tiny real sweep (2 ros cells in parallel) and what reached the simulator."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biped_bag.bagio import read_messages
from biped_common import topics
from biped_common.conversions import foot_contact_arrays, stamp_to_ns
from ros_helpers import patient_sets

VENV_BIN = Path(sys.executable).parent


def _standing_compression(bag: Path) -> float:
    """Mean pad compression of the four points while standing (t in [0.2, 0.4] s) [m]."""
    values = []
    for _topic, _t, msg in read_messages(bag, [topics.FOOT_CONTACTS]):
        t = stamp_to_ns(msg.header.stamp) * 1e-9
        if 0.2 <= t <= 0.4:
            values.append(foot_contact_arrays(msg)[0])
    return float(np.mean(values))


def test_tiny_sweep_runs_two_cells_in_parallel_and_summarizes(tmp_path):
    out = tmp_path / 'sweep'
    argv = [str(VENV_BIN / 'biped-sweep'), '--controllers', 'impedance', '--backend', 'ros',
            '--pad-k-v', '20000', '40000', '--duration', '1.6', '--workers', '2',
            '--out', str(out), '--quiet', *patient_sets()]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=300,
                         stdin=subprocess.DEVNULL)
    assert res.returncode == 0, res.stderr[-2000:] + res.stdout[-1000:]
    summary = json.loads((out / 'sweep.json').read_text())
    assert summary['workers'] == 2 and len(summary['cells']) == 2
    with open(out / 'summary.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert [r['pad_k_v'] for r in rows] == ['20000.0', '40000.0']
    for r in rows:
        assert r['success'] == 'True' and r['error'] == ''
        assert int(r['steps']) >= 1 and float(r['peak_force_n']) > 50.0
        assert float(r['clipped_fraction']) == 0.0      # from biped-analyze's metrics
        assert r['recorder_missed'] == '0'              # a complete bag
    assert (out / 'sweep.png').stat().st_size > 10_000
    assert '| impedance |' in (out / 'summary.md').read_text()
    # the stiffness reached the simulator: doubling k_v halves the static compression
    soft, stiff = (_standing_compression(out / 'cells' / c['cell'] / 'bag')
                   for c in summary['cells'])
    assert stiff / soft == pytest.approx(0.5, rel=0.05)
