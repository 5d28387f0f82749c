"""The result store of a sweep: ``results.jsonl`` in the sweep directory, one JSON row per
finished cell, appended and fsynced as each cell ends (a crash or a kill loses no finished
cell). ``--resume`` reads it back to skip the cells it holds. No rclpy import.

A row: ``key`` (the cell's stable id, :func:`biped_bringup.sweep_spec.cell_key`), ``cell``
(directory name), ``axes``, ``overrides``, ``scenario``, ``duration_s``, ``backend``, ``seed``,
``code_version``, ``metrics`` (``biped-analyze``'s keys; null if the cell failed), ``error``
('' if none), and the timing fields ``wall_s``, ``finished_at``, ``worker``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

from biped_bringup.sweep_cell import TIMING_FIELDS

STORE_NAME = 'results.jsonl'


def _clean(value: Any) -> Any:
    """JSON-safe: numpy scalars and arrays as Python numbers and lists, NaN and inf as null
    (strict JSON has neither)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, 'tolist'):
        return _clean(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class ResultStore:
    """Append-only JSON-lines file of cell rows."""

    def __init__(self, directory: Path) -> None:
        self.path = Path(directory) / STORE_NAME

    def rows(self) -> list[dict[str, Any]]:
        """Every complete row, in the order written (a torn last line, from a kill in the
        middle of a write, is skipped: that cell counts as not finished)."""
        if not self.path.exists():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if isinstance(row, dict) and 'key' in row:
                out.append(row)
        return out

    def finished(self) -> dict[str, dict[str, Any]]:
        """key -> the latest row of that cell."""
        return {r['key']: r for r in self.rows()}

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and fsync it before returning."""
        line = json.dumps(_clean(row), sort_keys=True, allow_nan=False) + '\n'
        with open(self.path, 'a') as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())


def comparable(rows: Iterable[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """key -> row without its timing fields (and the metrics' wall time and real-time
    factor): what two runs of the same sweep must agree on."""
    out = {}
    for r in rows:
        r = {k: v for k, v in r.items() if k not in TIMING_FIELDS}
        if isinstance(r.get('metrics'), dict):
            r['metrics'] = {k: v for k, v in r['metrics'].items()
                            if k not in ('wall_s', 'real_time_factor', 'bag')}
        out[r['key']] = r
    return out
