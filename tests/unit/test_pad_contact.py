"""The pad law (Eqs. 1-4) against closed forms, through the simulator's integrator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_sim.contact import (
    PadParams, compression, evaluate_pads, horizontal_force, pad_moment, vertical_force,
    vertical_force_linearized,
)
from biped_sim.integrator import TreeSparsity, implicit_velocity
from biped_sim.simulator import SimParams

PAD = PadParams()
DT = SimParams().dt


def exact_restitution(v_in: float, alpha: float = 0.5) -> float:
    """Root of (1 + e) c v + ln(1 - e c v) - ln(1 + c v) = 0, c = 1.5 alpha."""
    from scipy.optimize import brentq   # here: scipy.optimize costs each xdist worker 0.2 s
    c = 1.5 * alpha
    return brentq(lambda e: (1 + e) * c * v_in + math.log(1 - e * c * v_in)
                  - math.log(1 + c * v_in), 1e-9, min(1.0, 1.0 / (c * v_in)) - 1e-12)


def drop_on_one_point(v_in: float, mass: float, dt: float = DT, pad: PadParams = PAD):
    """Gravity-free body of ``mass`` hitting one pad point at ``v_in``: the simulator's step.

    Uses the same pad law (vertical_force_linearized) and the same velocity update
    (implicit_velocity, theta = 0) as biped_sim.simulator. Returns (e, p_max, F_max).
    """
    tree = TreeSparsity((-1,))
    z, v = pad.t_pad, -v_in
    p_max = f_max = 0.0
    for _ in range(int(1.0 / dt)):
        p = compression(z, 0.0, pad.t_pad)
        f, stiff, damp = vertical_force_linearized(p, -v, pad)
        dirs = [([1.0], (0,), f, stiff, damp)] if f > 0.0 else []
        v = implicit_velocity([[mass]], [0.0], [v], dt, dirs, tree)[0]
        z += dt * v
        p_max, f_max = max(p_max, p), max(f_max, f)
        if z > pad.t_pad and v > 0.0:
            return v / v_in, p_max, f_max
    raise AssertionError('body never left the pad')


@pytest.mark.parametrize('v_in, e_ref', [(0.3, 0.8693), (1.0, 0.6630)])
def test_restitution_matches_hunt_crossley(v_in, e_ref):
    assert exact_restitution(v_in) == pytest.approx(e_ref, abs=5e-5)
    e, _, _ = drop_on_one_point(v_in, 1.0)
    assert e == pytest.approx(e_ref, rel=5e-3)


@pytest.mark.parametrize('v_in, p_max, f_max', [(0.1, 0.69e-3, 13.8), (0.3, 1.98e-3, 40.5),
                                                (0.5, 3.17e-3, 66.8), (1.0, 5.82e-3, 135.5)])
def test_peak_compression_and_force_1kg(v_in, p_max, f_max):
    _, p, f = drop_on_one_point(v_in, 1.0, dt=1e-5)
    assert p == pytest.approx(p_max, rel=1e-2)
    assert f == pytest.approx(f_max, rel=1e-2)


@pytest.mark.parametrize('v_in', [0.3, 1.0])
def test_restitution_independent_of_mass(v_in):
    es = [drop_on_one_point(v_in, m)[0] for m in (0.5, 1.0, 4.0, 16.0)]
    assert max(es) - min(es) < 5e-3 * exact_restitution(v_in)
    for e in es:
        assert e == pytest.approx(exact_restitution(v_in), rel=5e-3)


def test_fully_implicit_stiffness_would_damp_the_rebound():
    """Why theta = 0: the linearly implicit Euler step loses >10 % of e at 1 ms (docs/model.md)."""
    tree = TreeSparsity((-1,))
    z, v, dt = PAD.t_pad, -0.3, 1e-3
    for _ in range(1000):
        f, stiff, damp = vertical_force_linearized(compression(z, 0.0, PAD.t_pad), -v, PAD)
        dirs = [([1.0], (0,), f, stiff, damp)] if f > 0.0 else []
        v = implicit_velocity([[1.0]], [0.0], [v], dt, dirs, tree, theta=1.0)[0]
        z += dt * v
        if z > PAD.t_pad and v > 0:
            break
    assert v / 0.3 < 0.9 * exact_restitution(0.3)


def test_vertical_law_values():
    # Eq. 1 with p = 2 mm, pdot = 0.1 m/s: k p (1 + 1.5 alpha pdot)
    assert vertical_force(0.002, 0.1, PAD) == pytest.approx(2.0e4 * 0.002 * (1 + 0.075))
    assert vertical_force(0.0, 1.0, PAD) == 0.0
    assert vertical_force(-0.001, -1.0, PAD) == 0.0
    f, stiff, damp = vertical_force_linearized(0.002, 0.1, PAD)
    eps = 1e-7
    assert stiff == pytest.approx((vertical_force(0.002 + eps, 0.1, PAD)
                                   - vertical_force(0.002 - eps, 0.1, PAD)) / (2 * eps))
    assert damp == pytest.approx((vertical_force(0.002, 0.1 + eps, PAD)
                                  - vertical_force(0.002, 0.1 - eps, PAD)) / (2 * eps))


def test_no_pull_clamp():
    """Extending faster than 1/(1.5 alpha) = 1.33 m/s would make Eq. 1 pull: clamped to 0."""
    assert vertical_force(0.005, -1.0, PAD) > 0.0
    assert vertical_force(0.005, -1.0 / (1.5 * PAD.alpha) - 1e-6, PAD) == 0.0
    assert vertical_force(0.005, -2.0, PAD) == 0.0
    assert vertical_force_linearized(0.005, -2.0, PAD) == (0.0, 0.0, 0.0)


def test_horizontal_law():
    assert horizontal_force(0.101, 0.0, 0.1, PAD) == pytest.approx(-150.0)
    assert horizontal_force(0.1, -0.01, 0.1, PAD) == pytest.approx(10.0)


def _points(heel_z, toe_z, toe_x=0.05, toe_vx=0.0):
    return [(-0.05, heel_z, 0.0, 0.0), (toe_x, toe_z, toe_vx, 0.0),
            (-0.05, 0.5, 0.0, 0.0), (0.05, 0.5, 0.0, 0.0)]


def test_x_org_anchor_set_at_first_contact_and_reset():
    ground = (lambda x: 0.0)
    out = evaluate_pads(_points(0.02, 0.02), ground, PAD, [None, None])
    assert out.x_org == [None, None] and out.horizontal == [None, None]
    # heel touches first: the anchor is the toe x at that moment
    out = evaluate_pads(_points(0.009, 0.012, toe_x=0.061), ground, PAD, out.x_org)
    assert out.x_org[0] == pytest.approx(0.061) and out.x_org[1] is None
    assert out.horizontal[0][0] == pytest.approx(0.0)
    # the toe slides 1 mm forward: the spring pulls back with k_h * 1 mm
    out = evaluate_pads(_points(0.009, 0.009, toe_x=0.062), ground, PAD, out.x_org)
    assert out.x_org[0] == pytest.approx(0.061)
    assert out.horizontal[0][0] == pytest.approx(-PAD.k_h * 0.001)
    # lift off: anchor cleared; the next touch-down anchors anew
    out = evaluate_pads(_points(0.011, 0.011, toe_x=0.07), ground, PAD, out.x_org)
    assert out.x_org[0] is None and out.horizontal[0] is None
    out = evaluate_pads(_points(0.0095, 0.0095, toe_x=0.08), ground, PAD, out.x_org)
    assert out.x_org[0] == pytest.approx(0.08)


def test_eq4_moment_sign_and_value():
    # heel loaded: the ground pushes the heel up, the foot turns toe-down: +y moment
    assert pad_moment(-0.05, 100.0, 0.05, 0.0) == pytest.approx(5.0)
    assert pad_moment(-0.05, 0.0, 0.05, 100.0) == pytest.approx(-5.0)
    assert pad_moment(-0.05, 40.0, 0.05, 40.0) == pytest.approx(0.0)


@pytest.mark.parametrize('kwargs', [dict(alpha=0.0), dict(k_v=-1.0), dict(k_h=float('nan')),
                                    dict(b_h=float('inf')), dict(t_pad=0.0), dict(t_pad=0.5),
                                    dict(alpha='x')])
def test_pad_params_validation(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        PadParams(**kwargs)


def test_static_compression_does_not_bottom_out():
    """Closed form: 16 kg on one foot compresses each point by m g / (2 k_v) = 3.9 mm, less
    than the 10 mm pad."""
    weight = 16.0 * 9.81
    p = weight / (2 * PAD.k_v)
    assert p == pytest.approx(3.92e-3, rel=1e-2)
    assert vertical_force(p, 0.0, PAD) * 2 == pytest.approx(weight)
    assert np.all(p < PAD.t_pad)
