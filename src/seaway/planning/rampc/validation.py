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

from seaway.planning.rampc.design import TubeDesign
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


def summary_entry(controller: object, result: RunResult) -> dict | None:
    """``summary.json``'s "tube_checks" for a RAMPC run (None for other controllers)."""
    from seaway.planning.rampc.planner import RAMPCPlanner

    if not isinstance(controller, RAMPCPlanner) or not controller.built:
        return None
    return {plan: c.as_dict() for plan, c in tube_checks(result, controller.designs).items()}


__all__ = ["PlanCheck", "tube_checks", "summary_entry"]
