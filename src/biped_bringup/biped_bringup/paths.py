"""Where the shipped configuration lives: ament share directory, else the source tree."""

from __future__ import annotations

from pathlib import Path


def config_dir() -> Path:
    """Directory holding ``biped_sim.yaml``, ``biped_gait_phase.yaml``, ... .

    A colcon install ships ``config/`` in ``share/biped_bringup``; a venv with an editable install
    reads the workspace's ``config/`` next to ``src/``.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('biped_bringup')) / 'config'
        if (share / 'biped_sim.yaml').is_file():
            return share
    except Exception:  # noqa: BLE001 -- no ament index (plain venv): fall back to the tree
        pass
    return Path(__file__).resolve().parents[3] / 'config'


#: the environment variable Fast DDS 2.x reads its XML profiles from
FASTDDS_PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def fastdds_profiles() -> Path:
    """The system's Fast DDS profile (``config/fastdds_profiles.xml``: reliable writers'
    heartbeat period; the file says why)."""
    return config_dir() / 'fastdds_profiles.xml'


def with_fastdds_profiles(env: dict[str, str]) -> dict[str, str]:
    """``env`` with :func:`fastdds_profiles` as Fast DDS's profile file, unless one is set."""
    if not env.get(FASTDDS_PROFILES_ENV) and fastdds_profiles().is_file():
        env = {**env, FASTDDS_PROFILES_ENV: str(fastdds_profiles())}
    return env


def workspace_root() -> Path:
    """The workspace (``bags/`` is created there by default)."""
    return Path(__file__).resolve().parents[3]
