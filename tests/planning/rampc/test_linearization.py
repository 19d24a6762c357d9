"""The error-dynamics Jacobians match the nonlinear split model in the nominal body frame."""

import numpy as np
import pytest

from seaway.planning.rampc.linearization import GRID_NAMES, error_model, frame_error


@pytest.fixture(scope="module")
def em(model):
    return error_model(model, 0.25, 1)


def test_batched_jacobians_equal_pointwise(em):
    rng = np.random.default_rng(0)
    g = rng.uniform(-1, 1, (4, len(GRID_NAMES)))
    th = rng.uniform(0, 1, (4, 3))
    A, B = em.jacobians(g, th)
    for i in range(4):
        a, b = em.jac(g[i], th[i])
        np.testing.assert_allclose(A[i], np.asarray(a), atol=1e-14)
        np.testing.assert_allclose(B[i], np.asarray(b), atol=1e-14)


def test_frame_error_step_is_linearized_by_jacobians(em, model):
    """e+ = T(psi_bar+)(x+ - x_bar+) ~ A~ e + B~ du, for any heading of the nominal."""
    sp = model.split(0.25, 1)
    rng = np.random.default_rng(1)

    def step(x, u, th):
        return np.asarray(sp.f(x)).ravel() + np.asarray(sp.G(u)).reshape(6, 3) @ th

    for psi in (-2.5, 0.3, 3.0):
        xb = np.array([3.0, -2.0, psi, 0.8, 0.1, -0.2])
        ub = np.array([4.0, 3.0, 0.5, 0.2, -0.1])
        th = np.array([1.0, 0.0, 1.0])
        e = rng.normal(size=6) * 1e-4
        du = rng.normal(size=5) * 1e-4
        c, s = np.cos(psi), np.sin(psi)
        x = xb.copy()
        x[:2] += np.array([[c, -s], [s, c]]) @ e[:2]
        x[2:] += e[2:]
        e_next = frame_error(step(x, ub + du, th), step(xb, ub, th))[0]
        phi = em.heading_increment(xb[3:], ub, th)[0]
        A, B = em.jac(np.concatenate([[0.0], xb[3:], ub, [phi]]), th)
        lin = np.asarray(A) @ e + np.asarray(B) @ du
        np.testing.assert_allclose(e_next, lin, atol=1e-7)
        assert np.linalg.norm(e_next - lin) < 1e-2 * np.linalg.norm(lin)
