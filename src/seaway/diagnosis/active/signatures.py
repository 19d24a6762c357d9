"""Fault signature matrices and nulling azimuths, derived from the model (4.20)-(4.21).

The discrepancy between the faulty and the healthy input map,
g~(u) = g(u) theta - g^H(u) = g(u) (theta - 1), has the Jacobian
d g~ / d theta = g(u) (4.20), the continuous input map of
:attr:`seaway.vessel.model.VesselModel.g_cont` (6 x 3: rows x, y, psi, u, v, r;
columns left, right, bow). It is taken symbolically from the CasADi model here,
never typed in.

The binary fault signature matrix (FSMX) F marks which ARR each fault can
excite: F_ij = 1 when the entry (i, j) of the Jacobian is not identically zero as
a function of the input. That is decided from the expression itself (structural
zeros of the CasADi SX graph) and confirmed numerically at generic input points,
so an entry that only cancels for particular inputs still counts as sensitive.
Rows x, y, psi are zero (4.20) and are dropped, leaving table 4.1 on rows u, v, r.

Reconfiguration (table 4.2): with an azimuth pinned to its nulling angle
alpha^0, solved from g~_v,j(tau_j, alpha_j) = 0 (4.21), the entry (v, j) vanishes
for every thrust and the signature becomes F_r^R (right pinned) or F_l^R (left).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from seaway.vessel.model import INPUT_NAMES, NU, STATE_NAMES, THRUSTER_NAMES, VesselModel

ARR_ROWS = ("u", "v", "r")          # the ARRs kept in the FSMX (the others are insensitive)
AZIMUTH_OF = {"left": "alpha_l", "right": "alpha_r"}
THRUST_OF = {"left": "tau_l", "right": "tau_r", "bow": "tau_b"}
_REL_TOL = 1e-9                      # relative to the largest entry of the Jacobian


@dataclass(frozen=True)
class Signatures:
    """The FSMX of table 4.1 and the reconfigured ones of table 4.2, rows u, v, r.

    ``jacobian`` is the symbolic 6 x 3 d g~/d theta of (4.20) as a CasADi function of u.
    """

    jacobian: ca.Function
    F: np.ndarray                                  # 3 x 3 table 4.1
    reconfigured: dict[str, np.ndarray]            # "right" -> F_r^R, "left" -> F_l^R
    nulling_angle: dict[str, float]                # "right" -> alpha_r^0, "left" -> alpha_l^0
    full: np.ndarray                               # 6 x 3 binary pattern incl. x, y, psi

    def column(self, thruster: str, pinned: str | None = None) -> np.ndarray:
        """Signature column of one thruster, in F or in F^R with ``pinned`` at alpha^0."""
        mat = self.F if pinned is None else self.reconfigured[pinned]
        return mat[:, THRUSTER_NAMES.index(thruster)]


def fault_jacobian(model: VesselModel) -> ca.Function:
    """(4.20): u -> d/d theta [g(u) theta - g^H(u)], symbolic from the model (6 x 3)."""
    u = ca.SX.sym("u", NU)
    th = ca.SX.sym("theta", len(THRUSTER_NAMES))
    g_tilde = model.g_cont(u) @ th - model.g_cont(u) @ ca.DM.ones(len(THRUSTER_NAMES))
    jac = ca.jacobian(g_tilde, th)
    return ca.Function("fault_jacobian", [u], [jac], ["u"], ["dg_dtheta"])


def _generic_inputs(model: VesselModel, n: int, seed: int, fixed: dict[int, float]
                    ) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(b) for b in model.params.input_bounds())
    U = rng.uniform(lo, hi, (n, NU))
    for i, v in fixed.items():
        U[:, i] = v
    return U


def binary_pattern(jac: ca.Function, model: VesselModel, fixed: dict[int, float] | None = None,
                   n_points: int = 64, seed: int = 0) -> np.ndarray:
    """1 where the Jacobian entry is not identically zero (``fixed`` pins input entries).

    An entry is 0 when it is a structural zero of the SX expression, or when it vanishes
    (below 1e-9 of the largest entry) at every one of ``n_points`` generic inputs.
    """
    fixed = fixed or {}
    u = ca.SX.sym("u", NU)
    pinned = ca.vertcat(*[ca.DM(fixed[i]) if i in fixed else u[i] for i in range(NU)])
    expr = ca.densify(jac(pinned))
    U = _generic_inputs(model, n_points, seed, fixed)
    fun = ca.Function("j", [u], [expr])
    vals = np.stack([np.asarray(fun(ui)) for ui in U])
    scale = np.max(np.abs(vals))
    numeric = np.max(np.abs(vals), axis=0) > _REL_TOL * scale
    structural = np.array([[not expr[i, j].is_zero() for j in range(expr.size2())]
                           for i in range(expr.size1())])
    return (numeric & structural).astype(int)


def nulling_angle(model: VesselModel, thruster: str, row: str = "v") -> float:
    """alpha_j^0 of (4.21): the azimuth at which thruster j stops acting on ARR ``row``.

    Solves g~_row,j(tau_j, alpha_j) = 0 for alpha_j within the azimuth limits from the
    symbolic Jacobian at unit thrust (the entry is proportional to tau_j), and checks
    that the root is unique there and holds for every thrust.
    """
    if thruster not in AZIMUTH_OF:
        raise ValueError(f"only the azimuths have a nulling angle, not {thruster!r}")
    jac = fault_jacobian(model)
    i_row = STATE_NAMES.index(row)
    j_col = THRUSTER_NAMES.index(thruster)
    i_tau = INPUT_NAMES.index(THRUST_OF[thruster])
    i_alpha = INPUT_NAMES.index(AZIMUTH_OF[thruster])

    def entry(alpha: float, tau: float = 1.0) -> float:
        u = np.zeros(NU)
        u[i_tau], u[i_alpha] = tau, alpha
        return float(np.asarray(jac(u))[i_row, j_col])

    lo, hi = model.params.alpha_min_rad, model.params.alpha_max_rad
    grid = np.linspace(lo, hi, 721)
    vals = np.array([entry(a) for a in grid])
    roots = [brentq(entry, a, b, xtol=1e-14)
             for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True)
             if fa == 0.0 or fa * fb < 0]
    if len(roots) != 1:
        raise ValueError(f"{thruster} azimuth: {len(roots)} nulling angles for row {row} "
                         f"within the limits (need exactly one)")
    a0 = roots[0]
    scale = max(abs(v) for v in vals)
    for tau in (0.5, 3.0, model.params.tau_lr_max_N, model.params.tau_lr_min_N):
        if abs(entry(a0, tau)) > 1e-9 * scale * max(1.0, abs(tau)):
            raise ValueError(f"{thruster} azimuth: the row-{row} entry is not proportional "
                             f"to the thrust; alpha^0 would depend on it")
    return float(a0)


@cache
def signatures(model: VesselModel) -> Signatures:
    """Tables 4.1 and 4.2 and the nulling angles, computed from ``model`` (cached)."""
    jac = fault_jacobian(model)
    rows = [STATE_NAMES.index(r) for r in ARR_ROWS]
    full = binary_pattern(jac, model)
    angles = {t: nulling_angle(model, t) for t in AZIMUTH_OF}
    recon = {}
    for t, a0 in angles.items():
        pat = binary_pattern(jac, model, {INPUT_NAMES.index(AZIMUTH_OF[t]): a0})
        recon[t] = pat[rows]
    return Signatures(jacobian=jac, F=full[rows], reconfigured=recon, nulling_angle=angles,
                      full=full)

