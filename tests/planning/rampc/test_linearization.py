"""The force-input model and the error-dynamics Jacobians of the tube design."""

import numpy as np
import pytest

from seaway.planning.rampc.forces import (
    azimuth_polygon,
    cartesian_dynamics,
    force_box,
    forces_of_inputs,
    inputs_of_forces,
    reachable,
)
from seaway.planning.rampc.linearization import GRID_NAMES, error_model, frame_error


@pytest.fixture(scope="module")
def em(model):
    return error_model(model, 0.25, 1)


def test_force_inputs_give_the_models_dynamics(model):
    """xdot(x, f(u), theta) of the force-input model = the model's own f_cont(x, u, theta)."""
    fc = cartesian_dynamics(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.normal(size=6)
        u = np.array([rng.uniform(-4, 8), rng.uniform(-4, 8), rng.uniform(-2, 2),
                      rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)])
        th = rng.uniform(0, 1, 3)
        td = rng.normal(size=3)
        a = np.asarray(fc(x, forces_of_inputs(u), th, td)).ravel()
        np.testing.assert_allclose(a, model.xdot(x, u, th, td), atol=1e-12)
        back = inputs_of_forces(forces_of_inputs(u), model.params)
        np.testing.assert_allclose(forces_of_inputs(back), forces_of_inputs(u), atol=1e-12)


def test_forward_port_force_yaws_to_starboard(model):
    # port azimuth at y = -0.078 m pushing forward: N = w_lr Fx_l > 0, clockwise = starboard
    xd = np.asarray(cartesian_dynamics(model)(np.zeros(6), [1, 0, 0, 0, 0], [1, 1, 1],
                                              [0, 0, 0])).ravel()
    assert xd[5] > 0


def test_azimuth_polygon_is_reachable(model):
    p = model.params
    A, b = azimuth_polygon(p)
    # the polygon holds full forward thrust and 1 N of reverse thrust, nothing unreachable
    assert np.all(A @ np.array([[8.0, -1.0], [0.0, 0.0]]) <= (b + 1e-9)[:, None])
    rng = np.random.default_rng(2)
    pts = rng.uniform(-9, 9, (20000, 2))
    inside = (pts @ A.T <= b).all(axis=1)
    assert inside.sum() > 1000
    assert reachable(pts[inside, 0], pts[inside, 1], p).all()
    # a polygon reaching too far sideways behind the beam is refused
    with pytest.raises(ValueError, match="leaves the reachable set"):
        azimuth_polygon(p, reverse=(1.0, 3.9))
    Af, bf = force_box(p)
    assert Af.shape == (2 * len(b) + 2, 5) and np.all(Af @ [8, 0, 8, 0, 2] <= bf + 1e-9)


def test_batched_jacobians_equal_pointwise(em):
    rng = np.random.default_rng(0)
    g = rng.uniform(-1, 1, (4, len(GRID_NAMES)))
    th = rng.uniform(0, 1, (4, 3))
    A, B = em.jacobians(g, th)
    for i in range(4):
        a, b = em.jac(g[i], th[i])
        np.testing.assert_allclose(A[i], np.asarray(a), atol=1e-14)
        np.testing.assert_allclose(B[i], np.asarray(b), atol=1e-14)


def test_frame_error_step_is_linearized_by_jacobians(em):
    """e+ = T(psi_bar+)(x+ - x_bar+) ~ A~ e + B~ df, for any heading of the nominal."""
    rng = np.random.default_rng(1)

    def step(x, f, th):
        return np.asarray(em.step(x, f, th)).ravel()

    for psi in (-2.5, 0.3, 3.0):
        xb = np.array([3.0, -2.0, psi, 0.8, 0.1, -0.2])
        fb = np.array([4.0, 1.0, 3.0, -0.5, 0.5])
        th = np.array([1.0, 0.0, 1.0])
        e = rng.normal(size=6) * 1e-4
        df = rng.normal(size=5) * 1e-4
        c, s = np.cos(psi), np.sin(psi)
        x = xb.copy()
        x[:2] += np.array([[c, -s], [s, c]]) @ e[:2]
        x[2:] += e[2:]
        e_next = frame_error(step(x, fb + df, th), step(xb, fb, th))[0]
        A, B = em.jac(np.concatenate([[0.0], xb[3:], fb]), th)
        lin = np.asarray(A) @ e + np.asarray(B) @ df
        np.testing.assert_allclose(e_next, lin, atol=1e-7)
        assert np.linalg.norm(e_next - lin) < 1e-2 * np.linalg.norm(lin)
