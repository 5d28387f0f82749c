"""Pure closed-loop runs that several unit test modules check, run once per test process.

Each run is deterministic, so one run serves every test of it; the tests only read the
returned ``(log, controller)``. The modules that use a run put their tests in the run's xdist
group (``make test-fast`` runs ``--dist loadgroup``), so that one worker runs it once.
"""

from __future__ import annotations

import functools

import pytest

from biped_bringup.core_loop import run_core_loop
from biped_bringup.scenarios import get_scenario

#: the xdist group of the tests that share :func:`flat_computed_torque_3s`
FLAT_CT_GROUP = pytest.mark.xdist_group('flat_computed_torque_3s')


@functools.lru_cache(maxsize=None)
def flat_computed_torque_3s():
    """The computed-torque baseline on flat ground for 3 s: one strike, the fall at ~1.6 s."""
    return run_core_loop(get_scenario('flat'), 'computed_torque', 3.0)
