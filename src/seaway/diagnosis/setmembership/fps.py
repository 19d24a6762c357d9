"""The feasible parameter set Theta_t (section 5.5, (5.16)-(5.20), Algorithm 4).

Polytopes are H-representations ``A theta <= b`` held as :class:`Polytope`.

- (5.17)/(5.20): Theta_t = Theta_bar_{t-1} ∩ Delta_t is the concatenation of the
  inequalities (:meth:`Polytope.intersect`).
- The vertices of Theta_t (:func:`vertices`). cddlib's double description method
  (pycddlib-standalone ships only its floating-point build) proved unreliable on the
  polytopes Algorithm 4 makes: each of their vertices is the support point of several
  directions, so many facets pass through one point, and cddlib's float DD then drops
  vertices (measured: 6 of the 30 vertices of a phi = 1 outer approximation, in 3 of 5
  random cases; tests/diagnosis/setmembership/test_fps.py keeps the case). The
  vertices therefore come from Qhull's half-space intersection (scipy) about the
  interior point the emptiness LP returns, which merges degenerate facets robustly,
  and, for sets too thin for Qhull, from exhaustive enumeration of the p-subsets of
  facets (:func:`vertices_brute`, also the tests' oracle). cddlib does the LPs: the
  emptiness test and the LP-based redundancy removal (:func:`remove_redundant`) where
  Qhull cannot be used.
- Emptiness is decided by one LP (cddlib's simplex): the largest ball inside the
  polytope, max r s.t. a_i theta + ||a_i|| r <= b_i (:func:`chebyshev`). The set is
  empty when r* < 0; it is declared empty only when r* < -``tol``, so rounding can
  never raise a false alarm, and r* itself is reported (a signed "depth").
- Algorithm 4 outer-approximates Theta_t by the polytope whose facets have the
  predefined normals E of Algorithm 3 and are supported by Theta_t's vertices:
  h_bar_i = max_j e_i' v_j. (Line 9 as printed stores the vertex v_bar_i as the row
  of H_bar; the facet normal e_i is meant: H_bar = E.) Since a linear function
  attains its maximum over a polytope at a vertex, Theta_t ⊆ Theta_bar_t exactly;
  a relative pad of ``pad`` keeps that true in floating point. Redundant facets are
  then removed (line 12).
- (5.26): the projection of Theta_t on axis i is [min_v v_i, max_v v_i].
"""

from __future__ import annotations

from dataclasses import dataclass

import cdd
import numpy as np

EMPTY_TOL = 1e-10


@dataclass(frozen=True)
class Polytope:
    """{theta | A theta <= b}."""

    A: np.ndarray
    b: np.ndarray

    @staticmethod
    def box(lower: np.ndarray, upper: np.ndarray) -> Polytope:
        """The box lower <= theta <= upper (5.16), H = [I; -I]."""
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        p = lower.size
        return Polytope(np.vstack([np.eye(p), -np.eye(p)]), np.concatenate([upper, -lower]))

    @property
    def dim(self) -> int:
        return self.A.shape[1]

    def intersect(self, A: np.ndarray, b: np.ndarray) -> Polytope:
        """(5.20): stack the inequalities."""
        return Polytope(np.vstack([self.A, A]), np.concatenate([self.b, b]))

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> bool:
        theta = np.asarray(theta, dtype=float)
        scale = np.maximum(1.0, np.abs(self.b))
        return bool(np.all(self.A @ theta - self.b <= tol * scale))


def _matrix(A: np.ndarray, b: np.ndarray) -> cdd.Matrix:
    return cdd.matrix_from_array(np.column_stack([b, -A]), rep_type=cdd.RepType.INEQUALITY)


