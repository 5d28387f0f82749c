"""Ground contact of knees, hip and torso (biped_sim.body_contact): kinematics against the model,
a robot lying on the ground carries its weight, friction stops a slide, off means through."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_model.dynamics import BipedModel
from biped_sim.body_contact import (
    BODY_POINTS, BodyContactParams, body_contact_directions, body_points,
)
from biped_sim.simulator import SimParams, Simulator

MODEL = BipedModel()
RNG = np.random.default_rng(7)


KP = np.array([2000.0, 2000.0, 300.0] * 2)   # (the stand tests' gains: the ankle's are low,
KD = np.array([20.0, 20.0, 1.5] * 2)         # its effective inertia is ~1e-3 kg m^2)


def _hold(sim: Simulator, q_ref: np.ndarray) -> None:
    """One control period of a joint PD holding ``q_ref`` (the bent shanks stand up)."""
    sim.advance(KP * (q_ref[3:] - sim.q[3:]) - KD * sim.v[3:])


def _lying(height: float = 0.0) -> np.ndarray:
    """Face down (pitch +pi/2: torso along +x, thighs along -x), knees bent 90 degrees so the
    shanks and feet point up (no pad touches), hip axis ``height`` above the ground."""
    q = np.zeros(9)
    q[1], q[2] = height, math.pi / 2
    q[4] = q[7] = math.pi / 2
    return q


@pytest.mark.parametrize('trial', range(5))
def test_points_and_jacobians_match_the_model_and_finite_differences(trial):
    q = RNG.uniform(-1.0, 1.0, 9)
    pts = body_points(MODEL.params, q)
    jp = MODEL.joint_positions(q)
    for name, ((x, z), cols, levers) in zip(BODY_POINTS, pts):
        assert (x, z) == pytest.approx(tuple(jp[name]), abs=1e-12)
        # the rows used in the step: d(x, z)/dq, against central differences of the positions
        v = RNG.normal(size=9)
        fd = (np.array(body_points(MODEL.params, q + 1e-7 * v)[BODY_POINTS.index(name)][0])
              - np.array(body_points(MODEL.params, q - 1e-7 * v)[BODY_POINTS.index(name)][0])
              ) / 2e-7
        jx = np.zeros(9)
        jz = np.zeros(9)
        jx[0], jz[1] = 1.0, 1.0
        for i, c in enumerate(cols):
            jx[c], jz[c] = levers[2 * i], levers[2 * i + 1]
        assert jx @ v == pytest.approx(fd[0], abs=1e-6)
        assert jz @ v == pytest.approx(fd[1], abs=1e-6)


def test_a_fallen_robot_comes_to_rest_on_the_ground_carrying_its_weight():
    """Dropped face down from 5 cm: it settles, the knees, hip and torso top carry m g and
    sink ~m g / (n k_b), a few millimetres."""
    sim = Simulator()
    q0 = _lying(height=0.05)
    sim.reset(q0, np.zeros(9))
    for _ in range(1500):
        _hold(sim, q0)
    q, v = sim.q.tolist(), sim.v.tolist()
    vertical, _, _ = body_contact_directions(sim.body, sim.model.params, sim.ground.height, q, v)
    weight = sim.model.params.total_mass * sim.params.gravity
    assert not sim.contact_reading().in_contact.any()
    assert len(vertical) == 4
    assert sum(d[2] for d in vertical) == pytest.approx(weight, rel=0.01)
    assert np.abs(sim.v).max() < 0.01
    assert -0.01 < q[1] < 0.0                   # the hip axis a few mm into the ground
    assert sim.body_contact_steps > 0


def test_friction_stops_a_slide_no_faster_than_coulomb():
    """Lying, pushed along the ground at 1 m/s: friction brings it to rest, decelerating at most
    mu g (the viscous part is capped by Coulomb's bound)."""
    sim = Simulator()
    q = _lying(height=-0.003)
    v = np.zeros(9)
    v[0] = 1.0
    sim.reset(q, v)
    xs = []
    for _ in range(2000):
        _hold(sim, q)
        xs.append(sim.q[0])
    mu, g = sim.body.friction, sim.params.gravity
    assert abs(sim.v[0]) < 1e-3
    assert xs[-1] - xs[0] < 0.1
    assert xs[-1] >= 1.0 ** 2 / (2 * mu * g) - 0.01   # no faster than mu g


def test_body_contact_off_lets_the_body_through():
    sim = Simulator(params=SimParams(body_contact_stiffness=0.0))
    sim.reset(_lying(height=0.05), np.zeros(9))
    for _ in range(500):
        sim.advance(np.zeros(6))
    assert sim.q[1] < -0.5 and sim.body_contact_steps == 0


def test_no_body_point_acts_above_its_reach():
    params = BodyContactParams()
    q = np.zeros(9)
    q[1] = 0.58                                    # standing height
    assert body_contact_directions(params, MODEL.params, lambda x: 0.0, q, np.zeros(9)) \
        == ([], [], [])


@pytest.mark.parametrize('name', ['stiffness', 'damping', 'friction', 'slip_damping'])
def test_bad_body_contact_parameters_are_named(name):
    with pytest.raises(ValueError, match=name):
        BodyContactParams(**{name: -1.0})
    with pytest.raises(ValueError, match='body_contact_friction'):
        SimParams(body_contact_friction=float('nan'))
