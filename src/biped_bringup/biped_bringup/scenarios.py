"""Named scenarios of Section 4: flat ground and the idealised uneven surface (no ROS import).

``uneven``: the second footstep lands 1 cm below the first, the third 2 cm above the second
(1 cm above the start). With 0.1 m feet placed 0.1 m apart (the paper's stride) the toe of one
foot touches the heel of the next in the sagittal plane, so a ground step between them would have
zero margin; the uneven scenario therefore spaces the feet 0.12 m (first gait 0.12 m, then
0.24 m) and puts each ground edge in the middle of the 2 cm gap between soles; its planned
weight acceptance is 0.15 s.

``spaced``: the uneven scenario's gait (feet 0.12 m apart, 2 cm between soles, 0.15 s of weight
acceptance) on flat ground. The flat scenario's gait leaves no gap between soles, so the
footing maps' *unexpected ground step* (:func:`ground_step_before`) is defined on this one: its
edge goes midway into the gap before the chosen footfall, under no sole.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from biped_impedance_controller.gait import GaitParams, foot_placements
from biped_sim.ground import GroundProfile


@dataclass(frozen=True)
class Scenario:
    name: str
    gait: GaitParams
    ground: GroundProfile
    description: str


#: the sole length of the robot (RobotParams.foot_length) [m]
FOOT_LENGTH_M = 0.1
#: the smallest gap between soles a ground step edge is put in [m]
MIN_GAP_M = 0.005


def footfall_x(gait: GaitParams) -> list[float]:
    """Sole centre x [m] of footfall 1, 2, ... (the planned steps' ``x_to``)."""
    return [x_to for _, _, x_to in foot_placements(gait)]


def ground_step_before(gait: GaitParams, footfall: int, height: float,
                       foot_length: float = FOOT_LENGTH_M) -> tuple[float, float]:
    """The ground step ``(x_start, height)`` [m] that makes footfall ``footfall`` (1 = the first
    step) and every later one land ``height`` higher (negative: lower) than the ground before.

    The edge lies midway in the gap between the sole the robot stands on when the foot lands
    (the previous footfall, or the standing feet at x = 0 for the first) and the landing sole:
    under no sole, passed over by the swinging foot only. ValueError if ``footfall`` is not a
    planned step or the gait leaves less than ``MIN_GAP_M`` between those soles (the flat
    scenario's gait leaves none: use ``spaced``).
    """
    xs = footfall_x(gait)
    if not (1 <= footfall <= len(xs)):
        raise ValueError(f'footfall {footfall!r} is not a planned step (1 .. {len(xs)})')
    if not (math.isfinite(height) and abs(height) <= 1.0):
        raise ValueError(f'step height {height!r} m must be finite, within +-1 m')
    rear = xs[footfall - 2] if footfall >= 2 else 0.0
    toe, heel = rear + 0.5 * foot_length, xs[footfall - 1] - 0.5 * foot_length
    if heel - toe < MIN_GAP_M:
        raise ValueError(f'footfall {footfall} lands {heel - toe:.3g} m from the previous sole '
                         f'(a step edge needs a gap of {MIN_GAP_M} m: spread the feet, e.g. '
                         "scenario 'spaced')")
    return 0.5 * (toe + heel), float(height)


def _spaced_gait() -> GaitParams:
    # The strike on the lower ground comes ~40 ms late; 0.15 s of planned weight acceptance
    # leaves it the paper's 0.1 s for the load transfer (docs/gait.md).
    return replace(GaitParams(), first_step_length_m=0.12, step_length_m=0.24,
                   weight_acceptance_s=0.15)


def _uneven() -> Scenario:
    gait = _spaced_gait()
    # feet at 0, 0.12 (1st), 0.24 (2nd), 0.36 (3rd) ...: edges midway between toe and heel
    edge_2, low = ground_step_before(gait, 2, -0.01)
    edge_3, _ = ground_step_before(gait, 3, 0.01)
    ground = GroundProfile.from_lists([edge_2, edge_3], [low, 0.01])
    return Scenario('uneven', gait, ground,
                    'second gait 1 cm lower, third gait 2 cm higher than the second')


SCENARIOS: dict[str, Scenario] = {
    'flat': Scenario('flat', GaitParams(), GroundProfile(), 'flat ground, the paper\'s gait'),
    'uneven': _uneven(),
    'spaced': Scenario('spaced', _spaced_gait(), GroundProfile(),
                       'flat ground, feet 0.12 m apart (2 cm between soles) for the footing '
                       "maps' unexpected ground step"),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ValueError listing the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario '{name}' (expected one of "
                         f"{', '.join(SCENARIOS)})") from None


def scenario_params(scenario: Scenario, controller: str, duration: float,
                    sim_mode: str) -> dict[str, Any]:
    """Parameter overrides (rosparam YAML) that put every node on ``scenario``."""
    steps = scenario.ground.steps
    gait = {k: getattr(scenario.gait, k) for k in scenario.gait.__dataclass_fields__}
    return {
        'biped_sim': {'ros__parameters': {
            'mode': sim_mode,
            'duration': float(duration),
            'ground_step_x': [float(x) for x, _ in steps],
            'ground_step_height': [float(h) for _, h in steps],
            'initial': {'hip_height': float(scenario.gait.hip_height_m), 'center_com': True},
        }},
        'biped_impedance_controller': {'ros__parameters': {'mode': controller, 'gait': gait}},
    }


def write_launch_scenarios(directory: Path) -> None:
    """Write ``<name>.yaml`` for ``ros2 launch`` (mode and duration come from launch args)."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, sc in SCENARIOS.items():
        params = scenario_params(sc, 'impedance', 1.0, 'lockstep')
        for key in ('duration', 'mode'):
            params['biped_sim']['ros__parameters'].pop(key)
        params['biped_impedance_controller']['ros__parameters'].pop('mode')
        header = (f"# Scenario '{name}': {sc.description}.\n# Generated by `python -m "
                  'biped_bringup.scenarios config/scenarios` (tests/system/test_scenarios.py).\n')
        (directory / f'{name}.yaml').write_text(header + yaml.safe_dump(params, sort_keys=False))


if __name__ == '__main__':
    write_launch_scenarios(Path(sys.argv[1] if len(sys.argv) > 1 else 'config/scenarios'))
