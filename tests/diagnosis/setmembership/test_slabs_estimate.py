"""The UPS (5.15) and the estimate (5.22)-(5.24), pinned with hand-derived numbers."""

import casadi as ca
import numpy as np
import pytest

from seaway.diagnosis.setmembership.estimate import (
    WindowedRegression,
    adaptive_regularization,
    estimate,
    solve_qp,
)
from seaway.diagnosis.setmembership.fps import Polytope
from seaway.diagnosis.setmembership.slabs import SlabBuilder


def _scalar_builder():
    x = ca.SX.sym("x", 1)
    f = ca.Function("half", [x], [0.5 * x])
    return SlabBuilder(f, lambda u: np.array([[float(u[0])]]), d_bar=[0.05], n_bar=[0.1],
                       enclosure="natural", angle_rows=())


def test_one_dimensional_slab_by_hand():
    # x+ = x/2 + u theta + d; y_prev = 2, y = 1.5, u = 1, n_bar = 0.1, d_bar = 0.05:
    # f over [1.9, 2.1] is [0.95, 1.05], so 1.5 - 1.05 - 0.15 <= theta <= 1.5 - 0.95 + 0.15
    b = _scalar_builder()
    s = b.ups(np.array([1.0]), np.array([2.0]), np.array([1.5]))
    assert np.allclose(s.lower, [0.3]) and np.allclose(s.upper, [0.7])
    assert s.contains(np.array([0.5])) and not s.contains(np.array([0.75]))
    # the noise-ignoring prior art: f(2) = 1, 1.5 - 1 -+ 0.05
    s0 = b.ups_noise_free(np.array([1.0]), np.array([2.0]), np.array([1.5]))
    assert np.allclose(s0.lower, [0.45]) and np.allclose(s0.upper, [0.55])
    # a larger input makes the slab thinner in theta (width 0.4 / u)
    s2 = b.ups(np.array([2.0]), np.array([2.0]), np.array([1.5]))
    assert np.allclose([s2.lower[0] / 2, s2.upper[0] / 2], [0.15, 0.35])


def test_zero_rows_of_G_are_no_constraint():
    x = ca.SX.sym("x", 2)
    f = ca.Function("id2", [x], [x])
    b = SlabBuilder(f, lambda u: np.array([[0.0], [1.0]]), [0.1, 0.1], [0.0, 0.0],
                    angle_rows=())
    s = b.ups(np.zeros(1), np.zeros(2), np.array([0.05, 0.5]))
    assert s.A.shape == (2, 1) and not s.inconsistent
    bad = b.ups(np.zeros(1), np.zeros(2), np.array([0.5, 0.5]))   # |0.5| > 0.1 on row 0
    assert bad.inconsistent


def test_qp_matches_a_reference_solver():
    cp = pytest.importorskip("cvxpy")
    rng = np.random.default_rng(0)
    box = Polytope.box(np.zeros(3), np.ones(3))
    A = np.vstack([box.A, [[1.0, 1.0, 1.0]]])
    b = np.concatenate([box.b, [1.2]])
    for _ in range(10):
        M = rng.normal(size=(3, 3))
        P = M @ M.T + 0.1 * np.eye(3)
        q = rng.normal(size=3) * 3
        x, _ = solve_qp(P, q, A, b, np.full(3, 0.2))
        z = cp.Variable(3)
        cp.Problem(cp.Minimize(cp.quad_form(z, P) + q @ z), [A @ z <= b]).solve(
            solver="CLARABEL")
        assert np.allclose(x, z.value, atol=1e-6)


def test_noise_free_data_recovers_theta():
    rng = np.random.default_rng(1)
    theta = np.array([0.9, 0.2, 0.6])
    reg = WindowedRegression(50, np.ones(4))
    for _ in range(30):
        G = rng.normal(size=(4, 3))
        reg.add(G, G @ theta, np.ones(4, dtype=bool))
    gram, moment = reg.normal_equations(3)
    box = Polytope.box(np.zeros(3), np.ones(3))
    est, sigma = estimate(gram, moment, box.A, box.b, np.full(3, 0.5), np.full(3, 0.5),
                          lambda_max=10.0, alpha=0.5)
    assert np.allclose(est, theta, atol=1e-3)
    assert sigma.min() > 3.0


def test_regularization_acts_in_the_unexcited_direction_only():
    # data only on theta_l - theta_r; theta_b and theta_l + theta_r are unexcited
    G = np.array([[1.0, -1.0, 0.0]])
    Lam, sigma = adaptive_regularization(G.T @ G * 100, lambda_max=2.0, alpha=1.0)
    v = np.array([1.0, -1.0, 0.0]) / np.sqrt(2)
    assert np.isclose(v @ Lam @ v, 2.0 * np.exp(-np.sqrt(200.0)))   # sigma = sqrt(200)
    assert np.allclose(Lam @ np.array([0, 0, 1.0]), [0, 0, 2.0])     # sigma = 0: lambda_bar
    assert np.allclose(sorted(sigma), [0, 0, np.sqrt(200)], atol=1e-9)
    box = Polytope.box(np.zeros(3), np.ones(3))
    est, _ = estimate(G.T @ G * 100, G.T @ np.array([0.4]) * 100, box.A, box.b,
                      np.full(3, 0.5), np.full(3, 0.5), 2.0, 1.0)
    assert np.isclose(est[0] - est[1], 0.4, atol=1e-3)
    assert np.isclose(est[0] + est[1], 1.0, atol=1e-3) and np.isclose(est[2], 0.5)


def test_window_forgets():
    reg = WindowedRegression(2, np.ones(1))
    for g in (1.0, 2.0, 3.0):
        reg.add(np.array([[g, 0, 0]]), np.array([g]), np.ones(1, dtype=bool))
    gram, _ = reg.normal_equations(3)
    assert np.isclose(gram[0, 0], 4.0 + 9.0) and len(reg) == 2
    reg.reset()
    assert len(reg) == 0
