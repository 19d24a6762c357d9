"""The contingency RAMPC problem (6.7): a solved plan satisfies every printed condition."""

import copy
import dataclasses

import numpy as np
import pytest

from seaway.planning.backends import IpoptBackend, SolveStatus, WarmStart
from seaway.planning.problem import MPCCWeights, ProblemSize
from seaway.planning.rampc import design as tube
from seaway.planning.rampc.forces import FORCE_THRUSTER
from seaway.planning.rampc.linearization import error_model
from seaway.planning.rampc.problem import (
    CONTINGENCY,
    PLANS,
    RAMPCProblem,
    fault_box,
    terminal_slopes,
)
from seaway.planning.rampc.rti import RAMPCRTIBackend

N = 4


@pytest.fixture(scope="module")
def solved(model, quiet_designs):
    d = quiet_designs["primary"]
    prob = RAMPCProblem(model, ProblemSize(horizon=N, max_ships=2), MPCCWeights(),
                        quiet_designs)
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
    return prob, res, theta_bar, eta, L, lv, (p, lbw, ubw, prob.pack(guess))


def _frame_G(em, x, f, theta, psi_next):
    G = np.asarray(em.G(x, f, theta))
    c, s = np.cos(psi_next), np.sin(psi_next)
    G[:2] = np.array([[c, s], [-s, c]]) @ G[:2]
    return G


def _boxes(theta_bar, eta):
    return {"primary": (theta_bar, eta),
            **{plan: fault_box(i) for i, plan in enumerate(CONTINGENCY)}}


@pytest.fixture(scope="module")
def solved_rti(solved):
    """The same instance with the real-time backend, cold (iterated to convergence)."""
    prob, _, *_, (p, lbw, ubw, w0) = solved
    backend = RAMPCRTIBackend(prob)
    return backend, backend.solve(p, lbw, ubw, WarmStart(w0))


def test_plans_satisfy_the_tube_conditions(solved, model, quiet_designs):
    prob, res, theta_bar, eta, L, lv, _ = solved
    _check_conditions(prob, res, model, quiet_designs, theta_bar, eta, lv)


def test_rti_plans_satisfy_the_tube_conditions(solved, solved_rti, model, quiet_designs):
    prob, _, theta_bar, eta, L, lv, _ = solved
    _check_conditions(prob, solved_rti[1], model, quiet_designs, theta_bar, eta, lv)


def test_rti_converges_to_the_reference(solved, solved_rti):
    """Cold, the SQP iterations reach IPOPT's optimum of (6.7): same cost, same plans."""
    prob, ref, *_ = solved
    res = solved_rti[1]
    assert res.cost == pytest.approx(ref.cost, rel=1e-3, abs=1e-3)
    for plan in PLANS:
        # the contingency plans cost 1 % of the primary's: flatter, less sharply located
        tol = 2e-3 if plan == "primary" else 1e-2
        a, b = prob.unpack(res.w, plan), prob.unpack(ref.w, plan)
        np.testing.assert_allclose(a["z"], b["z"], atol=tol, err_msg=plan)
        fa, fb = (a["f"], b["f"]) if plan == "primary" else (a["f"][:1], b["f"][:1])
        np.testing.assert_allclose(fa, fb, atol=2e-2, err_msg=plan)
    assert res.max_violation < 1e-6


def _check_conditions(prob, res, model, quiet_designs, theta_bar, eta, lv):
    assert res.status is SolveStatus.OK, res.status
    em = error_model(model, prob.size.dk_s, quiet_designs["primary"].settings.substeps)
    f0 = prob.unpack(res.w, "primary")["f"][0]
    for plan, (th, box) in _boxes(theta_bar, eta).items():
        d = quiet_designs[plan]
        force_rows = [j for j in range(len(d.l_s)) if not np.any(d.L_s[j, :6])]
        vel_rows = [j for j in range(len(d.l_s)) if not np.any(d.L_s[j, 6:])]
        v = prob.unpack(res.w, plan)
        Z, F, D, W = v["z"], v["f"], v["delta"], v["w"]
        np.testing.assert_allclose(F[0], f0, atol=1e-8)                   # (6.7j)
        assert D[0] == pytest.approx(min(d.n_bar, d.delta_bar))           # (6.7b)
        for k in range(N):
            xn = np.asarray(em.step(Z[k, :6], F[k], th)).ravel()
            np.testing.assert_allclose(Z[k + 1, :6], xn, atol=1e-6)        # (6.7c)
            assert D[k + 1] == pytest.approx(d.rho * D[k] + W[k], abs=1e-6)  # (6.7d)
            assert W[k] >= d.mixed_uncertainty(box, F[k], prob.t_bar) - 1e-6  # (6.7e)
            for j in force_rows:                                           # (6.7f)
                assert d.L_s[j, 6:] @ F[k] + d.eps_s[j] * D[k] <= d.l_s[j] + 1e-6
        for k in range(1, N + 1):
            for j in vel_rows:
                assert d.L_s[j, :6] @ Z[k, :6] + d.eps_s[j] * D[k] <= d.l_s[j] + 1e-6
            # (6.7g): -y_k + eps_o delta_k <= 3
            assert -Z[k, 1] + d.eps_o * D[k] <= lv[k - 1, 0] + 1e-6
        assert D.max() <= d.delta_bar + 1e-9                               # (6.7h)


