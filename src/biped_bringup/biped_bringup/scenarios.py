"""Named scenarios of Section 4: flat ground and the idealised uneven surface (no ROS import).

``uneven``: the second footstep lands 1 cm below the first, the third 2 cm above the second
(1 cm above the start). With 0.1 m feet placed 0.1 m apart (the paper's stride) the toe of one
foot touches the heel of the next in the sagittal plane, so a ground step between them would have
zero margin; the uneven scenario therefore spaces the feet 0.12 m (first gait 0.12 m, then
0.24 m) and puts each ground edge in the middle of the 2 cm gap between soles; its planned
weight acceptance is 0.15 s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from biped_impedance_controller.gait import GaitParams
from biped_sim.ground import GroundProfile


@dataclass(frozen=True)
class Scenario:
    name: str
    gait: GaitParams
    ground: GroundProfile
    description: str


def _uneven() -> Scenario:
    # The strike on the lower ground comes ~40 ms late; 0.15 s of planned weight acceptance
    # leaves it the paper's 0.1 s for the load transfer (docs/gait.md).
    gait = replace(GaitParams(), first_step_length_m=0.12, step_length_m=0.24,
                   weight_acceptance_s=0.15)
    spacing = gait.first_step_length_m
    half_foot = 0.05
    # feet at 0, 0.12 (1st), 0.24 (2nd), 0.36 (3rd) ...: edges midway between toe and heel
    edge_2 = spacing + half_foot + 0.5 * (spacing - 2 * half_foot)
    edge_3 = edge_2 + spacing
    ground = GroundProfile.from_lists([edge_2, edge_3], [-0.01, 0.01])
    return Scenario('uneven', gait, ground,
                    'second gait 1 cm lower, third gait 2 cm higher than the second')


SCENARIOS: dict[str, Scenario] = {
    'flat': Scenario('flat', GaitParams(), GroundProfile(), 'flat ground, the paper\'s gait'),
    'uneven': _uneven(),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ValueError listing the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario '{name}' (expected one of "
                         f"{', '.join(SCENARIOS)})") from None
