"""Observer gain, discrete thresholds (4.7)-(4.16) and the healthy inequality."""

import itertools

import numpy as np
import pytest
from fdi_helpers import FORCE, NOISE, VertexSignal, run, straight, weave

from seaway.diagnosis.active import ActiveFDISettings
from seaway.diagnosis.active.gain import Envelope, drift_jacobian_function, lipschitz_bound
from seaway.diagnosis.active.observer import ResidualGenerator
from seaway.sim.faults import Fault


def test_lipschitz_bound_encloses_sampled_jacobians(model):
    env = Envelope()
    bound = lipschitz_bound(model, env, splits=2)
    J = drift_jacobian_function(model)
    lo, hi = env.box()
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo, hi, (400, 6))
    corners = [np.array([0, 0, p, a, b, c]) for p, a, b, c in
               itertools.product([lo[2], 0.0, hi[2]], [lo[3], hi[3]], [lo[4], hi[4]],
                                 [lo[5], hi[5]])]
    sampled = np.max([np.abs(np.asarray(J(x))) for x in [*pts, *corners]], axis=0)
    assert np.all(sampled <= bound.abs_jacobian + 1e-12)
    # positions enter f nowhere; psi only the position rows (R(psi) nu); r only psi' = r
    assert np.all(bound.abs_jacobian[:, :2] == 0)
    assert np.all(bound.abs_jacobian[2:, 2] == 0)
    assert bound.abs_jacobian[2, 5] == pytest.approx(1.0)
    # position rows by hand: |d/dpsi (u cos - v sin)| <= |u| + |v| = 1.4 + 0.4, plus 1 + 1
    assert bound.rows[0] == pytest.approx(3.8, abs=1e-9)


def test_gain_is_above_the_lipschitz_bound_and_discretized_exactly(model):
    gen = ResidualGenerator(model, 0.1, NOISE, FORCE, "force")
    d = gen.design
    assert np.all(d.lam > d.lipschitz.rows)
    np.testing.assert_allclose(d.lam, 1.2 * d.lipschitz.rows)
    np.testing.assert_allclose(d.phi, np.exp(-0.1 * d.lam))
    np.testing.assert_allclose(d.gain, 1 - d.phi)
    with pytest.raises(ValueError):
        ActiveFDISettings(gain_margin=1.0)


def test_threshold_recursion_by_hand(model):
    """Two samples of alpha[k+1] = Phi alpha[k], beta[k+1] = Phi beta[k] + xi[k],
    eps_bar = alpha + beta + n_bar, with xi recomputed independently."""
    gen = ResidualGenerator(model, 0.1, NOISE, np.zeros(6), "state")
    phi, nb = gen.design.phi, NOISE
    y0 = np.array([1.0, 2.0, 0.1, 0.9, 0.02, 0.05])
    u = np.array([4.0, 4.0, 0.0, 0.0, 0.0])
    gen.start(y0)
    np.testing.assert_allclose(gen.threshold, 2 * nb)          # alpha0 = n_bar, beta0 = 0
    xi0 = gen.xi(u, y0, y0)
    y1 = model.step(y0, u, 0.1) + 0.5 * nb
    eps1, bar1 = gen.step(u, y0, y1)
    np.testing.assert_allclose(bar1, phi * nb + xi0 + nb)
    # the observer started at y0, so its first prediction is the model step from y0
    np.testing.assert_allclose(eps1, 0.5 * nb, atol=1e-12)
    x_hat1 = gen.x_hat.copy()
    xi1 = gen.xi(u, y1, x_hat1)
    _, bar2 = gen.step(u, y1, model.step(y1, u, 0.1))
    np.testing.assert_allclose(bar2, phi ** 2 * nb + phi * xi0 + xi1 + nb)
    # xi = K n_bar + interval part, and the interval part is at least the sampled spread
    h = gen._inc_fun
    rng = np.random.default_rng(1)
    spread = np.max([np.abs(h(y1 + rng.uniform(-1, 1, 6) * nb, u) - h(x_hat1, u))
                     for _ in range(300)], axis=0)
    assert np.all(xi1 - gen.design.gain * nb >= spread)


@pytest.mark.parametrize("enters,seed", [("force", 0), ("force", 1), ("state", 2)])
def test_healthy_inequality_holds_at_every_step(model, enters, seed):
    """(4.16) with noise and disturbance at the vertices of their bounds: |eps| <= eps_bar
    and the true error |x - x_hat| <= alpha + beta (4.14) at every sample, no alarm."""
    dist = FORCE if enters == "force" else np.array([0.002, 0.002, 4e-4, 0.002, 0.002, 0.002])
    res, diag = run(model, weave() if seed % 2 else straight(), 15.0, seed=seed,
                    noise=VertexSignal(NOISE), disturbance=VertexSignal(dist), enters=enters)
    h = diag.history
    assert np.all(np.abs(h["eps"]) <= h["epsbar"])
    err = res.x[1:] - h["x_hat"]
    err[:, 2] = np.remainder(err[:, 2] + np.pi, 2 * np.pi) - np.pi
    bound = h["epsbar"] - NOISE
    assert np.all(np.abs(err) <= bound)
    assert not res.detected.any()
    # the inequality is not vacuous: the residual uses a good share of its threshold
    assert np.max(np.abs(h["eps"]) / h["epsbar"]) > 0.3


def test_fault_hypothesis_enclosure_holds_for_the_faulty_thruster(model):
    """The any-theta_r enclosure used for E_v^R contains the residual under a right fault;
    the any-theta_l one is left (refuted) somewhere."""
    res, diag = run(model, weave(), 9.0, [Fault("right", 0.2, 3.0)])
    gen = diag.residuals
    assert gen.hypothesis_bounds() == {}
    # replay: start both hypotheses at the fault and check the residuals against them
    from seaway.diagnosis.active import ActiveDiagnoser
    cfg = res.config
    d2 = ActiveDiagnoser.for_run(model, cfg)
    g2 = d2.residuals
    g2.start(res.y[0])
    out_r, out_l = 0, 0
    for k in range(1, len(res.t)):
        eps, _ = g2.step(res.u[k - 1], res.y[k - 1], res.y[k])
        if k == 30:
            g2.start_hypothesis("right", eps)
            g2.start_hypothesis("left", eps)
        elif k > 30:
            b = g2.hypothesis_bounds()
            out_r += int(np.any((eps < b["right"][0]) | (eps > b["right"][1])))
            out_l += int(np.any((eps < b["left"][0]) | (eps > b["left"][1])))
    assert out_r == 0
    assert out_l > 0
