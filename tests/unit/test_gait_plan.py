"""The walking pattern: the paper's gait numbers, a ZMP inside the sole, real impacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_impedance_controller.gait import (
    GaitParams, GaitPlan, eval_quintic, gait_plan, quintic, swing_reference,
)
from biped_impedance_controller.zmp import preview_control_com
from biped_model.dynamics import BipedModel
from biped_model.params import RobotParams


@pytest.fixture(scope='module')
def plan() -> GaitPlan:
    return GaitPlan(GaitParams(), BipedModel())


def test_a_plan_is_made_once_per_gait_and_robot_and_cannot_be_changed(plan):
    shared = gait_plan(GaitParams(), BipedModel())
    assert gait_plan(GaitParams(), BipedModel()) is shared
    for name in ('times', 'base_x', 'base_xd', 'base_xdd', 'com_x', 'zmp_ref'):
        np.testing.assert_array_equal(getattr(shared, name), getattr(plan, name))
        with pytest.raises(ValueError, match='read-only'):
            getattr(shared, name)[0] = 1.0
    # another gait or another robot is another plan (short walks: planning is the cost here)
    short = GaitParams(n_steps=2)
    assert gait_plan(short, BipedModel()) is not gait_plan(short, BipedModel(RobotParams(
        base_mass=12.0)))
    assert gait_plan(short, BipedModel()).params == short


def test_first_gait_then_twice_the_stride_height_and_period(plan):
    p = plan.params
    first, second, third = plan.steps[:3]
    assert first.leg == 'left' and second.leg == 'right' and third.leg == 'left'
    assert first.x_to - first.x_from == pytest.approx(0.1)
    assert first.land_time - first.lift_time == pytest.approx(0.4)
    for step in plan.steps[1:]:
        assert step.x_to - step.x_from == pytest.approx(2 * (first.x_to - first.x_from))
        assert step.land_time - step.lift_time == pytest.approx(2 * 0.4)
        assert step.height == pytest.approx(2 * first.height)
    # weight acceptance of 0.1 s between a strike and the next lift-off
    assert second.lift_time - first.land_time == pytest.approx(p.weight_acceptance_s)


def test_planned_zmp_stays_inside_the_stance_sole(plan):
    """Single support: the cart-table ZMP of the planned COM is within 1 cm of the sole centre
    (the sole is 0.1 m long), so the stance foot is never asked to tip."""
    t = plan.times
    worst = 0.0
    for step in plan.steps:
        w = (t >= step.lift_time) & (t < step.land_time)
        worst = max(worst, float(np.max(np.abs(plan.zmp_planned[w] - plan.zmp_ref[w]))))
    assert worst < 0.01
    # and it really follows the feet: the COM ends over the last support
    assert plan.com_x[-1] == pytest.approx(np.mean(list(plan.final_foot_x.values())), abs=0.01)


def test_preview_control_tracks_a_step_after_its_preview():
    dt = 0.01
    ref = np.where(np.arange(0, 5, dt) < 1.0, 0.0, 0.1)
    x, xd, xdd, zmp = preview_control_com(ref, dt, 0.55, 9.81, 0.0)
    assert np.max(np.abs(zmp - ref)[250:]) < 1e-3
    assert x[0] == 0.0 and x[-1] == pytest.approx(0.1, abs=1e-3)
    assert x[90] > 0.005  # the COM starts moving before the ZMP step (preview)


def test_quintic_meets_boundary_conditions():
    c = quintic(0.1, -0.2, 0.3, 0.5, 0.25, -1.0, 0.7)
    assert np.allclose(eval_quintic(c, 0.0), (0.1, -0.2, 0.3))
    assert np.allclose(eval_quintic(c, 0.7), (0.5, 0.25, -1.0))


def test_swing_touches_down_with_vertical_speed_and_keeps_descending():
    p = GaitParams()
    args = dict(t_lift=1.0, t_land=1.8, start=(0.0, 0.008), x_target=0.2, z_touch=0.01,
                height=0.05)
    pos, vel, _ = swing_reference(p, 1.8 - 1e-9, **args)
    assert pos[0] == pytest.approx(0.2)
    assert pos[1] == pytest.approx(0.01, abs=1e-6)
    assert vel[1] == pytest.approx(-p.touchdown_speed_m_s, rel=1e-3)   # a real impact
    pos_late, vel_late, _ = swing_reference(p, 1.84, **args)           # lower ground
    assert pos_late[1] == pytest.approx(0.01 - 0.04 * p.touchdown_speed_m_s)
    pos_apex, _, _ = swing_reference(p, 1.4, **args)
    assert pos_apex[1] == pytest.approx(0.06)
    floor, _, _ = swing_reference(p, 5.0, **args)
    assert floor[1] == pytest.approx(0.01 - p.max_reach_below_m)


@pytest.mark.parametrize('field,value', [('first_leg', 'middle'), ('swing_s', 0.0),
                                         ('n_steps', -1), ('horizontal_fraction', 2.0)])
def test_gait_params_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        GaitParams(**{field: value})


def _nominal_feet_by_scan(plan, t):
    """The original linear scan over the steps, kept as the reference of nominal_feet."""
    feet = {'left': 0.0, 'right': 0.0}
    for step in plan.steps:
        if t < step.lift_time:
            break
        if t < step.land_time:
            frac = (t - step.lift_time) / (step.land_time - step.lift_time)
            h0, h1 = plan.params.horizontal_start_fraction, plan.params.horizontal_fraction
            frac = min(1.0, max(0.0, (frac - h0) / (h1 - h0)))
            s = frac * frac * frac * (10 - 15 * frac + 6 * frac * frac)
            feet[step.leg] = step.x_from + s * (step.x_to - step.x_from)
            return feet, step.leg
        feet[step.leg] = step.x_to
    return feet, None


@pytest.mark.parametrize('kwargs', [{}, {'n_steps': 0}, {'n_steps': 1}, {'first_leg': 'right'},
                                    {'n_steps': 5, 'weight_acceptance_s': 1e-3}])
def test_nominal_feet_by_bisection_equals_the_scan(kwargs):
    from biped_impedance_controller.gait import GaitParams, GaitPlan
    plan = GaitPlan(GaitParams(**kwargs), BipedModel())
    edges = [t for s in plan.steps for t in (s.lift_time, s.land_time)]
    times = [*np.linspace(-1.0, plan.end_time + 1.0, 4001), *edges,
             *(np.nextafter(e, -np.inf) for e in edges), math.nan]
    for t in times:
        assert plan.nominal_feet(float(t)) == _nominal_feet_by_scan(plan, float(t)), t


@pytest.mark.parametrize('kwargs', [{}, {'n_steps': 0}, {'n_steps': 1},
                                    {'n_steps': 7, 'plan_dt_s': 0.002}])
def test_duration_and_plan_samples_are_those_of_the_plan(kwargs):
    gait = GaitParams(**kwargs)
    plan = GaitPlan(gait, BipedModel())
    assert gait.duration_s == pytest.approx(plan.end_time, abs=1e-9)
    assert abs(gait.plan_samples - len(plan.times)) <= 1


def test_a_plan_too_large_to_make_is_refused_naming_plan_dt_s():
    GaitParams(n_steps=10000)   # the longest walk at the default sampling is allowed
    with pytest.raises(ValueError, match=r'GaitParams.plan_dt_s = 0.0001 s samples the 9001.1 s '
                                         r'walk 9.0011e\+07 times, more than 2000000'):
        GaitParams(n_steps=10000, plan_dt_s=1e-4)
