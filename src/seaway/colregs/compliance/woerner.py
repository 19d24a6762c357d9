"""Protocol-based COLREGs scores in [0, 1] after Woerner et al. (docs/colregs.md,
"Published scores").

Sources: K. Woerner, M. R. Benjamin, M. Novitzky, J. J. Leonard, "Quantifying protocol
evaluation for autonomous collision avoidance", Autonomous Robots 43, 2019 (the
algorithms' structure: safety from the CPA, penalties for a non-apparent manoeuvre
and a late one, Rules 13-17 built on them), in the forms that NTNU's evaluation tools
apply: E. Minne's AIS verification code as kept in ``petterhangerhagen/AIS_processing``
(``_score_funcs.py``, ``AutoVerification.py``) and Hagen et al., "Safety and COLREG
evaluation for marine collision avoidance algorithms", Ocean Engineering 2023 (its
parameters in ``NTNU-TTO/SFI-AutoShip-COLAV-simulator``, ``config/evaluator.yaml``).
The paper's own text was not available to us; where the two implementations differ or
contain a slip, the choice made here is stated at the function.

Symbols, per encounter window towards one ship: k_0 its first row (the first risk of
collision), from which course over ground χ and speed changes are measured; k_d the
detection row (the first row inside the encounter radius rho_enc, where the rules' FSM
acts); k_m the first manoeuvre (χ off its value at k_0 by ``course_md_deg`` or the
speed by ``speed_md`` of its value); k_cpa the
closest approach; r the smallest hull-to-hull distance in the window (the hulls are
long and narrow: a centre distance or a circumscribed circle misjudges an abeam pass);
β the ship's bearing from the ASV's bow and
α the ASV's bearing from the ship's bow (both positive to starboard, degrees).
Distances scale with the safety margin ρ_s of (3.22b).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from seaway.colregs.compliance.common import ComplianceSettings, course_over_ground, num
from seaway.colregs.compliance.encounters import (
    STAND_ON,
    Relative,
    Window,
    hull_clearances,
    port_turn,
    relative,
    windows,
)
from seaway.sim.loop import RunResult

RULE_OF = {"head_on": "rule_14", "crossing_give_way": "rule_15", "overtaking": "rule_13",
           "give_way_rule18": "rule_16", "crossing_stand_on": "rule_17",
           "overtaken": "rule_17"}


@dataclass(frozen=True)
class WoernerSettings:
    """The scores' parameters (angles in degrees, speeds as fractions of the speed at
    detection); hull-to-hull distances as multiples of the safety margin ρ_s."""

    detect_rho_enc: bool = True          # detection at rho_enc (else at the first risk)
    r_col: float = 0.0                   # hulls touch: r_col rho_s, ...
    r_nm: float = 0.25
    r_min: float = 0.5
    r_pref: float = 1.0
    gamma_min: float = 0.2               # range-score weights (Hagen et al. 2023)
    gamma_nm: float = 0.3
    gamma_col: float = 0.5
    pose_weight: float = 0.5             # s_theta of S_safety = S_r (1 - s + s S_theta)
    course_md_deg: float = 2.0           # least detectable course change
    course_app_deg: float = 30.0         # readily apparent course change
    speed_md: float = 0.2                # least detectable relative speed change
    speed_app: float = 0.5               # readily apparent relative speed reduction
    starboard_min_deg: float = 10.0      # Rule 14: below this no starboard manoeuvre
    starboard_app_deg: float = 30.0      # Rule 14: a full starboard manoeuvre
    gamma_nsb: float = 0.4               # Rule 14 weights
    gamma_sts: float = 0.6
    gamma_ahead_13: float = 0.3          # Rule 13: passing ahead of the overtaken ship
    ahead_13_deg: float = 45.0
    gamma_ahead_15: float = 0.5          # Rule 15: crossing ahead
    ahead_15_deg: tuple[float, float] = (-25.0, 165.0)
    port_turn_deg: float = 2.0           # Rule 17 (c): a port turn of this size


def _clip(v: float) -> float:
    return float(min(1.0, max(0.0, v)))


def range_score(r: float, r_col: float, r_nm: float, r_min: float, r_pref: float,
                g: tuple[float, float, float] = (0.2, 0.3, 0.5)) -> float:
    """S_r: 1 beyond r_pref, falling linearly by γ_min to r_min, by γ_nm to r_nm and by
    γ_col to r_col, 0 inside (Hagen et al. 2023, the four-range form of Woerner's)."""
    g_min, g_nm, g_col = g
    if r >= r_pref:
        return 1.0
    if r >= r_min:
        return 1.0 - g_min * (r_pref - r) / (r_pref - r_min)
    if r >= r_nm:
        return 1.0 - g_min - g_nm * (r_min - r) / (r_min - r_nm)
    if r >= r_col:
        return _clip(1.0 - g_min - g_nm - g_col * (r_nm - r) / (r_nm - r_col))
    return 0.0


def pose_score(alpha_deg: float, beta_deg: float) -> float:
    """S_θ = (1 - cos α')(1 - cos β') with both angles cut at 90 deg: 1 when each ship
    is abeam of the other at the CPA, 0 when either is bow-on (Woerner's form as in
    ``score_safety``)."""
    a = math.radians(min(abs(alpha_deg), 90.0))
    b = math.radians(min(abs(beta_deg), 90.0))
    return (1.0 - math.cos(a)) * (1.0 - math.cos(b))


def not_apparent(d_course_deg: float, d_speed: float, cfg: WoernerSettings) -> float:
    """P_na: 1 - ((x - md)/(app - md))^2 between the detectable and the apparent change,
    for course and relative speed reduction each (Hagen et al. 2023); combined as
    Woerner's algorithm intends (``penalty_na_maneuver``): no penalty when either change
    is apparent, else the product."""
    def p(x: float, md: float, app: float) -> float:
        if x <= md:
            return 1.0
        if x >= app:
            return 0.0
        return 1.0 - ((x - md) / (app - md)) ** 2
    return p(d_course_deg, cfg.course_md_deg, cfg.course_app_deg) * p(
        d_speed, cfg.speed_md, cfg.speed_app)


def delay_penalty(r_d: float, r_m: float, r_cpa: float) -> float:
    """P_delay = (r_d - r_m) / (r_d - r_cpa) in [0, 1]: 0 for a manoeuvre at detection,
    1 for one at the CPA or none (``penalty_delay``)."""
    if r_d - r_cpa <= 1e-9:
        return 0.0
    return _clip((r_d - r_m) / (r_d - r_cpa))


def port_to_port(alpha_deg: float, beta_deg: float) -> float:
    """S_ptp = ((1 - sin α)/2)^2 ((1 - sin β)/2)^2: 1 for a port-to-port pass (both at
    -90 deg), 0 for starboard to starboard (``score_rule_14``, nautical signs)."""
    a, b = math.radians(alpha_deg), math.radians(beta_deg)
    return ((1 - math.sin(a)) / 2) ** 2 * ((1 - math.sin(b)) / 2) ** 2


def no_starboard(s_deg: float, cfg: WoernerSettings) -> float:
    """P_nsb: 1 below ``starboard_min_deg`` of starboard heading change, 0 beyond
    ``starboard_app_deg``, 1 - ((s - min)/(app - min))^2 between (Hagen et al. 2023;
    the older form in ``score_rule_14`` is inverted and gives 0 for no turn)."""
    lo, hi = cfg.starboard_min_deg, cfg.starboard_app_deg
    if s_deg < lo:
        return 1.0
    if s_deg > hi:
        return 0.0
    return 1.0 - ((s_deg - lo) / (hi - lo)) ** 2


@dataclass(frozen=True)
class EncounterScore:
    """The scores of one encounter window; ``score`` is its rule's."""

    situation: str
    rule: str
    score: float
    parts: Mapping[str, float | None]


@dataclass
class _Motion:
    chi: np.ndarray       # course over ground, unwrapped, deg
    speed: np.ndarray     # m/s
    psi: np.ndarray       # heading, unwrapped, deg
    hull: dict[str, np.ndarray]   # hull-to-hull distance per ship (interpolated poses)
    rows: np.ndarray      # the row of each interpolated pose


def _angles(res: RunResult, name: str, k: int) -> tuple[float, float]:
    """(α, β) at row k, degrees, positive to starboard."""
    x, rec = res.x[k], res.ships[name][k]
    beta = math.atan2(rec[1] - x[1], rec[0] - x[0]) - x[2]
    alpha = math.atan2(x[1] - rec[1], x[0] - rec[0]) - rec[2]
    return (math.degrees(math.remainder(alpha, 2 * math.pi)),
            math.degrees(math.remainder(beta, 2 * math.pi)))


def score_window(res: RunResult, name: str, w: Window, rel: Relative, mo: _Motion,
                 comp: ComplianceSettings, cfg: WoernerSettings) -> EncounterScore:
    """Woerner's scores for one window (Rules 8, 13-17 and safety)."""
    rho_s = comp.roles.rho_s_m
    rng = tuple(f * rho_s for f in (cfg.r_col, cfg.r_nm, cfg.r_min, cfg.r_pref))
    m = (mo.rows >= w.start) & (mo.rows < w.stop)
    r_hull = float(mo.hull[name][m].min())
    inside = np.nonzero(rel.d[w.start:w.cpa + 1] <= comp.roles.rho_enc_m)[0]
    kd = w.start + int(inside[0]) if (cfg.detect_rho_enc and inside.size) else w.start
    kc = max(w.cpa, kd)
    alpha, beta = _angles(res, name, kc)
    s_r = range_score(r_hull, *rng, g=(cfg.gamma_min, cfg.gamma_nm, cfg.gamma_col))
    safety = s_r * (1 - cfg.pose_weight + cfg.pose_weight * pose_score(alpha, beta))
    k0 = w.start               # alterations count from the course before any manoeuvre
    u0 = max(float(mo.speed[k0]), 1e-6)
    seg = slice(k0, kc + 1)
    d_chi = np.abs(mo.chi[seg] - mo.chi[k0])
    d_u = (u0 - mo.speed[seg]) / u0
    moved = np.nonzero((d_chi >= cfg.course_md_deg) | (np.abs(d_u) >= cfg.speed_md))[0]
    km = min(k0 + int(moved[0]), kc) if moved.size else kc
    p_na = not_apparent(float(d_chi.max()), float(max(d_u.max(), 0.0)), cfg)
    p_delay = delay_penalty(float(rel.d[kd]), float(rel.d[km]), float(rel.d[kc]))
    s16 = safety * (1 - p_delay) * (1 - p_na)
    sit = w.situation
    parts: dict[str, float | None] = {"safety": safety, "range": s_r, "alpha_cpa_deg": alpha,
                                      "beta_cpa_deg": beta, "hull_clearance_m": r_hull}
    if sit not in STAND_ON:
        parts.update(rule_8=1 - p_na, delay_penalty=p_delay, rule_16=s16)
    if sit == "head_on":
        stb = float(np.max(mo.psi[k0:kc + 1] - mo.psi[k0]))
        sts = 1.0 - port_to_port(alpha, beta)
        score = safety * _clip(1 - cfg.gamma_nsb * no_starboard(stb, cfg)
                               - cfg.gamma_sts * sts) * (1 - p_delay) * (1 - p_na)
        parts.update(port_to_port=1 - sts, starboard_deg=stb)
    elif sit == "crossing_give_way":
        lo, hi = cfg.ahead_15_deg
        ahead = 1.0 if lo < alpha < hi else 0.0
        score = _clip(s16 - cfg.gamma_ahead_15 * ahead)
        parts["crossed_ahead"] = ahead
    elif sit == "overtaking":
        ahead = 1.0 if abs(alpha) < cfg.ahead_13_deg else 0.0
        score = _clip(s16 - cfg.gamma_ahead_13 * ahead)
        parts["passed_ahead"] = ahead
    elif sit in STAND_ON:
        score, extra = _stand_on(w, rel, mo, safety, cfg)
        parts.update(extra)
    else:
        score = s16
    return EncounterScore(situation=sit, rule=RULE_OF.get(sit, "rule_16"), score=_clip(score),
                          parts=parts)


def _stand_on(w: Window, rel: Relative, mo: _Motion, safety: float, cfg: WoernerSettings
              ) -> tuple[float, dict[str, float]]:
    """S17 = S_safety (1 - P_st)(1 - P_pt) (Hagen et al. 2023): P_st the mean of the
    course and speed changes before the emergency, each scaled from detectable (0) to
    apparent (1); P_pt = 1 for a port turn with the ship on the port side in the
    emergency (Rule 17 (c))."""
    end = w.emergency if w.emergency is not None else w.stop
    kd = w.start               # the stand-on duty starts with the risk of collision
    seg = slice(kd, max(end, kd + 1))
    u0 = max(float(mo.speed[kd]), 1e-6)

    def a(x: float, md: float, app: float) -> float:
        return _clip((x - md) / (app - md))
    d_chi = float(np.max(np.abs(mo.chi[seg] - mo.chi[kd])))
    d_u = float(np.max(np.abs(mo.speed[seg] - u0))) / u0
    p_st = 0.5 * a(d_chi, cfg.course_md_deg, cfg.course_app_deg) + 0.5 * a(
        d_u, cfg.speed_md, cfg.speed_app)
    p_pt = 0.0
    if w.emergency is not None:
        mask = np.zeros(len(mo.psi), dtype=bool)
        mask[w.emergency:w.stop] = rel.bearing[w.emergency:w.stop] < 0
        p_pt = 1.0 if port_turn(mo.psi, mask)[0] >= cfg.port_turn_deg else 0.0
    return safety * (1 - p_st) * (1 - p_pt), {"stand_on_penalty": p_st, "port_turn": p_pt}


def _motion(res: RunResult, substeps: int) -> _Motion:
    hull, rows, _ = hull_clearances(res, substeps)
    return _Motion(chi=course_over_ground(res.x), speed=np.hypot(res.x[:, 3], res.x[:, 4]),
                   psi=np.degrees(np.unwrap(res.x[:, 2])), hull=hull, rows=rows)


@dataclass(frozen=True)
class WoernerScores:
    """Per ship the worst encounter's scores; the run's aggregate is their mean."""

    ships: Mapping[str, EncounterScore]

    @property
    def aggregate(self) -> float | None:
        vals = [s.score for s in self.ships.values()]
        return float(np.mean(vals)) if vals else None

    @property
    def minimum(self) -> float | None:
        vals = [s.score for s in self.ships.values()]
        return float(min(vals)) if vals else None


def woerner_scores(res: RunResult, settings: ComplianceSettings | None = None,
                   woerner: WoernerSettings | None = None) -> WoernerScores:
    """Score every ship's encounter windows; a ship without one is not scored."""
    comp = settings or ComplianceSettings()
    cfg = woerner or WoernerSettings()
    out: dict[str, EncounterScore] = {}
    if len(res.t) < 2:
        return WoernerScores(out)
    mo = _motion(res, comp.clearance_substeps)
    for name in res.ships:
        rel = relative(res, name)
        scored = [score_window(res, name, w, rel, mo, comp, cfg)
                  for w in windows(res, name, comp, rel)]
        if scored:
            out[name] = min(scored, key=lambda s: s.score)
    return WoernerScores(out)


def scores_dict(sc: WoernerScores) -> dict[str, Any]:
    """JSON-able form (summary.json's "woerner")."""
    return {"aggregate": num(sc.aggregate, 4), "minimum": num(sc.minimum, 4),
            "ships": {n: {"situation": s.situation, "rule": s.rule, "score": num(s.score, 4),
                          **{k: num(v, 4) for k, v in s.parts.items()}}
                      for n, s in sc.ships.items()}}
