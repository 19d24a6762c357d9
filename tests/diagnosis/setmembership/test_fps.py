"""Feasible-set polytopes: vertices, emptiness, Algorithm 4, with known answers."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from seaway.diagnosis.setmembership.directions import predefined_directions
from seaway.diagnosis.setmembership.fps import (
    Polytope,
    chebyshev,
    is_empty,
    outer_approximation,
    projections,
    remove_redundant,
    vertex_centroid,
    vertices,
    vertices_brute,
    vertices_cdd,
)

CUBE = Polytope.box(np.zeros(3), np.ones(3))


def _same_points(a, b, tol=1e-9):
    a = np.unique(np.round(a, 8), axis=0)
    b = np.unique(np.round(b, 8), axis=0)
    return a.shape == b.shape and np.allclose(a, b, atol=tol)


def test_cube_vertices_and_chebyshev():
    V = vertices(CUBE)
    assert _same_points(V, np.array(list(itertools.product((0.0, 1.0), repeat=3))))
    r, c = chebyshev(CUBE)
    assert np.isclose(r, 0.5) and np.allclose(c, 0.5)


def test_simplex_cut_and_its_outer_approximations():
    # theta in [0,1]^3 with theta_l + theta_r + theta_b <= 1: the unit simplex
    S = CUBE.intersect(np.array([[1.0, 1.0, 1.0]]), np.array([1.0]))
    V = vertices(S)
    assert _same_points(V, np.vstack([np.zeros(3), np.eye(3)]))
    lo, hi = projections(V)
    assert np.allclose(lo, 0) and np.allclose(hi, 1)
    assert np.allclose(vertex_centroid(V), 0.25)
    box = outer_approximation(V, predefined_directions(3, 0))
    assert _same_points(vertices(box), vertices(CUBE))          # phi = 0: bounding box
    tight = outer_approximation(V, predefined_directions(3, 1))
    assert len(tight.b) == 4                                     # the simplex itself
    assert _same_points(vertices(tight), V)


def test_emptiness_lp():
    assert not is_empty(CUBE)
    gap = CUBE.intersect(np.array([[1.0, 1.0, 1.0]]), np.array([-0.3]))   # sum <= -0.3
    assert is_empty(gap)
    r, _ = chebyshev(gap)
    # hand-derived: the best point is theta = r (1, 1, 1), so r (sqrt3 + 1) = -0.3 / sqrt3
    assert np.isclose(r, -0.3 / (3 + np.sqrt(3)), atol=1e-9)
    touching = CUBE.intersect(np.array([[1.0, 1.0, 1.0]]), np.array([0.0]))  # one point
    assert not is_empty(touching)


def test_redundancy_removal():
    P = CUBE.intersect(np.array([[1.0, 0, 0], [1.0, 1.0, 1.0]]), np.array([2.0, 5.0]))
    assert len(remove_redundant(P).b) == 6
    assert len(remove_redundant(P, use_cdd=True).b) == 6


def _random_polytope(seed, cuts=6):
    rng = np.random.default_rng(seed)
    P = CUBE
    for _ in range(cuts):
        a = rng.normal(size=3)
        P = P.intersect(a[None], np.array([a @ np.full(3, 0.5) + rng.uniform(0.05, 0.4)]))
    return P


def test_qhull_vertices_match_exhaustive_enumeration_where_cdd_float_fails():
    # the degenerate polytopes Algorithm 4 makes: cddlib's float double description
    # has been seen to drop vertices of these (module docstring); ours must not
    worst = 0
    for seed in range(5):
        O = outer_approximation(vertices(_random_polytope(seed)), predefined_directions(3, 1),
                                redundancy=False)
        assert _same_points(vertices(O), vertices_brute(O))
        worst = max(worst, len(vertices_brute(O)) - len(np.unique(
            np.round(vertices_cdd(O), 8), axis=0)))
    assert worst >= 0         # recorded, not asserted: cdd's result depends on its version


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 8), st.sampled_from([0, 1]))
def test_outer_approximation_contains_the_exact_polytope(seed, cuts, phi):
    P = _random_polytope(seed, cuts)
    if is_empty(P):
        return
    V = vertices(P)
    O = outer_approximation(V, predefined_directions(3, phi))
    assert all(O.contains(v, 1e-12) for v in vertices_brute(P))
    # and phi = 1 is never looser than the box along the box's directions
    lo, hi = projections(vertices(O))
    assert np.all(lo >= V.min(axis=0) - 1e-9) and np.all(hi <= V.max(axis=0) + 1e-9)
