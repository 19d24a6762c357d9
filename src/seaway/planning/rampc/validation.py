"""Checking the tube guarantee of the contingency RAMPC in closed loop.

At every step t the planner solves (6.7) from the measured state y_t and applies the
shared first input f_0 (6.7j). Each plan then predicts its next nominal state x_bar_1 and
its tube delta_1 = rho delta_0 + w_0 (6.7d) with delta_0 = n_bar_P (6.7b). The guarantee
of section 6.5 for that first step is that the true next state lies in the tube,

    ||T(psi_bar_1) (x_{t+1} - x_bar_1)||_P <= delta_1,

for every plan whose box contains the true parameters: the primary plan's
theta_bar_t +- eta_t (the FPS box, (6.19)), and thruster i's contingency plan's
single-fault box (theta_i in [0, 1], the others 1; a healthy vessel lies in all three).
The later tube stages assume the feedback f_bar_k + K e_k, which receding-horizon
re-planning replaces by a new plan; the one-step check is what closed loop can test at
every step. :func:`tube_checks` recomputes the ratio ||e||_P / delta_1 from a run's
record: a ratio above 1 is a violated guarantee.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from seaway.planning.rampc.design import DesignSettings, TubeDesign
from seaway.planning.rampc.linearization import frame_rotation, wrap
from seaway.planning.rampc.problem import CONTINGENCY, PLAN_TAGS, fault_box
from seaway.sim.records import RunResult

TOL = 1e-9


@dataclass
class PlanCheck:
    """One plan's one-step tube check over a run."""

    steps: int                      # steps whose guarantee applies and could be checked
    violations: list[float] = field(default_factory=list)   # times t of failed steps
    max_ratio: float = 0.0          # max ||e||_P / delta_1 over the checked steps
    ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))   # per step (nan: n/a)

    def as_dict(self) -> dict:
        return {"steps": self.steps, "violations": len(self.violations),
                "violation_times": [round(t, 3) for t in self.violations[:20]],
                "max_ratio": round(self.max_ratio, 4)}


def _in_box(theta: np.ndarray, centre: np.ndarray, eta: np.ndarray) -> np.ndarray:
    return np.all(np.abs(theta - centre) <= eta + TOL, axis=-1)


def tube_checks(result: RunResult, design: TubeDesign | Mapping[str, TubeDesign]
                ) -> dict[str, PlanCheck]:
    """The one-step tube check of every plan at every step of a RAMPC run (module doc);
    ``design`` as for RAMPCProblem (one for all plans, or one per plan)."""
    logs, n = result.logs, len(result.t)
    designs = {"primary": design} if isinstance(design, TubeDesign) else dict(design)
    out: dict[str, PlanCheck] = {}
    theta_true = result.theta                          # applied over [t_k, t_k+1)
    if "theta_bar_0" in logs:
        tb = np.column_stack([logs[f"theta_bar_{i}"] for i in range(3)])
        eta = np.column_stack([logs[f"eta_{i}"] for i in range(3)])
        applies = {"primary": _in_box(theta_true, tb, eta)}
    else:
        applies = {"primary": np.zeros(n, dtype=bool)}
    for i, plan in enumerate(CONTINGENCY):
        applies[plan] = _in_box(theta_true, *fault_box(i))
    for plan, tag in PLAN_TAGS.items():
        Lc = np.linalg.cholesky(designs.get(plan, designs["primary"]).P)
        ratio = np.full(n, np.nan)
        key = f"tube_{tag}_delta1"
        if key in logs and n > 1:
            xb = np.column_stack([logs[f"tube_{tag}_x{i}"] for i in range(6)])[:-1]
            d1 = logs[key][:-1]
            x1 = result.x[1:]
            diff = x1 - xb
            diff[:, 2] = wrap(diff[:, 2])
            e = np.einsum("nij,nj->ni", frame_rotation(xb[:, 2]), diff)
            q = np.linalg.norm(e @ Lc, axis=1)         # ||e||_P = ||Lc' e||
            ok = applies[plan][:-1] & np.isfinite(d1) & (d1 > 0)
            ratio[:-1][ok] = q[ok] / d1[ok]
        checked = np.isfinite(ratio)
        bad = checked & (ratio > 1 + 1e-9)
        out[plan] = PlanCheck(steps=int(checked.sum()),
                              violations=[float(t) for t in result.t[bad]],
                              max_ratio=float(np.nanmax(ratio)) if checked.any() else 0.0,
                              ratio=ratio)
    return out


