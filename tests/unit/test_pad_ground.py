"""Ground profile (flat and stepped) and its effect on the pads."""

from __future__ import annotations

import numpy as np
import pytest

from biped_sim.ground import GroundProfile
from biped_sim.simulator import SimParams, Simulator, standing_state


def test_flat_by_default():
    g = GroundProfile()
    assert g.is_flat
    assert g.height(-3.0) == g.height(0.0) == g.height(12.0) == 0.0


def test_piecewise_constant_steps():
    g = GroundProfile(((0.15, -0.01), (0.35, 0.01)))  # the paper's -1 cm then +2 cm
    assert g.height(0.1499) == 0.0
    assert g.height(0.15) == -0.01
    assert g.height(0.3) == -0.01
    assert g.height(0.35) == pytest.approx(0.01)
    assert g.height(5.0) == pytest.approx(0.01)
    assert not g.is_flat


def test_from_lists_and_validation():
    assert GroundProfile.from_lists([0.2, 0.4], [0.02, 0.0]).steps == ((0.2, 0.02), (0.4, 0.0))
    with pytest.raises(ValueError, match='differ in length'):
        GroundProfile.from_lists([0.2, 0.4], [0.02])
    with pytest.raises(ValueError, match='increasing'):
        GroundProfile(((0.4, 0.0), (0.2, 0.01)))
    with pytest.raises(ValueError, match='finite'):
        GroundProfile(((float('nan'), 0.0),))
    with pytest.raises(ValueError, match='metres'):
        GroundProfile(((0.0, 2.0),))


def _first_contact_times(ground: GroundProfile, drop: float = 0.03):
    params = SimParams()
    sim = Simulator(ground=ground, params=params)
    q0, v0 = standing_state(sim.model, sim.pad, GroundProfile(), foot_x=(0.2, -0.2),
                            base_x=0.0)
    q = q0.copy()
    q[1] += drop
    sim.reset(q, v0)
    qref = q0[3:]
    first = [None, None]
    while sim.t < 0.2 and None in first:
        tau = np.array([800.0, 800.0, 100.0] * 2) * (qref - sim.q[3:]) \
            - np.array([8.0, 8.0, 0.5] * 2) * sim.v[3:]
        sim.advance(tau)
        r = sim.contact_reading()
        for leg in (0, 1):
            if first[leg] is None and r.in_contact[2 * leg:2 * leg + 2].any():
                first[leg] = sim.t
    return first


def test_foot_over_a_step_touches_earlier():
    """Left foot over a +2 cm step (x >= 0.1), right foot on flat ground, dropped from 3 cm."""
    flat = _first_contact_times(GroundProfile())
    assert flat[0] == pytest.approx(flat[1], abs=1e-3)
    step = _first_contact_times(GroundProfile(((0.1, 0.02),)))
    assert step[0] < step[1] - 0.02
    # free fall t = sqrt(2 h / g) over the gap h: drop - static squeeze (- step)
    squeeze = 16.0 * 9.81 / (4 * 2.0e4)
    assert step[0] == pytest.approx(np.sqrt(2 * (0.01 - squeeze) / 9.81), abs=2e-3)
    assert flat[1] == pytest.approx(np.sqrt(2 * (0.03 - squeeze) / 9.81), abs=2e-3)
    # the left foot already carries the robot, so the right one lands later than in free fall
    assert step[1] > flat[1]


def test_standing_state_rejects_a_foot_on_a_step_edge():
    sim = Simulator()
    with pytest.raises(ValueError, match='straddles'):
        standing_state(sim.model, sim.pad, GroundProfile(((0.0, 0.02),)))
