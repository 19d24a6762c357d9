"""The UPS (5.15) and the estimate (5.22)-(5.24), pinned with hand-derived numbers."""

import casadi as ca
import numpy as np
import pytest

from seaway.diagnosis.setmembership.estimate import (
    EstimateSettings,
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


def _qp_cases(seed: int, n: int):
    """n random strictly convex QPs over the unit cube cut by sum(theta) <= 1.2."""
    rng = np.random.default_rng(seed)
    box = Polytope.box(np.zeros(3), np.ones(3))
    A = np.vstack([box.A, [[1.0, 1.0, 1.0]]])
    b = np.concatenate([box.b, [1.2]])
    for _ in range(n):
        M = rng.normal(size=(3, 3))
        yield M @ M.T + 0.1 * np.eye(3), rng.normal(size=3) * 3, A, b


def test_qp_matches_a_reference_solver():
    cp = pytest.importorskip("cvxpy")
    for P, q, A, b in _qp_cases(0, 10):
        x, _ = solve_qp(P, q, A, b, np.full(3, 0.2))
        z = cp.Variable(3)
        cp.Problem(cp.Minimize(cp.quad_form(z, P) + q @ z), [A @ z <= b]).solve(
            solver="CLARABEL")
        assert np.allclose(x, z.value, atol=1e-6)


def test_qp_warm_start_is_exact_and_rejects_wrong_guesses():
    # the active-set guess is accepted only when it passes the KKT check: a right guess
    # gives the cold-start solution in 0 iterations, a wrong one (a row that is not
    # active, an inactive-but-needed row left out, an index out of range) falls back
    for P, q, A, b in _qp_cases(3, 20):
        cold, _ = solve_qp(P, q, A, b, np.full(3, 0.2))
        active: list[int] = []
        first, _ = solve_qp(P, q, A, b, np.full(3, 0.2), active=active)
        assert np.allclose(first, cold, atol=1e-12)
        again, it = solve_qp(P, q, A, b, np.full(3, 0.2), active=list(active))
        assert it == 0 and np.allclose(again, cold, atol=1e-12)
        wrong = sorted(set(range(len(b))) - set(active))[:1]
        for guess in (wrong, [], [len(b) + 3]):
            x, _ = solve_qp(P, q, A, b, np.full(3, 0.2), active=list(guess))
            assert np.allclose(x, cold, atol=1e-9)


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


def test_regularizing_to_the_previous_estimate_holds_the_unexcited_directions():
    # (5.23)-(5.24) with theta_tilde = theta_hat_{t-1} (the default). The window
    # excites only theta_l - theta_r (sigma = sqrt(200)); the vertex centroid has
    # moved from (0.5, 0.5, 0.5) to (0.4, 0.4, 0.2) as the set shrank.
    assert EstimateSettings().regularize_to == "previous"
    g = np.array([1.0, -1.0, 0.0])
    gram, moment = 100.0 * np.outer(g, g), 100.0 * g * 0.4       # theta_l - theta_r = 0.4
    box = Polytope.box(np.zeros(3), np.ones(3))
    previous = np.array([0.7, 0.3, 0.6])
    centroid = np.array([0.4, 0.4, 0.2])
    reg, _ = estimate(gram, moment, box.A, box.b, centroid, previous, 10.0, 0.5)
    unreg, _ = estimate(gram, moment, box.A, box.b, centroid, centroid, 0.0, 0.0)
    to_centroid, _ = estimate(gram, moment, box.A, box.b, centroid, centroid, 10.0, 0.5)
    assert np.allclose(reg, previous, atol=1e-6)                  # stays put
    assert np.allclose(unreg, [0.6, 0.2, 0.2], atol=1e-6)         # jumps with the centroid
    assert np.allclose(to_centroid, [0.6, 0.2, 0.2], atol=1e-4)   # and so does this one
    # a weakly excited direction: sigma_b = 0.5, so lambda_b = 10 exp(-0.25) = 7.788 and
    # the step to the least-squares theta_b = 0.9 is shrunk by 0.25 / (0.25 + 7.788)
    gram = np.diag([400.0, 400.0, 0.25])
    ls = np.array([0.8, 0.3, 0.9])
    prev = np.array([0.8, 0.3, 0.5])
    reg, sigma = estimate(gram, gram @ ls, box.A, box.b, np.full(3, 0.5), prev, 10.0, 0.5)
    unreg, _ = estimate(gram, gram @ ls, box.A, box.b, np.full(3, 0.5), np.full(3, 0.5),
                        0.0, 0.0)
    lam_b = 10.0 * np.exp(-0.25)
    assert np.allclose(sigma, [20.0, 20.0, 0.5])
    assert np.isclose(reg[2], 0.5 + 0.4 * 0.25 / (0.25 + lam_b), atol=1e-6)   # 0.5124
    assert np.isclose(reg[2], 0.5124, atol=1e-4) and np.allclose(unreg, ls, atol=1e-6)
    assert np.allclose(reg[:2], ls[:2], atol=1e-3)
    # no bias at the fixed point: from the least-squares solution it does not move
    again, _ = estimate(gram, gram @ ls, box.A, box.b, np.full(3, 0.5), ls, 10.0, 0.5)
    assert np.allclose(again, ls, atol=1e-6)


def test_estimate_falls_back_to_clarabel_when_the_active_set_method_fails(monkeypatch):
    import seaway.diagnosis.setmembership.estimate as est_mod

    def no_convergence(*a, **k):
        raise RuntimeError("active-set QP did not converge")

    box = Polytope.box(np.zeros(3), np.ones(3))
    gram, moment = np.eye(3), np.array([2.0, 0.3, -1.0])     # unconstrained: (2, 0.3, -1)
    want, _ = estimate(gram, moment, box.A, box.b, np.full(3, 0.5), np.full(3, 0.5),
                       0.0, 0.0)
    monkeypatch.setattr(est_mod, "solve_qp", no_convergence)
    active = [0, 1]
    got, _ = est_mod.estimate(gram, moment, box.A, box.b, np.full(3, 0.5), np.full(3, 0.5),
                        0.0, 0.0, active=active)
    np.testing.assert_allclose(got, want, atol=1e-6)
    np.testing.assert_allclose(got, [1.0, 0.3, 0.0], atol=1e-6)   # clipped to the box
    assert active == []