@dataclass
class ConstraintCheck:
    """The untightened constraints of (6.7) on the true closed-loop trajectory."""

    steps: int                      # steps checked (every step with a next state)
    halfspace_violations: int       # steps where the true next pose left a rule half-space
    halfspace_max_m: float          # the largest excess (m), 0 when none
    region_violations: int          # steps where the true velocities left Z (6.5)
    region_max: float               # the largest excess (m/s or rad/s), 0 when none

    def as_dict(self) -> dict:
        return {"steps": self.steps, "halfspace_violations": self.halfspace_violations,
                "halfspace_max_m": round(self.halfspace_max_m, 4),
                "region_violations": self.region_violations,
                "region_max": round(self.region_max, 4)}


def constraint_checks(result: RunResult, settings: DesignSettings | None = None
                      ) -> ConstraintCheck:
    """At every step t: the true pose at t + 1 against the rule half-spaces the planner
    imposed on its first predicted stage at t ((6.7g) untightened, (3.31): the extras'
    "halfspaces", the ships' columns without the heading floor), and the true velocities
    against the velocity bounds of Z (6.5) of ``settings`` (the design's; defaults for a
    planner without one). Any planner that logs its half-spaces can be checked, so the
    MPCC planners of the chapter-6 campaign are held to the same constraints. A step
    counts once however many rows it violates."""
    s = settings or DesignSettings()
    n = len(result.t)
    hs_bad, hs_max = 0, 0.0
    for k in range(n - 1):
        ex = result.extras[k] if k < len(result.extras) else {}
        p = result.x[k + 1, :2]
        worst = -np.inf
        for rows in (ex.get("halfspaces") or {}).values():
            rows = np.asarray(rows, dtype=float)
            if rows.size:
                worst = max(worst, float(rows[0, :2] @ p - rows[0, 2]))
        if worst > 1e-9:
            hs_bad += 1
            hs_max = max(hs_max, worst)
    v = result.x[1:, 3:6]
    lo = np.array([s.surge[0], -s.sway_max, -s.yaw_rate_max])
    hi = np.array([s.surge[1], s.sway_max, s.yaw_rate_max])
    excess = np.maximum(v - hi, lo - v).max(axis=1) if len(v) else np.zeros(0)
    bad = excess > 1e-9
    return ConstraintCheck(steps=max(n - 1, 0), halfspace_violations=hs_bad,
                           halfspace_max_m=hs_max, region_violations=int(bad.sum()),
                           region_max=float(excess[bad].max()) if bad.any() else 0.0)


def constraint_entry(controller: object, result: RunResult) -> dict:
    """``summary.json``'s "constraint_checks" for any planner (constraint_checks)."""
    from seaway.planning.rampc.planner import RAMPCPlanner

    settings = None
    if isinstance(controller, RAMPCPlanner) and controller.built:
        settings = controller.design.settings
    return constraint_checks(result, settings).as_dict()


def summary_entry(controller: object, result: RunResult) -> dict | None:
    """``summary.json``'s "tube_checks" for a RAMPC run (None for other controllers)."""
    from seaway.planning.rampc.planner import RAMPCPlanner

    if not isinstance(controller, RAMPCPlanner) or not controller.built:
        return None
    return {plan: c.as_dict() for plan, c in tube_checks(result, controller.designs).items()}


__all__ = ["ConstraintCheck", "PlanCheck", "constraint_checks", "constraint_entry", "tube_checks",
           "summary_entry"]