def test_input_gains_bound_the_parametric_term(model, quiet_design):
    """(6.7e) rests on ||G~_i(x, f, theta)||_P <= c_i ||f_(i)||: check it on fresh samples
    at random headings, velocities, forces and theta (not the design's samples)."""
    d = quiet_design
    em = error_model(model, d.settings.dt_s, d.settings.substeps)
    rng = np.random.default_rng(5)
    Lc = np.linalg.cholesky(d.P)
    idx = np.asarray(FORCE_THRUSTER)
    worst = np.zeros(3)
    forces = tube._force_samples(model, d.settings, 300, rng)      # in the force polytope
    for f in forces:
        x = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 1.3),
                      rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)])
        th = rng.uniform(0, 1, 3)
        psi_next = float(np.asarray(em.step(x, f, th)).ravel()[2])
        cols = np.linalg.norm(Lc.T @ _frame_G(em, x, f, th, psi_next), axis=0)
        fi = np.array([np.linalg.norm(f[idx == i]) for i in range(3)])
        worst = np.maximum(worst, cols / (d.c_G * fi))
    assert np.all(worst <= 1.0), worst
    assert np.all(worst >= 0.6), worst          # and the bound is not loose


def test_contingency_plans_keep_their_thruster_idle(solved, quiet_design):
    """A contingency plan leaves its thruster idle after the shared first input, so from
    k = 1 on its tube grows by d_bar alone."""
    prob, res, *_ = solved
    idx = np.asarray(FORCE_THRUSTER)
    for i, plan in enumerate(CONTINGENCY):
        v = prob.unpack(res.w, plan)
        assert np.abs(v["f"][1:, idx == i]).max() <= 1e-9, (plan, v["f"][1:, idx == i])
        np.testing.assert_allclose(v["w"][1:], prob.designs[plan].d_bar, atol=2e-3)


def test_terminal_cost_is_the_contouring_growth_past_the_horizon(solved):
    """The terminal cost sums the growth of (3.11) over the M = lookahead / dk stages after
    the horizon, the terminal pose moving on at its velocity along a straight path; with
    6.25 s at 0.25 s (off by default) M = 25 and, for a heading error of 0.1 rad at
    k_psi = 1 m/s, q_ec h^2 sum j^2 (0.1)^2 = 10 * 0.0625 * 5525 * 0.01 = 34.53125. With
    the slopes of ``terminal_slopes`` at the pose's own surge and heading it is exact at
    any heading error; a stopped vessel heading across the path costs nothing."""
    prob = copy.copy(solved[0])
    prob.rweights = dataclasses.replace(prob.rweights, terminal_lookahead_s=6.25)
    dk, q_ec = prob.size.dk_s, prob.weights.q_ec
    M = round(prob.rweights.terminal_lookahead_s / dk)
    assert M == 25
    r = np.array([2.0, 1.0, 0.3, 5.0])                         # (x, y, chi, s)

    def terminal(z, k):
        return float(prob.stage_cost(z, None, r, 1.0, 0.0, 1.0, k)) - float(
            prob.stage_cost(z, np.zeros(5), r, 1.0, 0.0))       # minus the stage terms

    on_path = np.array([r[0], r[1], r[2] + 0.1, 1.0, 0.0, 0.0, r[3]])
    assert terminal(on_path, (1.0, 1.0)) == pytest.approx(34.53125, rel=1e-9)
    # left of the path, turning towards it by 0.6 rad, with some sway
    chi, psi, u, v = r[2], r[2] - 0.6, 0.9, 0.05
    normal = np.array([-np.sin(chi), np.cos(chi)])
    p = r[:2] + 0.4 * normal

    def e_c(q):
        return np.sin(chi) * (q[0] - r[0]) - np.cos(chi) * (q[1] - r[1])

    z = np.array([p[0], p[1], psi, u, v, 0.0, r[3]])
    vel = np.array([u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)])
    growth = [e_c(p + j * dk * vel) - e_c(p) for j in range(1, M + 1)]
    expected = q_ec * float(np.sum(np.square(growth)))
    assert terminal(z, terminal_slopes(u, psi - chi)) == pytest.approx(expected, rel=1e-9)
    stopped = np.array([p[0], p[1], chi + 1.6, 0.0, 0.0, 0.0, r[3]])
    assert terminal(stopped, terminal_slopes(0.0, 1.6)) == pytest.approx(0.0, abs=1e-12)
