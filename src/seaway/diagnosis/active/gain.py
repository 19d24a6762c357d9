"""The observer gain Lambda of (4.7), chosen from the model's Lipschitz bound.

Section 4.3.1 relies on the unforced dynamics f being Lipschitz and on the
diagonal gains exceeding that constant. Here the constant is computed, not
assumed: the interval Jacobian [J] = [d f / d x] of the continuous drift
(:attr:`VesselModel.drift`, symbolic from the model) is enclosed over the
operating envelope with :class:`seaway.vessel.intervals.IntervalFunction`, the
envelope split into sub-boxes to keep the enclosure tight. Row i's Lipschitz
constant in the max-norm is

    L_i = sum_j sup |J_ij|  over the envelope,

a rigorous upper bound (outward-rounded interval arithmetic). With
lambda_i > L_i for every i, -Lambda + |J| is strictly diagonally dominant with a
negative diagonal, so the comparison system d|x~|/dt <= (-Lambda + |J|) |x~| + ...
contracts in the max-norm at the rate min_i (lambda_i - L_i): the observer
error of (4.10) stays bounded and the threshold (4.14) finite. The gain is
lambda_i = margin * L_i (``ActiveFDISettings.gain_margin``), with a floor for
rows whose bound is zero.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from seaway.vessel.intervals import IntervalFunction
from seaway.vessel.model import NX, VesselModel


@dataclass(frozen=True)
class Envelope:
    """The operating envelope over which the Lipschitz bound is taken (m/s, rad/s)."""

    surge_min_m_s: float = -0.2
    surge_max_m_s: float = 1.4
    sway_max_m_s: float = 0.4
    yaw_rate_max_rad_s: float = 0.7

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) over x = (x, y, psi, u, v, r); positions do not enter f, psi is free."""
        lo = np.array([0.0, 0.0, -np.pi, self.surge_min_m_s, -self.sway_max_m_s,
                       -self.yaw_rate_max_rad_s])
        hi = np.array([0.0, 0.0, np.pi, self.surge_max_m_s, self.sway_max_m_s,
                       self.yaw_rate_max_rad_s])
        return lo, hi

    def contains(self, x: np.ndarray) -> bool:
        lo, hi = self.box()
        return bool(np.all(x[3:] >= lo[3:]) and np.all(x[3:] <= hi[3:]))


@dataclass(frozen=True)
class LipschitzBound:
    """|J| enclosed over the envelope, per-row Lipschitz constants and how they were got."""

    abs_jacobian: np.ndarray      # 6 x 6, sup |d f_i / d x_j| over the envelope
    rows: np.ndarray              # L_i = sum_j abs_jacobian[i, j]
    envelope: Envelope
    splits: int


def drift_jacobian_function(model: VesselModel) -> ca.Function:
    """x -> d f / d x of the continuous drift (dense 6 x 6), symbolic from the model."""
    x = ca.SX.sym("x", NX)
    return ca.Function("drift_jacobian", [x], [ca.densify(ca.jacobian(model.drift(x), x))])


def lipschitz_bound(model: VesselModel, envelope: Envelope | None = None, splits: int = 4
                    ) -> LipschitzBound:
    """Rigorous per-row Lipschitz constants of f over ``envelope`` (interval Jacobian).

    Each of u, v, r is split into ``splits`` equal parts and psi into 4 (it enters the
    position rows only, through cos and sin); sup |J_ij| is the maximum over sub-boxes of
    the tight (natural and centred) enclosure.
    """
    envelope = envelope or Envelope()
    if splits < 1:
        raise ValueError("splits must be at least 1")
    jf = IntervalFunction(drift_jacobian_function(model))
    lo, hi = envelope.box()
    edges = {i: np.linspace(lo[i], hi[i], (4 if i == 2 else splits) + 1) for i in (2, 3, 4, 5)}
    sup = np.zeros((NX, NX))
    for idx in itertools.product(*(range(len(edges[i]) - 1) for i in (2, 3, 4, 5))):
        blo, bhi = lo.copy(), hi.copy()
        for i, k in zip((2, 3, 4, 5), idx, strict=True):
            blo[i], bhi[i] = edges[i][k], edges[i][k + 1]
        (jl, jh), = jf.tight((blo, bhi))
        a = np.maximum(np.abs(jl), np.abs(jh)).reshape(NX, NX, order="F")
        sup = np.maximum(sup, a)
    return LipschitzBound(abs_jacobian=sup, rows=sup.sum(axis=1), envelope=envelope,
                          splits=splits)


def observer_gain(bound: LipschitzBound, margin: float, floor_1_s: float = 0.5) -> np.ndarray:
    """Diagonal of Lambda: lambda_i = margin * L_i (at least ``floor_1_s``), margin > 1."""
    if margin <= 1.0:
        raise ValueError("gain margin must exceed 1 (Lambda above the Lipschitz bound)")
    return np.maximum(margin * bound.rows, floor_1_s)
