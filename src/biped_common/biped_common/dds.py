"""DDS set-up without a ROS import: a free ROS_DOMAIN_ID per system run, localhost-only
discovery, and the system's Fast DDS profile."""

from __future__ import annotations

import fcntl
import os
import random
import re
import tempfile
from pathlib import Path
from typing import MutableMapping

#: Fast DDS maps a domain to UDP ports 7400 + 250 * id; ids above 232 overflow the port range.
MAX_DOMAIN_ID = 232
# Machine-wide like the domain ids themselves: not under $TMPDIR, which differs between
# processes that would then reserve the same id.
_LOCK_DIR = os.path.join('/tmp' if os.path.isdir('/tmp') else tempfile.gettempdir(),
                         'biped_dds_domains')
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


#: the environment variable Fast DDS 2.x reads its XML profiles from
FASTDDS_PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
#: the file Fast DDS loads from the working directory when that variable is not set
FASTDDS_CWD_PROFILES = 'DEFAULT_FASTRTPS_PROFILES.xml'


def fastdds_profiles() -> Path:
    """The system's Fast DDS profile, shipped inside this package (reliable writers' heartbeat
    period and nack suppression, participants' announcement period; the file says why)."""
    return Path(__file__).with_name('fastdds_profiles.xml')


def fastdds_profiles_without(element: str) -> str:
    """The text of :func:`fastdds_profiles` with every ``<element>...</element>`` removed: the
    profile as it would be without one of its settings, to measure or test what it does."""
    return re.sub(rf'\s*<{element}>.*?</{element}>', '', fastdds_profiles().read_text(),
                  flags=re.DOTALL)


def with_fastdds_profiles(env: dict[str, str], cwd: str | None = None) -> dict[str, str]:
    """``env`` with :func:`fastdds_profiles` as Fast DDS's profile file, unless the user chose
    one: ``FASTRTPS_DEFAULT_PROFILES_FILE`` set, or a ``DEFAULT_FASTRTPS_PROFILES.xml`` in the
    working directory ``cwd`` (default: this process'), which Fast DDS would load instead."""
    if env.get(FASTDDS_PROFILES_ENV):
        return env
    if os.path.isfile(os.path.join(os.getcwd() if cwd is None else cwd, FASTDDS_CWD_PROFILES)):
        return env
    return {**env, FASTDDS_PROFILES_ENV: str(fastdds_profiles())}


def use_fastdds_profiles(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Make this process load the system's profile (:func:`with_fastdds_profiles`); call it
    before ``rclpy.init``, when Fast DDS reads the variable. Returns the path if it was set
    here, ``None`` if the user's choice stands."""
    env = with_fastdds_profiles(dict(environ))
    if env.get(FASTDDS_PROFILES_ENV) == environ.get(FASTDDS_PROFILES_ENV):
        return None
    environ[FASTDDS_PROFILES_ENV] = env[FASTDDS_PROFILES_ENV]
    return env[FASTDDS_PROFILES_ENV]
