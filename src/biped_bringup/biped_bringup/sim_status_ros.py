"""The running simulator seen from a tool: its latest ``/sim/status``, read in a thread.

``biped-walk`` prints its progress lines from here (the status' ``sim_time_s``), not from the
simulator's log. A context of its own on the walk's domain, one subscription, one executor
thread; nothing else of the process touches rclpy.
"""

from __future__ import annotations

import os
import threading
from typing import Mapping

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor

from biped_common import topics
from biped_common.dds import use_fastdds_profiles
from biped_common.qos_ros import STATUS_QOS

#: the environment a participant takes its discovery settings from (biped_common.dds)
_ENV_KEYS = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION')


class SimStatusWatch:
    """Latest ``/sim/status`` key values of the simulator on ROS domain ``domain``."""

    def __init__(self, domain: int, env: Mapping[str, str]) -> None:
        for key in _ENV_KEYS:
            if key in env:
                os.environ[key] = env[key]
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        use_fastdds_profiles()
        self._lock = threading.Lock()
        self._values: dict[str, str] = {}
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=domain)
        self._node = rclpy.create_node('biped_walk_status', context=self._context,
                                       enable_rosout=False, start_parameter_services=False)
        self._node.create_subscription(DiagnosticArray, topics.SIM_STATUS, self._on_status,
                                       STATUS_QOS)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._thread = threading.Thread(target=self._spin, name='sim_status', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self._context.ok():
                self._executor.spin_once(timeout_sec=0.2)
        except Exception:  # noqa: BLE001 -- shut down under the spin: just stop
            pass

    def _on_status(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'biped_sim':
                with self._lock:
                    self._values = {kv.key: kv.value for kv in status.values}

    @property
    def values(self) -> dict[str, str]:
        with self._lock:
            return dict(self._values)

    @property
    def sim_time_s(self) -> float | None:
        """Simulated time of the latest status [s]; None before the first."""
        text = self.values.get('sim_time_s')
        try:
            return float(text) if text is not None else None
        except ValueError:
            return None

    def close(self) -> None:
        self._context.try_shutdown()
        self._thread.join(timeout=2.0)
        try:
            self._node.destroy_node()
        except Exception:  # noqa: BLE001 -- the context is gone already
            pass
