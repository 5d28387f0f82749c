"""Physics of the floating-base model: M, h, Jacobians and energy (biped_model.dynamics)."""

from __future__ import annotations

import numpy as np
import pytest

from biped_model.dynamics import BipedModel, CONTACT_POINTS
from biped_model.kinematics import standing_configuration
from biped_model.params import RobotParams
from biped_model.rnea import inverse_dynamics

MODEL = BipedModel()
RNG = np.random.default_rng(20240611)
STATES = [(RNG.normal(scale=0.8, size=9), RNG.normal(scale=2.0, size=9)) for _ in range(12)]


def _fd(fun, q, eps=1e-6):
    """Central finite-difference Jacobian of fun(q) -> array."""
    cols = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = eps
        cols.append((np.asarray(fun(q + dq)) - np.asarray(fun(q - dq))) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize('q, v', STATES)
def test_mass_matrix_symmetric_positive_definite(q, v):
    m = MODEL.terms(q, v).mass_matrix
    assert np.allclose(m, m.T, atol=1e-14)
    eig = np.linalg.eigvalsh(m)
    assert eig.min() > 1e-4, eig
    # the translational block is the total mass
    assert m[0, 0] == pytest.approx(MODEL.params.total_mass)
    assert m[1, 1] == pytest.approx(MODEL.params.total_mass)


@pytest.mark.parametrize('q, v', STATES)
def test_rnea_agrees_with_mass_matrix_and_bias(q, v):
    a = RNG.normal(scale=5.0, size=9)
    forces = RNG.normal(scale=80.0, size=(4, 2))
    t = MODEL.terms(q, v)
    lhs = t.mass_matrix @ a + t.bias - np.einsum('ikn,ik->n', t.point_jacobian, forces)
    rnea = inverse_dynamics(MODEL, q, v, a, forces)
    assert np.allclose(lhs, rnea, atol=1e-9, rtol=1e-11), lhs - rnea


def test_rnea_detects_a_wrong_inertia():
    """The cross-check can fail: a model with another foot inertia disagrees."""
    q, v = STATES[0]
    a = np.ones(9)
    other = BipedModel(RobotParams(foot_mass=1.1))
    t = other.terms(q, v)
    assert np.abs(t.mass_matrix @ a + t.bias - inverse_dynamics(MODEL, q, v, a)).max() > 1e-3


@pytest.mark.parametrize('q, v', STATES[:6])
def test_forward_inverse_round_trip(q, v):
    """qdd from M qdd + h = S^T tau + J^T f, fed to RNEA, gives back (0, tau)."""
    tau = RNG.normal(scale=30.0, size=6)
    forces = RNG.normal(scale=80.0, size=(4, 2))
    t = MODEL.terms(q, v)
    rhs = np.r_[np.zeros(3), tau] - t.bias + np.einsum('ikn,ik->n', t.point_jacobian, forces)
    qdd = np.linalg.solve(t.mass_matrix, rhs)
    back = inverse_dynamics(MODEL, q, v, qdd, forces)
    assert np.allclose(back, np.r_[np.zeros(3), tau], atol=1e-9)


@pytest.mark.parametrize('q, v', STATES[:6])
def test_gravity_bias_is_gradient_of_potential(q, v):
    h0 = MODEL.terms(q, np.zeros(9)).bias
    assert np.allclose(h0, _fd(MODEL.potential_energy, q), atol=1e-6)


@pytest.mark.parametrize('q, v', STATES[:6])
def test_point_and_sole_jacobians_match_finite_differences(q, v):
    t = MODEL.terms(q, v)
    fd = _fd(lambda x: MODEL.terms(x, v).point_position, q)
    assert np.allclose(t.point_jacobian, fd, atol=1e-8)
    assert np.allclose(t.point_velocity, np.einsum('ikn,n->ik', t.point_jacobian, v))
    for leg in ('left', 'right'):
        foot = t.feet[leg]
        fdf = _fd(lambda x: MODEL.terms(x, v).feet[leg].pose, q)
        assert np.allclose(foot.jacobian, fdf, atol=1e-8)
        assert np.allclose(foot.velocity, foot.jacobian @ v)
        i = 2 * ('left', 'right').index(leg)
        assert np.allclose(foot.heel, t.point_position[i])
        assert np.allclose(foot.toe, t.point_position[i + 1])


@pytest.mark.parametrize('q, v', STATES[:6])
def test_bias_accelerations_match_finite_differences(q, v):
    """Jdot v: d/dt (J(q) v) along q' = v with v held constant."""
    eps = 1e-6
    t = MODEL.terms(q, v)
    tp, tm = MODEL.terms(q + eps * v, v), MODEL.terms(q - eps * v, v)
    pts = (tp.point_velocity - tm.point_velocity) / (2 * eps)
    kernel_acc = np.array([pt[6:8] for pt in MODEL.kernel(list(q), list(v))[2]])
    assert np.allclose(kernel_acc, pts, atol=1e-5)
    for leg in ('left', 'right'):
        fd = (tp.feet[leg].velocity - tm.feet[leg].velocity) / (2 * eps)
        assert np.allclose(t.feet[leg].bias_acceleration, fd, atol=1e-5)


def test_coriolis_matrix_identity():
    """h(q, v) - h(q, 0) = v^T-quadratic form consistent with dM/dt: v.(h-h0) = 0.5 v.Mdot v."""
    for q, v in STATES[:4]:
        eps = 1e-6
        mdot = (MODEL.terms(q + eps * v, v).mass_matrix
                - MODEL.terms(q - eps * v, v).mass_matrix) / (2 * eps)
        c = MODEL.terms(q, v).bias - MODEL.terms(q, 0 * v).bias
        assert v @ c == pytest.approx(0.5 * v @ mdot @ v, rel=1e-6, abs=1e-6)


def _rk4_energy_drift(q, v, dt, steps):
    def f(x):
        qq, vv = x[:9], x[9:]
        mm, h, _, _ = MODEL.kernel(list(qq), list(vv))
        return np.r_[vv, np.linalg.solve(np.array(mm), -np.array(h))]

    x = np.r_[q, v]
    e0 = MODEL.kinetic_energy(q, v) + MODEL.potential_energy(q)
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    e1 = MODEL.kinetic_energy(x[:9], x[9:]) + MODEL.potential_energy(x[:9])
    return abs(e1 - e0) / MODEL.kinetic_energy(q, v)


def test_energy_conserved_without_contact():
    """Free flight under gravity with zero torques, RK4 at 0.1 ms for 0.3 s.

    Drift bound 1e-8 of the initial kinetic energy: RK4's own error at this step is ~1e-12, so
    any inconsistency between M and h (a wrong Coriolis term) would show far above it.
    """
    q = standing_configuration(MODEL.params, 1.0, (0.05, -0.05), (0.5, 0.45))
    v = np.array([0.3, 0.5, 1.0, -3.0, 4.0, 2.0, 2.5, -1.5, 3.0])
    assert _rk4_energy_drift(q, v, 1e-4, 3000) < 1e-8


def test_points_are_the_sole_ends():
    q = standing_configuration(MODEL.params, 0.58, (0.1, -0.1), (0.0, 0.0))
    t = MODEL.terms(q, np.zeros(9))
    p = MODEL.params
    assert CONTACT_POINTS == ('l_heel', 'l_toe', 'r_heel', 'r_toe')
    assert np.allclose(t.point_position[:, 1], 0.0, atol=1e-12)
    assert np.allclose(t.point_position[:, 0], [0.1 - 0.05, 0.1 + 0.05, -0.15, -0.05])
    assert np.allclose(t.feet['left'].pose, [0.1, 0.0, 0.0], atol=1e-12)
    assert p.foot_length == 0.1


def test_float_terms_equal_terms():
    rng = np.random.default_rng(11)
    q, v = rng.normal(scale=0.4, size=9), rng.normal(size=9)
    a, b = MODEL.terms(q, v), MODEL.float_terms(q.tolist(), v.tolist())
    np.testing.assert_array_equal(a.mass_matrix, np.array(b.mass_matrix))
    np.testing.assert_array_equal(a.bias, np.array(b.bias))
    for leg in ('left', 'right'):
        for name in ('pose', 'velocity', 'jacobian', 'bias_acceleration'):
            np.testing.assert_array_equal(getattr(a.feet[leg], name),
                                          np.array(getattr(b.feet[leg], name)))
