"""Test-wide set-up: every test run gets its own DDS domain and localhost-only discovery."""

from __future__ import annotations

import gc
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# the support modules (ros_helpers, walk_helpers, traffic) and the test modules that others
# import helpers from, whichever folder pytest collects first
for _folder in ('system', 'unit', ''):
    sys.path.insert(0, str(REPO / 'tests' / _folder))

from biped_common.dds import (allocate_domain_id, isolated_env,  # noqa: E402
                              use_fastdds_profiles)

# In-process rclpy (tests that create nodes themselves) must be isolated too, before any init,
# and use the system's Fast DDS profile as the nodes do.
_SESSION_DOMAIN = allocate_domain_id()
os.environ.update(isolated_env(_SESSION_DOMAIN))
use_fastdds_profiles()


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line('markers', 'unit: pure, in-process test (tests/unit/)')
    config.addinivalue_line('markers', 'system: starts processes over DDS (tests/system/)')


def pytest_collection_finish(session: pytest.Session) -> None:
    """Freeze what collection imported (numpy, scipy, matplotlib, rclpy, the project) out of
    the cyclic collector's sight: it lives as long as the process, and every full collection
    during the tests traced it again (a third of the collector's time over tests/unit)."""
    gc.collect()
    gc.freeze()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark each test by its folder, so that ``-m unit`` / ``-m system`` select the kinds."""
    for item in items:
        kind = Path(str(item.fspath)).parent.name
        if kind in ('unit', 'system'):
            item.add_marker(getattr(pytest.mark, kind))


@pytest.fixture
def ros_domain() -> int:
    """A fresh domain id for one test's processes (released when the test session ends)."""
    return allocate_domain_id()


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for subprocesses of one test: own domain, localhost-only discovery."""
    return isolated_env(ros_domain)


@pytest.fixture
def repo_root() -> Path:
    return REPO


@pytest.fixture
def config_dir() -> Path:
    return REPO / 'config'