def _normalized(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows scaled to unit normals (better conditioned for cddlib's float arithmetic)."""
    n = np.linalg.norm(A, axis=1)
    keep = n > 1e-14
    return A[keep] / n[keep, None], b[keep] / n[keep]


def chebyshev(P: Polytope) -> tuple[float, np.ndarray | None]:
    """(r*, centre) of the largest ball in P, r* clipped to <= 1; r* < 0 means empty.

    One LP with cddlib: max r s.t. a_i theta + ||a_i|| r <= b_i, r <= 1."""
    A, b = _normalized(P.A, P.b)
    p = P.dim
    rows = np.column_stack([b, -A, -np.ones(len(b))])          # b - A theta - r >= 0
    cap = np.zeros(p + 2)
    cap[0], cap[-1] = 1.0, -1.0                                   # 1 - r >= 0
    obj = np.zeros(p + 2)
    obj[-1] = 1.0
    lp = cdd.linprog_from_array(np.vstack([rows, cap, obj]), obj_type=cdd.LPObjType.MAX)
    cdd.linprog_solve(lp)
    if lp.status != cdd.LPStatusType.OPTIMAL:
        # the LP always has r -> -inf feasible points and r <= 1: only numerical trouble
        # lands here; fall back to HiGHS
        return _chebyshev_highs(A, b)
    x = np.asarray(lp.primal_solution, dtype=float)
    return float(lp.obj_value), x[:p]


def _chebyshev_highs(A: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray | None]:
    from scipy.optimize import linprog

    p = A.shape[1]
    res = linprog(np.r_[np.zeros(p), -1.0], A_ub=np.column_stack([A, np.ones(len(b))]),
                  b_ub=b, bounds=[(None, None)] * p + [(None, 1.0)], method="highs")
    if not res.success:
        raise RuntimeError(f"Chebyshev LP failed: {res.message}")
    return float(-res.fun), res.x[:p]


def is_empty(P: Polytope, tol: float = EMPTY_TOL) -> bool:
    """The LP emptiness test: True only when P is empty beyond ``tol`` (5.25)."""
    return chebyshev(P)[0] < -tol


def vertices_cdd(P: Polytope) -> np.ndarray:
    """Vertices by cddlib's floating-point double description (kept for comparison:
    unreliable on degenerate polytopes, see the module docstring)."""
    A, b = _normalized(P.A, P.b)
    poly = cdd.polyhedron_from_matrix(_matrix(A, b))
    gen = cdd.copy_generators(poly)
    arr = np.asarray(gen.array, dtype=float).reshape(-1, P.dim + 1)
    if arr.size and np.any(arr[:, 0] == 0.0):
        raise ValueError("the polytope is unbounded (has rays)")
    return arr[:, 1:].copy()


def vertices_brute(P: Polytope, tol: float = 1e-9) -> np.ndarray:
    """Vertices by solving every p-subset of facets and keeping the feasible solutions
    (exhaustive: for small polytopes, thin ones, and as the tests' oracle)."""
    from itertools import combinations

    A, b = _normalized(P.A, P.b)
    p = P.dim
    idx = np.array(list(combinations(range(len(b)), p)), dtype=int)
    if idx.size == 0:
        return np.zeros((0, p))
    M = A[idx]                                          # (k, p, p)
    ok = np.abs(np.linalg.det(M)) > 1e-10
    X = np.linalg.solve(M[ok], b[idx[ok]][..., None])[..., 0]
    slack = b + tol * np.maximum(1.0, np.abs(b)) - X @ A.T
    feas = np.all(slack >= 0.0, axis=1)
    X = X[feas]
    if X.size == 0:
        return np.zeros((0, p))
    _, first = np.unique(np.round(X, 9), axis=0, return_index=True)
    return X[np.sort(first)]


def facet_rows(A: np.ndarray, b: np.ndarray, V: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Indices of the rows of {A theta <= b} that are facets of the polytope with
    vertices V: rows tight at vertices spanning a (p-1)-dimensional affine set."""
    p = A.shape[1]
    tight = np.abs(b[:, None] - A @ V.T) <= tol * np.maximum(1.0, np.abs(b))[:, None]
    keep = []
    for i in np.nonzero(tight.sum(axis=1) >= p)[0]:
        W = V[tight[i]]
        if p == 1 or np.linalg.matrix_rank(W[1:] - W[0], tol=1e-7) >= p - 1:
            keep.append(i)
    return np.array(keep, dtype=int)


def interior_margin(P: Polytope, point: np.ndarray) -> float:
    """min_i (b_i - a_i theta) / ||a_i||: the radius of the largest ball about ``point``
    inside P (negative when the point is outside)."""
    A, b = _normalized(P.A, P.b)
    return float(np.min(b - A @ point))


def hull(P: Polytope, interior: np.ndarray | None = None, thin: float = 1e-7,
         facets: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """(vertices, indices of the facet rows) of a bounded, non-empty polytope.

    Qhull's half-space intersection about ``interior`` (a point at least ``thin``
    inside; the Chebyshev centre when not given or not inside enough); for sets whose
    inscribed ball has radius below ``thin``, exhaustive enumeration (after cddlib's
    redundancy LPs when there are many rows). The facet rows are found only when
    ``facets`` (None otherwise)."""
    from scipy.spatial import HalfspaceIntersection, QhullError

    A, b = _normalized(P.A, P.b)
    Pn = Polytope(A, b)
    margin = interior_margin(Pn, interior) if interior is not None else -np.inf
    if margin <= thin:
        margin, interior = chebyshev(Pn)
        if margin < -EMPTY_TOL:
            raise ValueError("hull of an empty polytope")
    V = None
    if margin > thin:
        try:
            V = HalfspaceIntersection(np.column_stack([A, -b]),
                                      np.asarray(interior, dtype=float)).intersections
        except QhullError:
            V = None
    if V is None:
        if len(b) > 60:
            removed, _ = cdd.matrix_redundancy_remove(_matrix(A, b))
            keep = np.array([i for i in range(len(b)) if i not in removed], dtype=int)
            V = vertices_brute(Polytope(A[keep], b[keep]))
        else:
            V = vertices_brute(Pn)
    return V, (facet_rows(A, b, V) if facets else None)


def vertices(P: Polytope) -> np.ndarray:
    """Vertices of a bounded polytope (rows); shape (0, p) when empty."""
    r, c = chebyshev(P)
    if r < -EMPTY_TOL:
        return np.zeros((0, P.dim))
    if r < 0:
        c = None
    return hull(P, c, facets=False)[0] if c is not None else vertices_brute(P)


def remove_redundant(P: Polytope, interior: np.ndarray | None = None,
                     use_cdd: bool = False) -> Polytope:
    """Drop the redundant inequalities: Qhull's dual vertices about an interior point,
    or cddlib's redundancy LPs (``use_cdd``, or when Qhull cannot be used)."""
    A, b = _normalized(P.A, P.b)
    if not use_cdd:
        try:
            _, keep = hull(Polytope(A, b), interior)
            return Polytope(A[keep], b[keep])
        except ValueError:
            pass
    removed, _ = cdd.matrix_redundancy_remove(_matrix(A, b))
    keep = np.array([i for i in range(len(b)) if i not in removed], dtype=int)
    return Polytope(A[keep], b[keep])


def outer_approximation(V: np.ndarray, E: np.ndarray, pad: float = 0.0,
                        redundancy: bool = True,
                        interior: np.ndarray | None = None) -> Polytope:
    """Algorithm 4: Theta_bar = {theta | E theta <= h}, h_i = max_j e_i' v_j (+ pad).

    ``V`` are the vertices of Theta_t (rows), ``E`` the predefined unit directions;
    ``interior`` a point inside Theta_t (for the redundancy removal)."""
    if V.size == 0:
        raise ValueError("outer approximation of an empty set")
    support = (E @ V.T).max(axis=1)
    h = support + pad * np.maximum(1.0, np.abs(support))
    P = Polytope(np.array(E, dtype=float), h)
    return remove_redundant(P, interior) if redundancy else P


def projections(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(5.26): per-axis intervals [min_v v_i, max_v v_i] of the set with vertices V."""
    return V.min(axis=0), V.max(axis=0)


def vertex_centroid(V: np.ndarray) -> np.ndarray:
    """theta_c = (1 / N_v) sum_i v_i (Algorithm 5, line 21)."""
    return V.mean(axis=0)
