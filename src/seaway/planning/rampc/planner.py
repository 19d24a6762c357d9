"""The contingency RAMPC planner (Algorithm 7) as a Controller.

Each step: Algorithm 1 of chapter 3 as in :class:`~seaway.planning.mpcc.MPCCPlanner`
(roles, shifted plan, rule half-spaces, heading floor, q_u, path reference); the FPS box
of the set-membership diagnoser (``Health.flags`` ``fps_lo_*``/``fps_hi_*``, chapter 5)
gives theta_bar_t (its centre) and eta_t (its half-widths, per axis), (6.19); without
such a diagnoser the primary plan assumes the healthy model exactly (eta = 0). Then
problem (6.7) is solved warm-started from both shifted plans and the shared first force
f_0 is applied, converted to thrust and angle per azimuth. When the diagnoser detects a
fault (re-initializing its set), the primary plan is warm-started from the contingency
plan, which was planned for exactly that case. A failed solve applies the shifted
previous primary plan, as the chapter-3 planner does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seaway.control.allocation import inputs_of_forces
from seaway.paths import Path
from seaway.planning.backends import IpoptBackend, PlanResult, SolveStatus, WarmStart
from seaway.planning.mpcc import MPCCPlanner, MPCCSettings, _shift
from seaway.planning.problem import NZ
from seaway.planning.rampc.design import TubeDesign
from seaway.planning.rampc.forces import NF
from seaway.planning.rampc.problem import PLANS, RAMPCProblem, RAMPCWeights
from seaway.types import ControlOutput, Observation
from seaway.vessel.model import HEALTHY, THRUSTER_NAMES, VesselModel


@dataclass(frozen=True)
class RAMPCSettings:
    mpcc: MPCCSettings = field(default_factory=MPCCSettings)
    weights: RAMPCWeights = field(default_factory=RAMPCWeights)
    max_wall_time_s: float = 2.0


def fps_box(flags: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """(theta_bar, eta) of (6.19) from a set-membership diagnoser's flags, or None."""
    try:
        lo = np.array([flags[f"fps_lo_{t}"] for t in THRUSTER_NAMES], dtype=float)
        hi = np.array([flags[f"fps_hi_{t}"] for t in THRUSTER_NAMES], dtype=float)
    except KeyError:
        return None
    lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
    return 0.5 * (lo + hi), 0.5 * np.maximum(hi - lo, 0.0)


class RAMPCPlanner(MPCCPlanner):
    """Primary and contingency plans sharing their first input (6.7)."""

    def __init__(self, model: VesselModel, path: Path, reference_speed: float, dt_s: float,
                 design: TubeDesign, settings: RAMPCSettings | None = None) -> None:
        self.rcfg = settings or RAMPCSettings()
        cfg = self.rcfg.mpcc
        self.model, self.path, self.u_ref, self.dt = model, path, reference_speed, dt_s
        self.cfg = cfg
        self.design = design
        self.prob = RAMPCProblem(model, cfg.size, cfg.weights, design, self.rcfg.weights)
        self.backend = IpoptBackend(self.prob, max_wall_time_s=self.rcfg.max_wall_time_s)
        self._init_state()
        self._contingency: tuple[np.ndarray, np.ndarray] | None = None
        self._tubes: dict[str, np.ndarray] = {}
        self._detected = False

    def _initial_guess(self, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Z, _ = super()._initial_guess(z0)
        half = self.model.steady_surge_thrust(self.u_ref) / 2
        return Z, np.tile([half, 0.0, half, 0.0, 0.0], (self.prob.N, 1))

    def _tube_guess(self, F: np.ndarray, Z: np.ndarray) -> dict[str, np.ndarray]:
        N, d = self.prob.N, self.design
        delta = d.n_bar * d.rho ** np.arange(N + 1) + d.d_bar * (
            1 - d.rho ** np.arange(N + 1)) / (1 - d.rho)
        delta = np.minimum(delta, d.delta_bar)
        return {"z": Z, "f": F, "delta": delta, "w": np.full(N, d.d_bar)}

    def step(self, obs: Observation) -> ControlOutput:
        sd = self._prepare(obs)
        health = obs.health
        box = fps_box(dict(health.flags))
        theta_bar, eta = box if box is not None else (HEALTHY.copy(), np.zeros(3))
        self.theta = theta_bar
        newly = health.detected and not self._detected
        self._detected = health.detected
        dk = self.prob.size.dk_s
        if self._contingency is None:
            Zc, Fc = sd.Zs.copy(), sd.Us.copy()
        else:
            Zc, Fc = _shift(*self._contingency, self.dt / dk)
            Zc[:, 2] += 2 * math.pi * round((sd.z0[2] - Zc[0, 2]) / (2 * math.pi))
            Zc[:, 6] += sd.z0[6] - Zc[0, 6]
            Zc[0] = sd.z0
        Za, Fa = (Zc.copy(), Fc.copy()) if newly else (sd.Zs, sd.Us)
        guess = {"primary": self._tube_guess(Fa, Za), "contingency": self._tube_guess(Fc, Zc)}
        p = self.prob.parameters(theta_bar, eta, self.u_ref, sd.q_u, sd.ref, sd.L, sd.lv)
        lbw, ubw = self.prob.bounds(sd.z0)
        res: PlanResult = self.backend.solve(p, lbw, ubw, WarmStart(self.prob.pack(guess)))
        if res.status is not SolveStatus.OK:
            self.failures += 1
        if res.usable:
            a, c = (self.prob.unpack(res.w, plan) for plan in PLANS)
            self._plan = (a["z"], a["f"])
            self._contingency = (c["z"], c["f"])
            self._tubes = {"primary": a["delta"], "contingency": c["delta"]}
            f_cmd = a["f"][0].copy()
            Z, Zc_out = a["z"], c["z"]
        else:
            self._plan = (sd.Zs, sd.Us)
            self._contingency = (Zc, Fc)
            f_cmd = sd.Us[0].copy()
            Z, Zc_out = sd.Zs, Zc
        last = np.asarray(obs.last_input, dtype=float)
        u_cmd = inputs_of_forces(f_cmd[:NF], self.model.params, (last[3], last[4]))
        u_cmd = np.clip(u_cmd, self.model.input_lower, self.model.input_upper)
        tubes = self._tubes or {k: np.zeros(self.prob.N + 1) for k in PLANS}
        log_row = {"solve_ms": res.solve_ms, "iterations": float(res.iterations),
                   "q_u": sd.q_u, "n_constrained": float(sd.L.shape[1]),
                   "cost": res.cost, "violation": res.max_violation, "s": self._s,
                   "failures": float(self.failures),
                   "eta_max": float(eta.max()),
                   "delta_N": float(tubes["primary"][-1]),
                   "delta_N_contingency": float(tubes["contingency"][-1])}
        extras = self._extras(obs, sd, Z)
        extras.update({"contingency_xy": Zc_out[:, :2].copy(),
                       "tube_radius": self.design.eps_o * tubes["primary"],
                       "contingency_tube_radius": self.design.eps_o * tubes["contingency"],
                       "theta_bar": theta_bar, "eta": eta})
        return ControlOutput(u=u_cmd, roles=dict(self.roles), log=log_row,
                             status=str(res.status), extras=extras)


__all__ = ["RAMPCPlanner", "RAMPCSettings", "fps_box", "NZ"]
