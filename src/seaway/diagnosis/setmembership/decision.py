"""Set-membership fault diagnosis: the fault decision logic (section 5.7, Algorithm 5).

One :meth:`SetMembershipFDI.step` per measurement:

1. the UPS Delta_t (5.15)/(5.19) from (u_{t-1}, y_{t-1}, y_t);
2. detection (5.25): Theta_bar_{t-1} ∩ Delta_t = ∅, decided by the emptiness LP;
   otherwise Theta_t = Theta_bar_{t-1} ∩ Delta_t (5.17)/(5.20) and its vertices;
3. isolation (5.26)-(5.27): after a detection at t_D, the per-axis projections of
   Theta_t are compared with those of Theta_{t_D - 1}, the last set before the
   fault; the first axis whose projections become disjoint at some t > t_D is the
   faulty thruster. Algorithm 5 as printed runs this test inside the detection
   branch, on Theta_{t_D}, which is empty there; (5.27) is meant and is what runs;
4. re-initialization (Algorithm 5, lines 17-18): at a detection Theta = Theta_0 and
   the regression window is emptied, so the set converges to the faulty region from
   post-fault data only (the slab of the detecting step is the first one used);
5. Algorithm 4's outer approximation Theta_bar_t, the vertex centroid theta_c and
   the estimate (5.23), both regularized and unregularized (Lambda = 0).

A detection that happens while an earlier one is not isolated yet restarts the
episode (new t_D, the reference projections kept from the first one).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from seaway.diagnosis.setmembership.directions import predefined_directions
from seaway.diagnosis.setmembership.estimate import (
    EstimateSettings,
    WindowedRegression,
    estimate,
)
from seaway.diagnosis.setmembership.fps import (
    EMPTY_TOL,
    Polytope,
    chebyshev,
    hull,
    interior_margin,
    outer_approximation,
    projections,
)
from seaway.diagnosis.setmembership.slabs import Slab


@dataclass(frozen=True)
class StepRecord:
    """What one update produced (kept per step by the diagnoser, for plots and tests)."""

    t: float
    empty: bool                       # Theta_bar_{t-1} ∩ Delta_t = ∅ (5.25)
    lower: np.ndarray                 # projections of Theta_t (after re-init: Theta_0 ∩ Delta_t)
    upper: np.ndarray
    estimate: np.ndarray              # regularized (5.23)-(5.24)
    estimate_unreg: np.ndarray        # Lambda = 0
    centroid: np.ndarray
    sigma: np.ndarray                 # singular values of Phi
    n_vertices: int
    n_facets: int                     # non-redundant facets of Theta_bar_t
    depth: float                      # Chebyshev radius of Theta_bar_{t-1} ∩ Delta_t
    truth_in_ups: bool | None = None   # evaluation only: the true theta in Delta_t
    truth_in_fps: bool | None = None   # ... and in Theta_t
    update_ms: float = 0.0
    vertices: np.ndarray | None = None


@dataclass
class Episode:
    """Detection / isolation state (Algorithm 5)."""

    detected_at: float | None = None
    isolated_index: int | None = None
    isolated_at: float | None = None
    reference: tuple[np.ndarray, np.ndarray] | None = None   # Proj of Theta_{t_D - 1}
    detections: list[float] = field(default_factory=list)


class SetMembershipFDI:
    """Algorithm 5 over one slab source: FPS recursion, decision logic and estimates.

    ``theta0`` is the box Theta_0 = [lower, upper] (5.16); ``phi`` the accuracy
    iterator of Algorithm 3; ``weights`` the per-state row weights of the regression
    (1 / (d_bar + n_bar) when whitening)."""

    def __init__(self, p: int, phi: int, est: EstimateSettings, weights: np.ndarray,
                 theta0: tuple[np.ndarray, np.ndarray] | None = None,
                 keep_vertices: bool = False, redundancy: bool = False) -> None:
        self.p = p
        self.phi = phi
        self.E = predefined_directions(p, phi)
        self.est = est
        lo, hi = theta0 if theta0 is not None else (np.zeros(p), np.ones(p))
        self.theta0 = Polytope.box(lo, hi)
        self._box = (np.asarray(lo, float), np.asarray(hi, float))
        self.regression = WindowedRegression(est.window, weights if est.whiten
                                             else np.ones_like(weights))
        self.keep_vertices = keep_vertices
        self.redundancy = redundancy
        self.episode = Episode()
        self.records: list[StepRecord] = []
        self._reset_sets()

    def _reset_sets(self) -> None:
        lo, hi = self._box
        self.outer = self.theta0
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(self.p, -1).T
        self.vertices = corners
        self.centroid = 0.5 * (lo + hi)
        self.interior = self.centroid.copy()
        self.theta_hat = self.centroid.copy()
        self.theta_hat_unreg = self.centroid.copy()
        self.proj = (lo.copy(), hi.copy())
        self._active: tuple[list[int], list[int]] = ([], [])   # QP warm starts (reg., unreg.)

    # -- one step ------------------------------------------------------------------
    def step(self, t: float, slab: Slab, xi: np.ndarray,
             truth: np.ndarray | None = None,
             remeasure: Callable[[], tuple[Slab, np.ndarray]] | None = None) -> StepRecord:
        """Algorithm 5 for one measurement; ``xi`` = y_t - f(y_{t-1}) for (5.22).

        ``remeasure``: when the slab was formed for theta in the box of the current FPS
        (slabs.py), a callable giving (slab, xi) for theta in Theta_0, used at a
        re-initialization."""
        t0 = time.perf_counter()
        ep = self.episode
        Q = self.outer.intersect(slab.A, slab.b)
        # detection (5.25): a cheap certificate of non-emptiness first (a point well
        # inside), the emptiness LP otherwise
        interior = self.interior if interior_margin(Q, self.interior) > 1e-7 else None
        depth = np.inf
        if interior is None:
            depth, interior = chebyshev(Q)
        empty = bool(depth < -EMPTY_TOL) or slab.inconsistent
        if empty:
            ep.detections.append(t)
            if ep.detected_at is None or ep.isolated_index is None:
                if ep.reference is None:
                    ep.reference = (self.proj[0].copy(), self.proj[1].copy())
                ep.detected_at = t
            # Algorithm 5, lines 17-18: re-initialize, then use this step's slab
            self._reset_sets()
            self.regression.reset()
            if remeasure is not None:
                slab, xi = remeasure()
            Q = self.theta0.intersect(slab.A, slab.b)
            depth, interior = chebyshev(Q)
            if depth < -EMPTY_TOL:         # even Theta_0 excludes this measurement
                Q, interior = self.theta0, self.centroid
        in_fps = None if truth is None else Q.contains(truth, 1e-9)
        V, _ = hull(Q, interior, facets=False)
        self.vertices = V
        lo, hi = projections(V)
        self.proj = (lo, hi)
        # isolation (5.27)
        if (ep.detected_at is not None and ep.isolated_index is None
                and ep.reference is not None and not empty):
            rlo, rhi = ep.reference
            disjoint = (hi < rlo - 1e-12) | (lo > rhi + 1e-12)
            if disjoint.any():
                gap = np.maximum(rlo - hi, lo - rhi)
                ep.isolated_index = int(np.argmax(np.where(disjoint, gap, -np.inf)))
                ep.isolated_at = t
        # Algorithm 4, centroid, estimates
        self.outer = outer_approximation(V, self.E, redundancy=self.redundancy,
                                         interior=interior)
        support = V[np.unique((self.E @ V.T).argmax(axis=1))]
        self.centroid = support.mean(axis=0)       # vertex centroid (Alg. 5, line 21)
        self.interior = self.centroid
        self.regression.add(slab.G, xi, np.abs(slab.G).max(axis=1) > 1e-12)
        gram, moment = self.regression.normal_equations(self.p)
        tilde = self.centroid if self.est.regularize_to == "centroid" else self.theta_hat
        self.theta_hat, sigma = estimate(gram, moment, self.outer.A, self.outer.b,
                                         self.centroid, tilde, self.est.lambda_max,
                                         self.est.alpha, active=self._active[0])
        self.theta_hat_unreg, _ = estimate(gram, moment, self.outer.A, self.outer.b,
                                           self.centroid, self.centroid, 0.0, 0.0,
                                           active=self._active[1])
        rec = StepRecord(
            t=t, empty=empty, lower=lo, upper=hi, estimate=self.theta_hat.copy(),
            estimate_unreg=self.theta_hat_unreg.copy(), centroid=self.centroid.copy(),
            sigma=sigma, n_vertices=len(V), n_facets=len(self.outer.b),
            depth=float(depth),
            truth_in_ups=None if truth is None else slab.contains(truth, 1e-9),
            truth_in_fps=in_fps,
            update_ms=(time.perf_counter() - t0) * 1e3,
            vertices=V.copy() if self.keep_vertices else None)
        self.records.append(rec)
        return rec
