"""Control laws of Section 3 checked against the model and closed forms (pure, fast)."""

from __future__ import annotations

import numpy as np
import pytest

from biped_impedance_controller.impedance import (
    Impedance, critically_damped, explicit_impedance_acceleration, impedance_acceleration,
)
from biped_impedance_controller.whole_body import (
    free_leg_torque, leg_acceleration_for_foot, sole_to_world_wrench, stance_leg_torque,
)
from biped_model.dynamics import BipedModel
from biped_model.kinematics import standing_configuration
from biped_model.params import leg_joint_indices


def simulate_impedance(imp: Impedance, period: float, implicit: bool, steps: int = 400,
                       e0: float = 0.01) -> np.ndarray:
    """Error trajectory of a unit foot driven by the impedance law under a zero-order hold."""
    e = np.array([e0, e0, 0.0])
    ed = np.zeros(3)
    out = []
    for _ in range(steps):
        if implicit:
            a = np.asarray(impedance_acceleration(imp, e, ed, np.zeros(3), np.zeros(3), period))
        else:
            a = explicit_impedance_acceleration(imp, e, ed, np.zeros(3), np.zeros(3))
        e = e + period * ed + 0.5 * period ** 2 * a
        ed = ed + period * a
        out.append(e[1])
    return np.array(out)


def test_damping_is_fifty_times_critical():
    imp = critically_damped((0.2, 0.2, 0.01), (25.0, 25.0, 25.0), zeta=50.0)
    m, k = 0.2, 0.2 * 25.0 ** 2
    assert imp.damping[1] == pytest.approx(100.0 * np.sqrt(m * k))


def test_explicit_update_diverges_at_zeta_50_and_implicit_does_not():
    imp = critically_damped((0.2, 0.2, 0.01), (25.0, 25.0, 25.0), zeta=50.0)
    period = 0.001
    assert imp.damping[1] * period / imp.mass[1] > 2.0  # the explicit stability bound is broken
    explicit = simulate_impedance(imp, period, implicit=False, steps=60)
    implicit = simulate_impedance(imp, period, implicit=True, steps=400)
    assert not np.all(np.abs(explicit) < 1.0)           # blows up
    assert np.all(np.abs(np.diff(np.abs(implicit))) < 1e-3)
    assert abs(implicit[-1]) < abs(implicit[0])          # decays monotonically towards 0
    assert np.all(implicit > 0.0)                        # overdamped: no overshoot


def test_implicit_law_tends_to_eq12_as_period_vanishes():
    imp = critically_damped((1.0, 1.0, 0.02), (25.0, 25.0, 25.0))
    e, ed, f = np.array([0.01, -0.02, 0.1]), np.array([0.1, 0.2, -0.3]), np.array([5., 3., 1.])
    ref = explicit_impedance_acceleration(imp, e, ed, f, np.zeros(3))
    assert np.allclose(impedance_acceleration(imp, e, ed, f, np.zeros(3), 1e-9), ref)
    assert not np.allclose(impedance_acceleration(imp, e, ed, f, np.zeros(3), 1e-3), ref)


