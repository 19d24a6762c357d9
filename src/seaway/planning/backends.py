"""Solver backends for the MPCC problem: one protocol, several solvers.

- :class:`IpoptBackend`: the converged reference (interior point, warm-started
  with the shifted primal and dual iterate). With ``relax``, when the hard problem
  has no solution it solves the same problem with the half-space rows softened by
  the exact L1 penalty of the RTI backend's relaxed QP (RELAX_L1, RELAX_L2): both
  backends then take the least-violation plan where no feasible one exists.

Every solve returns a :class:`PlanResult` with its status, iterate, time and
iteration count; failures are values, never exceptions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import casadi as ca
import numpy as np

from seaway.planning.problem import MPCCProblem

# exact penalty of softened half-space rows, per metre and per m^2 (docs/planner.md)
RELAX_L1, RELAX_L2 = 3e3, 300.0


class SolveStatus(StrEnum):
    OK = "ok"
    RELAXED = "relaxed"            # hard problem infeasible: least-violation plan used
    MAX_ITER = "max_iter"          # returned an iterate that may be usable
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dataclass(frozen=True)
class WarmStart:
    """Primal and dual iterate to start from."""

    w: np.ndarray
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None


@dataclass(frozen=True)
class PlanResult:
    """One solve: status, the iterate (a warm start for the next solve) and statistics."""

    status: SolveStatus
    w: np.ndarray
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    cost: float
    solve_ms: float
    iterations: int
    max_violation: float

    @property
    def usable(self) -> bool:
        return self.status in (SolveStatus.OK, SolveStatus.RELAXED)


class Backend(Protocol):
    name: str

    def solve(self, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              warm: WarmStart) -> PlanResult: ...


def constraint_violation(prob: MPCCProblem, g: np.ndarray, w: np.ndarray, lbw: np.ndarray,
                         ubw: np.ndarray) -> float:
    gv = max(float(np.max(g - prob.ubg, initial=0.0)), float(np.max(prob.lbg - g, initial=0.0)))
    wv = max(float(np.max(w - ubw, initial=0.0)), float(np.max(lbw - w, initial=0.0)))
    return max(gv, wv)


class IpoptBackend:
    """IPOPT on the whole problem (SX, expanded), warm-started primal-dual."""

    name = "ipopt"

    def __init__(self, prob: MPCCProblem, max_iter: int = 200, max_wall_time_s: float = 0.5,
                 tol: float = 1e-6, relax: bool = False) -> None:
        self.prob = prob
        nlp = {"x": prob.w, "p": prob.p, "f": prob.cost, "g": prob.g}
        self._opts = {
            "print_time": False,
            "ipopt": {
                "print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": tol,
                "max_wall_time": max_wall_time_s, "warm_start_init_point": "yes",
                "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
                "mu_init": 1e-3, "linear_solver": "mumps",
            },
        }
        self.solver = ca.nlpsol("mpcc_ipopt", "ipopt", nlp, self._opts)
        self._g = ca.Function("mpcc_g", [prob.w, prob.p], [prob.g])
        self.relax = relax and getattr(prob, "n_hs", 0) > 0
        self._relaxed_solver = None
        self._relaxing = False
        self.max_slack = 0.0

    def solve(self, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              warm: WarmStart) -> PlanResult:
        # while the hard problem stays infeasible, go straight to the relaxed one (its
        # exact penalty gives the hard solution again as soon as one exists)
        if self.relax and self._relaxing:
            res = self._solve_relaxed(p, lbw, ubw, warm)
            if res.usable:
                return res
        res = self._solve(p, lbw, ubw, warm)
        if warm.lam_g is None and not res.usable:     # a cold start: go on from its iterate
            res = self._solve(p, lbw, ubw, WarmStart(res.w))
        if self.relax and not res.usable:
            relaxed = self._solve_relaxed(p, lbw, ubw, warm)
            if relaxed.usable:
                return relaxed
        self._relaxing = False
        return res

    @staticmethod
    def _call(solver: ca.Function, args: dict) -> tuple[dict | None, float]:
        """One IPOPT call: its solution (None if it raised) and its time in ms."""
        t0 = time.perf_counter()
        try:
            sol = solver(**args)
        except RuntimeError:
            sol = None
        return sol, (time.perf_counter() - t0) * 1e3

    def _relaxed(self) -> ca.Function:
        """The NLP with slacks s >= 0 on the half-space rows: g_hs - s <= 0, costing
        RELAX_L1 s + RELAX_L2 / 2 s^2 (built on first use)."""
        if self._relaxed_solver is None:
            prob = self.prob
            sl = ca.SX.sym("s", prob.n_hs)
            g = ca.vertcat(prob.g[:prob.n_dyn], prob.g[prob.n_dyn:] - sl)
            f = prob.cost + RELAX_L1 * ca.sum1(sl) + 0.5 * RELAX_L2 * ca.sumsqr(sl)
            nlp = {"x": ca.vertcat(prob.w, sl), "p": prob.p, "f": f, "g": g}
            self._relaxed_solver = ca.nlpsol("mpcc_ipopt_relaxed", "ipopt", nlp, self._opts)
        return self._relaxed_solver

    def _solve_relaxed(self, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
                       warm: WarmStart) -> PlanResult:
        prob = self.prob
        n_hs = prob.n_hs
        s0 = np.maximum(np.asarray(self._g(warm.w, p)).ravel()[prob.n_dyn:], 0.0)
        args = {"x0": np.concatenate([warm.w, s0]), "p": p,
                "lbx": np.concatenate([lbw, np.zeros(n_hs)]),
                "ubx": np.concatenate([ubw, np.full(n_hs, np.inf)]),
                "lbg": prob.lbg, "ubg": prob.ubg}
        if warm.lam_g is not None:
            args["lam_g0"] = warm.lam_g
        solver = self._relaxed()
        sol, ms = self._call(solver, args)
        if sol is None:
            return PlanResult(SolveStatus.FAILED, warm.w, None, None, float("inf"), ms, 0,
                              float("inf"))
        st = solver.stats()
        x = np.asarray(sol["x"]).ravel()
        w, slack = x[:prob.n_w], x[prob.n_w:]
        g = np.asarray(self._g(w, p)).ravel()
        viol = constraint_violation(prob, g, w, lbw, ubw)
        ok = st.get("success", False) or (
            st.get("return_status", "") in ("Maximum_Iterations_Exceeded",
                                            "Maximum_WallTime_Exceeded",
                                            "Solved_To_Acceptable_Level")
            and float(np.max(np.abs(g[:prob.n_dyn]), initial=0.0)) < 1e-4)
        if not ok:
            return PlanResult(SolveStatus.FAILED, warm.w, None, None, float("inf"), ms,
                              int(st.get("iter_count", 0)), viol)
        self.max_slack = float(np.max(slack, initial=0.0))
        self._relaxing = self.max_slack > 1e-6
        status = SolveStatus.RELAXED if self._relaxing else SolveStatus.OK
        lam_x = np.asarray(sol["lam_x"]).ravel()[:prob.n_w]
        return PlanResult(status, w, np.asarray(sol["lam_g"]).ravel(), lam_x, float(sol["f"]),
                          ms, int(st.get("iter_count", 0)), viol)

    def _solve(self, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
               warm: WarmStart) -> PlanResult:
        prob = self.prob
        args = {"x0": warm.w, "p": p, "lbx": lbw, "ubx": ubw, "lbg": prob.lbg, "ubg": prob.ubg}
        if warm.lam_g is not None:
            args["lam_g0"] = warm.lam_g
        if warm.lam_x is not None:
            args["lam_x0"] = warm.lam_x
        sol, ms = self._call(self.solver, args)
        if sol is None:
            return PlanResult(SolveStatus.FAILED, warm.w, None, None, float("inf"), ms, 0,
                              float("inf"))
        st = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        g = np.asarray(sol["g"]).ravel()
        viol = constraint_violation(prob, g, w, lbw, ubw)
        ret = st.get("return_status", "")
        if st.get("success", False):
            status = SolveStatus.OK
        elif ret in ("Infeasible_Problem_Detected", "Restoration_Failed"):
            status = SolveStatus.INFEASIBLE
        elif ret in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded",
                     "Solved_To_Acceptable_Level"):
            status = SolveStatus.OK if viol < 1e-4 else SolveStatus.MAX_ITER
        else:
            status = SolveStatus.FAILED
        return PlanResult(status, w, np.asarray(sol["lam_g"]).ravel(),
                          np.asarray(sol["lam_x"]).ravel(), float(sol["f"]), ms,
                          int(st.get("iter_count", 0)), viol)
