"""The marker node's parameters: each one's default, range and description. No rclpy.

``PARAM_SPECS`` come from the pure dataclass :class:`~biped_analysis.markers.MarkerParams` with
the ranges and descriptions of the table here, as every node's ``*_params.py``;
:mod:`biped_common.params_ros` declares them.
"""

from __future__ import annotations

from typing import Any

from biped_analysis.markers import MarkerParams
from biped_common.params import build_dataclass, specs_for_dataclass

NODE_NAME = 'biped_markers'

PARAM_TABLE: dict[str, dict[str, Any]] = {
    'publish_every': dict(description='publish one MarkerArray per this many states',
                          low=1, high=100000),
    'force_scale_m_per_n': dict(description='arrow length per newton of pad force [m/N]',
                                low=1.0e-6, high=1.0),
    'leg_offset_y_m': dict(description='lateral drawing offset of each leg [m]',
                           low=0.0, high=0.99),
    'line_width_m': dict(description='width of the link lines [m]', low=1.0e-4, high=1.0),
    'ground_x_min_m': dict(description='ground drawn from this x [m]', low=-1.0e3, high=1.0e3),
    'ground_x_max_m': dict(description='ground drawn up to this x [m]', low=-1.0e3, high=1.0e3),
    'ground_step_x': dict(description='x where each ground step starts [m] (as biped_sim)',
                          element=float, low=-1.0e3, high=1.0e3),
    'ground_step_height': dict(description='height of each ground step [m] (as biped_sim)',
                               element=float, low=-1.0, high=1.0),
}
PARAM_SPECS = specs_for_dataclass(MarkerParams, PARAM_TABLE)


def build_params(values: dict[str, Any]) -> MarkerParams:
    """The node's parameters from its declared ``values`` (name -> value).

    Raises
    ------
    ParameterError
        For a value the dataclass rejects (e.g. ``ground_x_max_m`` not above the minimum).
    """
    return build_dataclass(MarkerParams, PARAM_SPECS, values)