def test_impedance_rejects_bad_values():
    with pytest.raises(ValueError, match='mass'):
        Impedance((0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match='stiffness'):
        Impedance((1.0, 1.0, 1.0), (1.0, float('nan'), 1.0), (1.0, 1.0, 1.0))


@pytest.fixture(scope='module')
def posture():
    model = BipedModel()
    q = standing_configuration(model.params, 0.58, (0.05, -0.05), (0.008, 0.008))
    rng = np.random.default_rng(3)
    v = rng.normal(scale=0.3, size=9)
    return model, q, v


def test_eq13_and_eq17_realise_the_commanded_accelerations(posture):
    """Forward dynamics with the torques of Eqs. 13 and 17 gives a_0 and the foot acceleration."""
    model, q, v = posture
    terms = model.terms(q, v)
    f_c = np.array([4.0, 120.0, 1.5])   # measured stance wrench (world)
    f_u = np.array([-2.0, 30.0, -0.4])  # weight-accepting foot
    a0 = np.array([0.3, -0.2, 0.5])
    xdd = np.array([0.4, -1.0, 2.0])
    qdd_u = leg_acceleration_for_foot(terms, 'left', xdd, a0)
    tau_u = free_leg_torque(terms, 'left', qdd_u, a0, f_u)
    tau_c = stance_leg_torque(terms, 'right', a0, f_c, 'left', qdd_u, f_u)
    gen = -terms.bias.copy()
    gen[list(leg_joint_indices('left'))] += tau_u
    gen[list(leg_joint_indices('right'))] += tau_c
    gen += terms.feet['right'].jacobian.T @ f_c + terms.feet['left'].jacobian.T @ f_u
    qdd = np.linalg.solve(terms.mass_matrix, gen)
    assert np.allclose(qdd[:3], a0, atol=1e-9)
    foot = terms.feet['left']
    assert np.allclose(foot.jacobian @ qdd + foot.bias_acceleration, xdd, atol=1e-9)


def test_sole_wrench_rotation_preserves_magnitude_and_moment():
    w = np.array([3.0, 100.0, 2.0])
    world = sole_to_world_wrench(w, 0.1)
    assert np.hypot(world[0], world[1]) == pytest.approx(np.hypot(3.0, 100.0))
    assert world[2] == 2.0
    assert np.allclose(sole_to_world_wrench(w, 0.0), w)


def test_solve3_matches_numpy_and_rejects_singular():
    from numpy.linalg import LinAlgError

    from biped_impedance_controller.whole_body import solve3
    rng = np.random.default_rng(7)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        b = rng.normal(size=3)
        assert np.allclose(solve3(a.tolist(), b.tolist()), np.linalg.solve(a, b),
                           rtol=1e-9, atol=1e-9 * np.linalg.cond(a))
    # zero leading entries need the row swaps
    a = [[0.0, 2.0, 1.0], [0.0, 0.0, 3.0], [4.0, 1.0, 0.0]]
    assert np.allclose(solve3(a, [1.0, 2.0, 3.0]), np.linalg.solve(a, [1.0, 2.0, 3.0]))
    with pytest.raises(LinAlgError):
        solve3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]], [1.0, 2.0, 3.0])


def test_float_and_numpy_terms_give_the_same_torques(posture):
    """The controller's plain-float path and the numpy DynamicsTerms agree (one kernel)."""
    model, q, v = posture
    f_c, f_u = (4.0, 120.0, 1.5), (-2.0, 30.0, -0.4)
    a0, xdd = (0.3, -0.2, 0.5), (0.4, -1.0, 2.0)
    out = []
    for terms in (model.terms(q, v), model.float_terms(q.tolist(), v.tolist())):
        qdd_u = leg_acceleration_for_foot(terms, 'left', xdd, a0)
        out.append(np.array(free_leg_torque(terms, 'left', qdd_u, a0, f_u)
                            + stance_leg_torque(terms, 'right', a0, f_c, 'left', qdd_u, f_u)))
    np.testing.assert_array_equal(out[0], out[1])


def test_controller_holds_the_last_torque_on_a_singular_block(monkeypatch):
    """A stretched leg makes a 3x3 block singular: hold the last torque, count it, no raise."""
    from numpy.linalg import LinAlgError

    from biped_bringup.core_loop import run_core_loop
    from biped_bringup.scenarios import get_scenario
    from biped_impedance_controller import controller as ctl_module

    _, ctl = run_core_loop(get_scenario('flat'), 'impedance', 0.05, record=False)
    last = ctl.last_tau.copy()

    def singular(*args, **kwargs):
        raise LinAlgError('singular 3x3 matrix')

    monkeypatch.setattr(ctl_module, 'leg_acceleration_for_foot', singular)
    from biped_impedance_controller.controller import ControllerInput
    from biped_model.kinematics import standing_configuration
    q = standing_configuration(ctl.model.params, 0.58, (0.0, 0.0), (0.008, 0.008))
    tau = ctl.update(ControllerInput(0.051, q, np.zeros(9),
                                     {'left': np.array([0.0, 78.0, 0.0]),
                                      'right': np.array([0.0, 78.0, 0.0])},
                                     {'left': 'single_support', 'right': 'single_support'}))
    assert ctl.singular_ticks == 1
    np.testing.assert_array_equal(tau, np.clip(last, -300, 300))
