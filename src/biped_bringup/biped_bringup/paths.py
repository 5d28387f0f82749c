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
