"""The contingency RAMPC problem (6.7): a solved plan satisfies every printed condition."""

import numpy as np
import pytest

from seaway.planning.backends import IpoptBackend, SolveStatus, WarmStart
from seaway.planning.problem import MPCCWeights, ProblemSize
from seaway.planning.rampc.linearization import error_model
from seaway.planning.rampc.problem import PLANS, RAMPCProblem

N = 4


@pytest.fixture(scope="module")
def solved(model, quiet_design):
    d = quiet_design
    prob = RAMPCProblem(model, ProblemSize(horizon=N, max_ships=2), MPCCWeights(), d)
    dk = prob.size.dk_s
    s_hat = 0.8 * dk * np.arange(N + 1)
    ref = np.vstack([s_hat, np.zeros(N + 1), np.zeros(N + 1), s_hat])
    L = np.zeros((N, 1, 3))
    L[:, 0, 1] = -1.0                       # -y <= 3: stay left of y = -3
    lv = np.full((N, 1), 3.0)
    theta_bar, eta = np.array([0.9, 1.0, 1.0]), np.array([0.1, 0.0, 0.0])
    p = prob.parameters(theta_bar, eta, 1.0, 1000.0, ref, L, lv)
    z0 = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0])
    lbw, ubw = prob.bounds(z0)
    guess = {}
    for plan in PLANS:
        Z = np.tile(z0, (N + 1, 1))
        Z[:, 0] = Z[:, 6] = s_hat
        guess[plan] = {"z": Z, "f": np.tile([3.0, 0, 3.0, 0, 0], (N, 1)),
                       "delta": np.full(N + 1, d.n_bar), "w": np.full(N, d.d_bar)}
    backend = IpoptBackend(prob, max_wall_time_s=60.0, max_iter=500)
    res = backend.solve(p, lbw, ubw, WarmStart(prob.pack(guess)))
    return prob, res, theta_bar, eta, L, lv


def _frame_G(em, x, f, theta, psi_next):
    G = np.asarray(em.G(x, f, theta))
    c, s = np.cos(psi_next), np.sin(psi_next)
    G[:2] = np.array([[c, s], [-s, c]]) @ G[:2]
    return G


def test_plans_satisfy_the_tube_conditions(solved, model, quiet_design):
    prob, res, theta_bar, eta, L, lv = solved
    d = quiet_design
    assert res.status is SolveStatus.OK, res.status
    em = error_model(model, prob.size.dk_s, d.settings.substeps)
    a, c = (prob.unpack(res.w, plan) for plan in PLANS)
    np.testing.assert_allclose(a["f"][0], c["f"][0], atol=1e-8)           # (6.7j)
    Lc = np.linalg.cholesky(d.P)
    force_rows = [j for j in range(len(d.l_s)) if not np.any(d.L_s[j, :6])]
    vel_rows = [j for j in range(len(d.l_s)) if not np.any(d.L_s[j, 6:])]
    for plan, th in (("primary", theta_bar), ("contingency", np.ones(3))):
        v = prob.unpack(res.w, plan)
        Z, F, D, W = v["z"], v["f"], v["delta"], v["w"]
        assert D[0] == pytest.approx(min(d.n_bar, d.delta_bar))           # (6.7b)
        for k in range(N):
            xn = np.asarray(em.step(Z[k, :6], F[k], th)).ravel()
            np.testing.assert_allclose(Z[k + 1, :6], xn, atol=1e-6)        # (6.7c)
            assert D[k + 1] == pytest.approx(d.rho * D[k] + W[k], abs=1e-6)  # (6.7d)
            norms = np.linalg.norm(Lc.T @ _frame_G(em, Z[k, :6], F[k], th, Z[k + 1, 2]),
                                   axis=0)
            fn = np.linalg.norm(F[k])
            if plan == "primary":
                bound = d.d_bar + eta @ norms + d.curv_bar * eta.max() ** 2 * fn
            else:
                bound = d.d_bar + d.curv_fault * fn + norms.max()
            assert W[k] >= bound - 1e-6                                    # (6.7e)
            for j in force_rows:                                           # (6.7f)
                assert d.L_s[j, 6:] @ F[k] + d.eps_s[j] * D[k] <= d.l_s[j] + 1e-6
        for k in range(1, N + 1):
            for j in vel_rows:
                assert d.L_s[j, :6] @ Z[k, :6] + d.eps_s[j] * D[k] <= d.l_s[j] + 1e-6
            # (6.7g): -y_k + eps_o delta_k <= 3
            assert -Z[k, 1] + d.eps_o * D[k] <= lv[k - 1, 0] + 1e-6
        assert D.max() <= d.delta_bar + 1e-9                               # (6.7h)


def test_contingency_tube_is_wider(solved):
    prob, res, *_ = solved
    a, c = (prob.unpack(res.w, plan) for plan in PLANS)
    # the contingency plan covers any single fault, the primary only theta_bar +- eta
    assert c["delta"][-1] > a["delta"][-1]
