"""The contingency RAMPC planner (Algorithm 7) as a Controller.

Each step: Algorithm 1 of chapter 3 as in :class:`~seaway.planning.mpcc.MPCCPlanner`
(roles, shifted plan, rule half-spaces, heading floor, q_u, path reference; with
``plan_halfspaces`` the rule half-spaces of every plan about its own prediction); the FPS box
of the set-membership diagnoser (``Health.flags`` ``fps_lo_*``/``fps_hi_*``, chapter 5)
gives theta_bar_t (its centre) and eta_t (its half-widths, per axis), (6.19); without
such a diagnoser the primary plan assumes the healthy model exactly (eta = 0). Then
problem (6.7) is solved warm-started from the four shifted plans and the shared first force
f_0 is applied, converted to thrust and angle per azimuth. Backends (``mpcc.backend``):
``ipopt``, the converged reference, and ``rti``, SQP real-time iteration on HPIPM's tree
QP (:mod:`seaway.planning.rampc.rti`). When the diagnoser isolates a
fault in thruster i, the primary plan is warm-started from thruster i's contingency plan,
which was planned for exactly that case. A failed solve applies the shifted
previous primary plan, as the chapter-3 planner does; after RESEED_AFTER failed solves in
a row every plan is re-seeded from the measured state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from seaway.control.allocation import inputs_of_forces
from seaway.geometry import turns
from seaway.paths import Path
from seaway.planning.backends import IpoptBackend, PlanResult, SolveStatus, WarmStart
from seaway.planning.mpcc import MPCCPlanner, MPCCSettings, StepData, _shift
from seaway.planning.problem import NZ
from seaway.planning.rampc.design import TubeDesign
from seaway.planning.rampc.forces import NF, norm_epigraph
from seaway.planning.rampc.problem import (
    CONTINGENCY,
    PLAN_TAGS,
    PLANS,
    RAMPCProblem,
    RAMPCWeights,
    terminal_slopes,
)
from seaway.types import ControlOutput, Observation
from seaway.vessel.model import HEALTHY, THRUSTER_NAMES, VesselModel


@dataclass(frozen=True)
class RAMPCSettings:
    mpcc: MPCCSettings = field(default_factory=MPCCSettings)
    weights: RAMPCWeights = field(default_factory=RAMPCWeights)
    max_iter: int = 300                   # IPOPT iterations per solve (deterministic)
    max_wall_time_s: float = 30.0         # a safety net; results then depend on the machine
    #: each contingency plan's rule half-spaces about its own shifted prediction (stage 1
    #: the primary's); off, every plan keeps the primary's. Off by default: on, the
    #: chapter-6 campaign had 3 collisions for (c) instead of 0 (docs/rampc.md)
    plan_halfspaces: bool = False


def fps_box(flags: dict, isolated: str | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """(theta_bar, eta) of (6.19) from a set-membership diagnoser's flags, or None: the
    bounding box of the diagnoser's FPS box intersected with the fault set (6.4).

    ``isolated``: the thruster the diagnoser isolated. A fault isolated in thruster i is a
    single fault (the hypothesis of (6.4) and of the contingency plans): the others are
    healthy, theta_j = 1, wherever the FPS box still holds 1 for them; a box that
    excludes it (a multiple fault) is kept as it is. Without this the box's bounding box
    of (6.4) keeps two-thruster partial faults in the primary plan (a lost right azimuth
    left the left one in [0.57, 1] with eta 0.22 for good: the tube outgrew its bound
    whenever the plan used thrust, the least-violation plans applied none, and without
    thrust the diagnoser learned nothing more; docs/rampc.md)."""
    try:
        lo = np.array([flags[f"fps_lo_{t}"] for t in THRUSTER_NAMES], dtype=float)
        hi = np.array([flags[f"fps_hi_{t}"] for t in THRUSTER_NAMES], dtype=float)
    except KeyError:
        return None
    lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
    if isolated in THRUSTER_NAMES:
        others = np.array([t != isolated for t in THRUSTER_NAMES])
        if np.all(hi[others] >= 1.0 - 1e-9):
            lo[others] = hi[others] = 1.0
    # the feasible set lies in the prior set Theta_0 = {theta in [0, 1]^3: sum theta >= 2}
    # (6.4), the hull of the single faults: theta_i >= 2 - sum_{j != i} hi_j. Once a
    # thruster is known to be nearly lost the others are known nearly healthy (hi_l =
    # 0.02 gives theta_b >= 0.98 while right is healthy), also those the diagnoser cannot
    # excite (the bow thruster's box stays [0, 1] while the plans leave it nearly idle)
    floor = 2.0 - (hi.sum() - hi)
    if np.all(np.maximum(lo, floor) <= hi):        # empty: a multiple fault, keep the box
        lo = np.maximum(lo, floor)
    return 0.5 * (lo + hi), 0.5 * np.maximum(hi - lo, 0.0)


Designs = TubeDesign | Mapping[str, TubeDesign]
#: consecutive failed solves after which every plan is re-seeded from the measured state
RESEED_AFTER = 2


class RAMPCPlanner(MPCCPlanner):
    """Primary and contingency plans sharing their first input (6.7)."""

    # (6.7g) tightens a row by the tube's position error where it has a_xy != 0 and keeps
    # rows with a_xy = 0 (the heading floors) to the primary plan: the floors stay on the
    # heading; and the path's pull stays that of (3.11), as validated in chapter 6
    track_floor = False
    bounded_return = False

    def __init__(self, model: VesselModel, path: Path, reference_speed: float, dt_s: float,
                 design: Designs | Callable[[], Designs],
                 settings: RAMPCSettings | None = None) -> None:
        """``design``: one tube design for every plan or one per plan (``load_designs``),
        or a function returning them: the offline designs (minutes when not cached) and
        the problem are then built at the first step, not at construction."""
        self.rcfg = settings or RAMPCSettings()
        cfg = self.rcfg.mpcc
        self.model, self.path, self.u_ref, self.dt = model, path, reference_speed, dt_s
        self.cfg = cfg
        self._design_source = design
        self._designs: Designs | None = None if callable(design) else design
        self._prob: RAMPCProblem | None = None
        self._init_state()
        self._contingency: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._tubes: dict[str, np.ndarray] = {}
        self._isolated = False
        self._fail_streak = 0

    @property
    def built(self) -> bool:
        """Whether the designs and the problem exist (they are built at the first step)."""
        return self._prob is not None

    @property
    def designs(self) -> dict[str, TubeDesign]:
        """The tube design of every plan (PLANS)."""
        return self.prob.designs

    @property
    def design(self) -> TubeDesign:
        """The primary plan's tube design."""
        return self.prob.designs["primary"]

    @property
    def prob(self) -> RAMPCProblem:
        if self._prob is None:
            if self._designs is None:
                self._designs = self._design_source()
            cfg = self.rcfg.mpcc
            self._prob = RAMPCProblem(self.model, cfg.size, cfg.weights, self._designs,
                                      self.rcfg.weights)
            if cfg.backend == "rti":
                from seaway.planning.rampc.rti import RAMPCRTIBackend

                self.backend = RAMPCRTIBackend(self._prob)
            elif cfg.backend == "ipopt":
                self.backend = IpoptBackend(self._prob, max_iter=self.rcfg.max_iter,
                                            max_wall_time_s=self.rcfg.max_wall_time_s)
            else:
                raise ValueError(f"unknown RAMPC backend '{cfg.backend}' (ipopt, rti)")
        return self._prob

    def _initial_guess(self, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Z, _ = super()._initial_guess(z0)
        half = self.model.steady_surge_thrust(self.u_ref) / 2
        return Z, np.tile([half, 0.0, half, 0.0, 0.0], (self.prob.N, 1))

    def _tube_guess(self, F: np.ndarray, Z: np.ndarray, plan: str = "primary"
                    ) -> dict[str, np.ndarray]:
        N, d = self.prob.N, self.designs[plan]
        return {"z": Z, "f": F, "t": norm_epigraph(F), "delta": self._nominal_tube(plan),
                "w": np.full(N, d.d_bar)}

    def _nominal_tube(self, plan: str) -> np.ndarray:
        """delta_k of (6.7d) with w = d_bar (no parametric part), k = 0..N."""
        k, d = np.arange(self.prob.N + 1), self.designs[plan]
        delta = d.n_bar * d.rho ** k + d.d_bar * (1 - d.rho ** k) / (1 - d.rho)
        return np.minimum(delta, d.delta_bar)

    def _rotation_margin(self, plan: str = "primary") -> np.ndarray:
        """eps_o delta_k of (6.38) per stage, from the previous tubes shifted by one step
        (dk = dt, checked by the loader; the nominal tube guess at the first step, the
        last usable tubes after a failed solve): the rule half-spaces then rotate no
        further than keeps the shifted prediction they are built about feasible for the
        tightening. With ``plan_halfspaces`` each plan's own; otherwise, as all plans
        share the primary's half-spaces, the largest over the plans."""
        def own(q: str) -> np.ndarray:
            prev = self._tubes.get(q)
            delta = self._nominal_tube(q) if prev is None else np.r_[prev[1:], prev[-1]]
            return self.designs[q].eps_o * delta

        if self.rcfg.plan_halfspaces:
            return own(plan)
        return np.max([own(q) for q in self.designs], axis=0)

    def _plan_rows(self, obs: Observation, sd: StepData, Za: np.ndarray,
                   shifted: dict[str, tuple[np.ndarray, np.ndarray]]
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """``plan_halfspaces``: every plan's rule half-spaces about its own prediction
        (Algorithm 1 per plan: the same ships, roles and Rule 8.b state, its own margin).
        Stage 1 keeps the primary's in every plan: the shared first input fixes that stage
        up to the plans' parameters, and two rotations about two predictions of nearly
        the same point can leave it no room."""
        rows = {}
        if Za is not sd.Zs:
            rows["primary"] = self._pose_rows(Za, obs, sd.apparent, self._rotation_margin(),
                                              sd.floor, sd.cols)[2:]
        L1, l1 = rows.get("primary", (sd.L, sd.lv))
        for plan, (Zc, _) in shifted.items():
            Lc, lc = self._pose_rows(Zc, obs, sd.apparent, self._rotation_margin(plan),
                                     sd.floor, sd.cols)[2:]
            Lc[0], lc[0] = L1[0], l1[0]
            rows[plan] = (Lc, lc)
        return rows

    def step(self, obs: Observation) -> ControlOutput:
        self.prob                                  # noqa: B018 (builds it at the first step)
        sd = self._prepare(obs)
        health = obs.health
        box = fps_box(dict(health.flags), health.isolated_as or None)
        theta_bar, eta = box if box is not None else (HEALTHY.copy(), np.zeros(3))
        self.theta = theta_bar
        newly = bool(health.isolated_as) and not self._isolated
        self._isolated = bool(health.isolated_as)
        dk = self.prob.size.dk_s
        shifted: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for plan in CONTINGENCY:
            if plan not in self._contingency:
                shifted[plan] = (sd.Zs.copy(), sd.Us.copy())
                continue
            Zc, Fc = _shift(*self._contingency[plan], self.dt / dk)
            Zc[:, 2] += turns(Zc[0, 2], sd.z0[2])
            Zc[:, 6] += sd.z0[6] - Zc[0, 6]
            Zc[0] = sd.z0
            shifted[plan] = (Zc, Fc)
        # at an isolation the primary plan continues from that thruster's contingency plan
        if newly and health.isolated_as in shifted:
            Za, Fa = (v.copy() for v in shifted[health.isolated_as])
        else:
            Za, Fa = sd.Zs, sd.Us
        if self._fail_streak >= RESEED_AFTER:
            # the shifted plans have drifted from the vessel for several steps: start every
            # plan afresh from the measured state (as at the first step)
            Za, Fa = self._initial_guess(sd.z0)
            shifted = {plan: (Za.copy(), Fa.copy()) for plan in CONTINGENCY}
        plan_rows = (self._plan_rows(obs, sd, Za, shifted) if self.rcfg.plan_halfspaces
                     else {})
        guess = {"primary": self._tube_guess(Fa, Za),
                 **{plan: self._tube_guess(F, Z, plan) for plan, (Z, F) in shifted.items()}}
        ref = sd.ref.copy()         # path angle next to the planned heading (terminal cost)
        ref[2] += turns(ref[2], Za[:, 2])
        slopes = terminal_slopes(Za[-1, 3], Za[-1, 2] - ref[2, -1])
        p = self.prob.parameters(theta_bar, eta, self.u_ref, sd.q_u, ref, sd.L, sd.lv,
                                 plan_rows, slopes)
        lbw, ubw = self.prob.bounds(sd.z0)
        # the previous solve's multipliers, unshifted (a receding horizon changes them
        # slowly); none after an isolation, when the primary plan is re-seeded
        lam_g, lam_x = (None, None) if newly else self._duals
        res: PlanResult = self.backend.solve(p, lbw, ubw,
                                             WarmStart(self.prob.pack(guess), lam_g, lam_x))
        self._duals = (res.lam_g, res.lam_x) if res.usable else (None, None)
        self._fail_streak = 0 if res.usable else self._fail_streak + 1
        if res.status is not SolveStatus.OK:
            self.failures += 1
        pred: dict[str, float] = {}
        if res.usable:
            plans = {plan: self.prob.unpack(res.w, plan) for plan in PLANS}
            for plan, v in plans.items():                # the one-step tube, for tube_checks
                tag = PLAN_TAGS[plan]
                pred.update({f"tube_{tag}_x{i}": float(v["z"][1, i]) for i in range(6)})
                pred[f"tube_{tag}_delta1"] = float(v["delta"][1])
            a = plans["primary"]
            self._plan = (a["z"], a["f"])
            self._contingency = {plan: (plans[plan]["z"], plans[plan]["f"])
                                 for plan in CONTINGENCY}
            self._tubes = {plan: v["delta"] for plan, v in plans.items()}
            f_cmd = a["f"][0].copy()
            Z = a["z"]
        else:
            self._plan = (sd.Zs, sd.Us)
            self._contingency = shifted
            f_cmd = sd.Us[0].copy()
            Z = sd.Zs
        last = np.asarray(obs.last_input, dtype=float)
        u_cmd = inputs_of_forces(f_cmd[:NF], self.model.params, (last[3], last[4]))
        u_cmd = np.clip(u_cmd, self.model.input_lower, self.model.input_upper)
        tubes = self._tubes or {k: np.zeros(self.prob.N + 1) for k in PLANS}
        log_row = {"solve_ms": res.solve_ms, "iterations": float(res.iterations),
                   "q_u": sd.q_u, "n_constrained": float(sd.L.shape[1]),
                   "cost": res.cost, "violation": res.max_violation, "s": self._s,
                   "failures": float(self.failures),
                   "fallbacks": float(getattr(self.backend, "fallbacks", 0)),
                   "eta_max": float(eta.max()),
                   "delta_N": float(tubes["primary"][-1]),
                   "delta_N_contingency": float(max(tubes[c][-1] for c in CONTINGENCY)),
                   **{f"delta_N_{c}": float(tubes[c][-1]) for c in CONTINGENCY},
                   **{f"theta_bar_{i}": float(theta_bar[i]) for i in range(3)},
                   **{f"eta_{i}": float(eta[i]) for i in range(3)}, **pred}
        extras = self._extras(obs, sd, Z)
        eo = {plan: d.eps_o for plan, d in self.designs.items()}
        extras.update({"contingency_xy": {c: self._contingency[c][0][:, :2].copy()
                                          for c in CONTINGENCY},
                       "tube_radius": eo["primary"] * tubes["primary"],
                       "contingency_tube_radius": {c: eo[c] * tubes[c] for c in CONTINGENCY},
                       "theta_bar": theta_bar, "eta": eta})
        return ControlOutput(u=u_cmd, roles=dict(self.roles), log=log_row,
                             status=str(res.status), extras=extras)


__all__ = ["RAMPCPlanner", "RAMPCSettings", "fps_box", "NZ"]
