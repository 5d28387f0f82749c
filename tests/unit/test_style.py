"""ament_flake8 rules (99 columns) over the whole code base."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_flake8_clean():
    # -j auto (flake8's default, stated): one checker process per core. --extend-exclude keeps
    # flake8's own excludes (.git, __pycache__, *.egg); only src, tests and benchmarks are read
    # (~180 files, 1.5 MB: ~6 CPU s, nearly all pycodestyle and pyflakes on real code).
    proc = subprocess.run(
        [sys.executable, '-m', 'flake8', '--max-line-length', '99', '-j', 'auto',
         '--extend-exclude', 'build,install,log,.venv,.hypothesis,*.egg-info',
         'src', 'tests', 'benchmarks'],
        cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:]
