"""ament_flake8 rules (99 columns) over the whole code base."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_flake8_clean():
    proc = subprocess.run(
        [sys.executable, '-m', 'flake8', '--max-line-length', '99',
         '--exclude', 'build,install,log,.venv', 'src', 'tests', 'benchmarks'],
        cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:]
