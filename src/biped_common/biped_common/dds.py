"""DDS isolation: a free ROS_DOMAIN_ID per system run, localhost-only discovery (no ROS import)."""

from __future__ import annotations

import fcntl
import os
import random
import tempfile

#: Fast DDS maps a domain to UDP ports 7400 + 250 * id; ids above 232 overflow the port range.
MAX_DOMAIN_ID = 232
_LOCK_DIR = os.path.join(tempfile.gettempdir(), 'biped_dds_domains')
_held: dict[int, int] = {}


def allocate_domain_id(low: int = 1, high: int = MAX_DOMAIN_ID) -> int:
    """Reserve a ROS domain id no other process of this machine holds, for this process' life.

    The reservation is an ``flock`` on ``/tmp/biped_dds_domains/<id>.lock``: it is released when
    the process exits (even by SIGKILL), so a crashed run never leaks a domain.
    """
    os.makedirs(_LOCK_DIR, exist_ok=True)
    candidates = list(range(low, high + 1))
    random.shuffle(candidates)
    for domain in candidates:
        if domain in _held:
            continue
        fd = os.open(os.path.join(_LOCK_DIR, f'{domain}.lock'), os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held[domain] = fd
        return domain
    raise RuntimeError(f'no free ROS domain id in [{low}, {high}]')


def release_domain_id(domain: int) -> None:
    """Give back a domain reserved by :func:`allocate_domain_id`."""
    fd = _held.pop(domain, None)
    if fd is not None:
        os.close(fd)


def isolated_env(domain: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for child processes on ``domain`` with localhost-only discovery."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; conflicts with the range above
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    return env
