"""Whole-encounter COLREGs judgement, per ship (docs/colregs.md, "Whole encounters").

Everything is measured on the true motion: the ASV's state x and the ships' recorded
poses and speeds. Alterations are judged on the ASV's course over ground
psi + atan2(v, u), unwrapped over the run: the rules speak of course, which is what
another ship sees on radar, and a fully actuated hull can turn its bow without
changing its track. Towards each ship the record is
cut into *windows*:

- a window opens at the first row with a risk of collision by the straight-line CPA:
  d_CPA < R with 0 <= t_CPA <= ``risk_horizon_s``, or the centre distance itself
  below R, where R = rho + rho^i + rho_s is the risk radius of (3.22b);
- it closes at the first later row where the ship is *past and clear*: the two are
  opening (t_CPA < 0) and the centre distance is at least R. A window still open at
  the end of the run closes there; a risk that returns within ``clear_hold_s`` of the
  close continues the same window.

The situation is classified once, at the window's first row, from the geometry alone
(terms (3.22)): ``give_way_rule18`` (the ship is not power-driven), ``overtaking`` (the
ASV is in the ship's stern sector), ``overtaken`` (the ship is abaft the ASV's beam),
``head_on`` (T_hdn), ``crossing_give_way`` (T_str, or T_brn with the ship to
starboard), else ``crossing_stand_on``. The last two of the stand-on kinds may turn
into an *emergency*: from the first row inside rho_emg with a risk of collision on.

Checks per window (each combined over a ship's windows: fails if any fails, the
worst value):

- ``clearance``: smallest hull-to-hull distance over the run > 0 (every ship);
- ``head_on_starboard``: the largest starboard course change from the window's
  first row, until the closest approach, is at least ``starboard_turn_deg``;
- ``head_on_port_to_port``: the ship's relative bearing at the closest approach < 0;
- ``crossing_astern``: at every crossing of the ship's track line, the ASV is astern;
- ``overtaking_passing_distance``: smallest hull-to-hull distance >= w^i;
- ``no_port_turn_towards``: in give-way windows, and in stand-on windows from the
  emergency on, the largest port turn (fall of the course from its running maximum)
  over rows with the ship in ``port_sector_deg`` (port side to dead ahead) stays
  within ``port_tolerance_deg`` (Rules 14, 15, 17 (c));
- ``stand_on_course`` / ``stand_on_speed``: in stand-on windows until the emergency,
  leaving out rows where the ASV gives way to another ship, course and speed stay
  within ``stand_on_heading_deg`` / ``stand_on_speed_mps`` of their values at the start
  of each stretch between such rows (Rule 17 (a)(i), judged from the first risk of
  collision);
- ``rule_8b_apparent``: over the whole give-way manoeuvre (window start to closest
  approach) and over an emergency (its start to the closest approach), the largest
  course change reaches ``apparent_heading_deg`` or the largest speed change
  ``apparent_speed_mps`` (value: the larger ratio, >= 1 passes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from seaway.colregs.compliance.common import (
    Check,
    ComplianceSettings,
    boxes,
    course_over_ground,
    crossing_astern,
    hull_distances,
    interp_poses,
    na,
    ship_state,
    worst,
)
from seaway.colregs.encounter import encounter, terms
from seaway.sim.loop import RunResult

ENCOUNTER_CHECKS = (
    "clearance",
    "head_on_starboard",
    "head_on_port_to_port",
    "crossing_astern",
    "overtaking_passing_distance",
    "no_port_turn_towards",
    "stand_on_course",
    "stand_on_speed",
    "rule_8b_apparent",
)
GIVE_WAY = ("head_on", "crossing_give_way", "overtaking", "give_way_rule18")
STAND_ON = ("crossing_stand_on", "overtaken")

_OPS = {"clearance": ">", "head_on_starboard": ">=", "head_on_port_to_port": "<",
        "crossing_astern": "<", "overtaking_passing_distance": ">=",
        "no_port_turn_towards": "<=", "stand_on_course": "<=", "stand_on_speed": "<=",
        "rule_8b_apparent": ">="}


@dataclass(frozen=True)
class Relative:
    """A ship seen from the ASV at every row: (3.16)-(3.20) on the true motion."""

    d: np.ndarray           # centre distance, m
    t_cpa: np.ndarray       # s, negative when opening
    d_cpa: np.ndarray       # m (the distance itself when opening)
    bearing: np.ndarray     # rad in [-pi, pi), positive to starboard
    fwd: np.ndarray         # the ship's position in the ASV's body frame, m
    stbd: np.ndarray


def relative(res: RunResult, name: str) -> Relative:
    """Distance, CPA and bearing of ship ``name`` at every row of the run."""
    x, rec = res.x, res.ships[name]
    c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
    v_asv = np.column_stack([c * x[:, 3] - s * x[:, 4], s * x[:, 3] + c * x[:, 4]])
    v_ship = rec[:, 3:4] * np.column_stack([np.cos(rec[:, 2]), np.sin(rec[:, 2])])
    dp, dv = x[:, :2] - rec[:, :2], v_asv - v_ship
    vv = np.sum(dv * dv, axis=1)
    t_cpa = np.where(vv > 1e-12, -np.sum(dv * dp, axis=1) / np.maximum(vv, 1e-12), 0.0)
    d = np.hypot(dp[:, 0], dp[:, 1])
    closest = dp + np.maximum(t_cpa, 0.0)[:, None] * dv
    d_cpa = np.where(t_cpa >= 0, np.hypot(closest[:, 0], closest[:, 1]), d)
    fwd, stbd = -(c * dp[:, 0] + s * dp[:, 1]), -(-s * dp[:, 0] + c * dp[:, 1])
    return Relative(d=d, t_cpa=t_cpa, d_cpa=d_cpa, bearing=np.arctan2(stbd, fwd),
                    fwd=fwd, stbd=stbd)


@dataclass(frozen=True)
class Window:
    """Rows [start, stop) of one encounter with one ship, and what happened in it."""

    situation: str
    start: int
    stop: int
    cpa: int                # row of the smallest centre distance in the window
    emergency: int | None   # first row of an emergency (stand-on kinds), else None
    t_start: float
    t_end: float
    t_cpa: float
    t_emergency: float | None
    bearing_deg: float      # relative bearing at the start
    course_deg: float       # relative course at the start, [0, 360)

    @property
    def give_way(self) -> bool:
        return self.situation in GIVE_WAY


@dataclass(frozen=True)
class EncounterVerdict:
    """All whole-encounter checks for one ship; ``situation`` is the first window's."""

    situation: str
    checks: Mapping[str, Check]
    windows: tuple[Window, ...] = ()

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks.values() if c.passed is not None)


def risk_radius(res: RunResult, name: str, cfg: ComplianceSettings) -> float:
    """R = rho + rho^i + rho_s of (3.22b)."""
    length, width = res.ship_dims[name]
    return res.ego_radius + math.hypot(length / 2, width / 2) + cfg.roles.rho_s_m


def classify(res: RunResult, name: str, k: int, cfg: ComplianceSettings) -> str:
    """The situation towards ship ``name`` at row ``k``, from the geometry (3.22)."""
    ship = ship_state(res, name, k)
    e = encounter(res.x[k], ship)
    tm = terms(e, res.ego_radius, ship.radius, cfg.roles)
    if ship.status.forces_give_way:
        return "give_way_rule18"
    if tm.ovr:
        return "overtaking"
    if abs(e.bearing) >= 5 * math.pi / 8:
        return "overtaken"
    if tm.hdn:
        return "head_on"
    if tm.str or (tm.brn and tm.stb):
        return "crossing_give_way"
    return "crossing_stand_on"


def windows(res: RunResult, name: str, cfg: ComplianceSettings | None = None,
            rel: Relative | None = None) -> tuple[Window, ...]:
    """The encounter windows towards ship ``name``, in time order."""
    cfg = cfg or ComplianceSettings()
    rel = rel or relative(res, name)
    R = risk_radius(res, name, cfg)
    risk = ((rel.d_cpa < R) & (rel.t_cpa >= 0) & (rel.t_cpa <= cfg.risk_horizon_s)) | (rel.d < R)
    clear = (rel.t_cpa < 0) & (rel.d >= R)
    spans: list[list[int]] = []
    n, k = len(res.t), 0
    while k < n:
        if not risk[k]:
            k += 1
            continue
        later = np.nonzero(clear[k + 1:])[0]
        stop = k + 1 + int(later[0]) if later.size else n
        if spans and res.t[k] - res.t[spans[-1][1]] < cfg.clear_hold_s:
            spans[-1][1] = stop         # clear too briefly: the same encounter goes on
        else:
            spans.append([k, stop])
        k = stop
    return tuple(_window(res, name, cfg, rel, a, b) for a, b in spans)


def _window(res: RunResult, name: str, cfg: ComplianceSettings, rel: Relative,
            a: int, b: int) -> Window:
    sit = classify(res, name, a, cfg)
    cpa = a + int(np.argmin(rel.d[a:b]))
    em = None
    if sit in STAND_ON:
        R = risk_radius(res, name, cfg)
        inside = (rel.d[a:b] < cfg.roles.rho_emg_m) & (rel.d_cpa[a:b] < R)
        em = a + int(np.argmax(inside)) if inside.any() else None
    course = math.degrees((res.ships[name][a, 2] - res.x[a, 2]) % (2 * math.pi))
    return Window(situation=sit, start=a, stop=b, cpa=cpa, emergency=em,
                  t_start=float(res.t[a]), t_end=float(res.t[b - 1]), t_cpa=float(res.t[cpa]),
                  t_emergency=float(res.t[em]) if em is not None else None,
                  bearing_deg=math.degrees(float(rel.bearing[a])), course_deg=course)


# ---------------------------------------------------------------- motion measures


def port_turn(psi_deg: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Largest fall of the heading from its running maximum (a turn to port, deg) within
    the contiguous stretches of ``mask``; and the row where it ends."""
    best, where = 0.0, -1
    k, n = 0, len(mask)
    while k < n:
        if not mask[k]:
            k += 1
            continue
        j = k
        while j < n and mask[j]:
            j += 1
        seg = psi_deg[k:j]
        fall = np.maximum.accumulate(seg) - seg
        i = int(np.argmax(fall))
        if fall[i] > best:
            best, where = float(fall[i]), k + i
        k = j
    return best, where


@dataclass
class _Run:
    res: RunResult
    cfg: ComplianceSettings
    course: np.ndarray        # course over ground, unwrapped, deg
    speed: np.ndarray         # speed over ground, m/s
    dist: dict[str, np.ndarray]   # hull-to-hull distance per ship (interpolated poses)
    rows: np.ndarray          # the row of each interpolated pose
    times: np.ndarray


def _t(run: _Run, k: int) -> str:
    return f"t={run.res.t[k]:.2f}s"


def _port_turn_check(run: _Run, rel: Relative, w: Window) -> Check:
    cfg = run.cfg
    a = w.emergency if w.emergency is not None and not w.give_way else w.start
    lo, hi = (math.radians(v) for v in cfg.port_sector_deg)
    mask = np.zeros(len(run.course), dtype=bool)
    mask[a:w.stop] = (rel.bearing[a:w.stop] >= lo) & (rel.bearing[a:w.stop] <= hi)
    turn, k = port_turn(run.course, mask)
    span = f"{_t(run, a)}-{w.t_end:.2f}s"
    where = f", ending {_t(run, k)}" if k >= 0 else ""
    return Check(turn <= cfg.port_tolerance_deg, turn, cfg.port_tolerance_deg,
                 f"{w.situation}: largest port turn with the ship on the port side or dead "
                 f"ahead {turn:.1f} deg{where} ({span}, until past and clear)", "<=")


def _head_on(run: _Run, rel: Relative, w: Window) -> list[tuple[str, Check]]:
    cfg, a = run.cfg, w.start
    stb = float(np.max(run.course[a:w.cpa + 1] - run.course[a]))
    brg = math.degrees(float(rel.bearing[w.cpa]))
    return [
        ("head_on_starboard", Check(
            stb >= cfg.starboard_turn_deg, stb, cfg.starboard_turn_deg,
            f"largest starboard course change {stb:.1f} deg, {_t(run, a)} until the "
            f"closest approach {_t(run, w.cpa)}", ">=")),
        ("head_on_port_to_port", Check(
            brg < 0.0, brg, 0.0, f"relative bearing {brg:.1f} deg at the closest approach "
            f"{_t(run, w.cpa)} (centre distance {rel.d[w.cpa]:.2f} m)", "<")),
    ]


def _overtaking(run: _Run, name: str, w: Window) -> Check:
    width = run.res.ship_dims[name][1]
    m = (run.rows >= w.start) & (run.rows < w.stop)
    dmin = float(run.dist[name][m].min())
    return Check(dmin >= width, dmin, width, f"smallest hull-to-hull distance {dmin:.3f} m "
                 f"t={w.t_start:.2f}-{w.t_end:.2f}s", ">=")


def _apparent(run: _Run, a: int, w: Window, what: str) -> Check:
    cfg = run.cfg
    rows = slice(a, max(w.cpa, a) + 1)
    dpsi = float(np.max(np.abs(run.course[rows] - run.course[a])))
    dspd = float(np.max(np.abs(run.speed[rows] - run.speed[a])))
    ratio = max(dpsi / cfg.apparent_heading_deg, dspd / cfg.apparent_speed_mps)
    return Check(ratio >= 1.0, ratio, 1.0,
                 f"{what} {_t(run, a)} until the closest approach {_t(run, w.cpa)}: course "
                 f"change {dpsi:.1f} deg (>= {cfg.apparent_heading_deg:g}), speed change "
                 f"{dspd:.3f} m/s (>= {cfg.apparent_speed_mps:g})", ">=")


def _stretches(mask: np.ndarray, offset: int) -> list[tuple[int, int]]:
    """The contiguous runs [a, b) of True in ``mask``, as rows ``offset`` + i."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return [(offset + int(a), offset + int(b))
            for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True)]


def _stand_on(run: _Run, w: Window, busy: np.ndarray) -> list[tuple[str, Check]]:
    cfg = run.cfg
    end = w.emergency if w.emergency is not None else w.stop
    free = ~busy[w.start:end]
    rows = int(free.sum())
    h, v = cfg.stand_on_heading_deg, cfg.stand_on_speed_mps
    if not rows:
        why = "the ASV gave way to another ship throughout the stand-on duty"
        return [("stand_on_course", na(h, "<=", why)), ("stand_on_speed", na(v, "<=", why))]
    # each stretch between duties towards other ships keeps the course it starts with
    dpsi = dspd = 0.0
    for a, b in _stretches(free, w.start):
        dpsi = max(dpsi, float(np.max(np.abs(run.course[a:b] - run.course[a]))))
        dspd = max(dspd, float(np.max(np.abs(run.speed[a:b] - run.speed[a]))))
    left = end - w.start - rows
    until = "the emergency" if w.emergency is not None else "past and clear"
    span = (f"{w.situation} {_t(run, w.start)} until {until} {_t(run, end - 1)}, "
            f"{rows} row(s)" + (f", {left} left out (giving way to another ship; each "
                                "stretch judged from its first row)" if left else ""))
    return [("stand_on_course", Check(dpsi <= h, dpsi, h,
                                      f"largest course change {dpsi:.1f} deg, {span}", "<=")),
            ("stand_on_speed", Check(dspd <= v, dspd, v,
                                     f"largest speed change {dspd:.3f} m/s, {span}", "<="))]


def _window_checks(run: _Run, name: str, rel: Relative, w: Window, busy: np.ndarray
                   ) -> list[tuple[str, Check]]:
    out: list[tuple[str, Check]] = []
    if w.give_way:
        out.append(("rule_8b_apparent", _apparent(run, w.start, w, f"give-way {w.situation}")))
        out.append(("no_port_turn_towards", _port_turn_check(run, rel, w)))
        if w.situation == "head_on":
            out += _head_on(run, rel, w)
        elif w.situation == "crossing_give_way":
            out.append(("crossing_astern", crossing_astern(
                run.res, name, w.start, w.stop, f"t={w.t_start:.2f}-{w.t_end:.2f}s")))
        elif w.situation == "overtaking":
            out.append(("overtaking_passing_distance", _overtaking(run, name, w)))
        return out
    out += _stand_on(run, w, busy)
    if w.emergency is not None:
        out.append(("rule_8b_apparent", _apparent(run, w.emergency, w, "emergency")))
        out.append(("no_port_turn_towards", _port_turn_check(run, rel, w)))
    return out


def _duty_rows(n: int, wins: tuple[Window, ...]) -> np.ndarray:
    """Rows in which the ASV must act for a ship: its give-way windows and emergencies."""
    m = np.zeros(n, dtype=bool)
    for w in wins:
        if w.give_way:
            m[w.start:w.stop] = True
        elif w.emergency is not None:
            m[w.emergency:w.stop] = True
    return m


def hull_clearances(res: RunResult, substeps: int
                    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Hull-to-hull distance to every ship at the rows and ``substeps`` - 1 interpolated
    poses between them; with the row and the time of each pose."""
    ego, rows, times = interp_poses(res.x[:, :3], res.t, substeps)
    ego_boxes = boxes(ego, res.ego_length, res.ego_width)
    dist = {}
    for name, rec in res.ships.items():
        other, _, _ = interp_poses(rec[:, :3], res.t, substeps)
        dist[name] = hull_distances(ego_boxes, boxes(other, *res.ship_dims[name]))
    return dist, rows, times


def _prepare(res: RunResult, cfg: ComplianceSettings) -> _Run:
    dist, rows, times = hull_clearances(res, cfg.clearance_substeps)
    return _Run(res=res, cfg=cfg, course=course_over_ground(res.x),
                speed=np.hypot(res.x[:, 3], res.x[:, 4]), dist=dist, rows=rows, times=times)


def evaluate_encounters(res: RunResult, settings: ComplianceSettings | None = None
                        ) -> dict[str, EncounterVerdict]:
    """The whole-encounter verdict for every ship of a finished run."""
    cfg = settings or ComplianceSettings()
    if not len(res.t):
        return {name: EncounterVerdict("none", {k: na(0.0, _OPS[k]) for k in ENCOUNTER_CHECKS})
                for name in res.ships}
    run = _prepare(res, cfg)
    rels = {name: relative(res, name) for name in res.ships}
    wins = {name: windows(res, name, cfg, rels[name]) for name in res.ships}
    duty = {name: _duty_rows(len(res.t), w) for name, w in wins.items()}
    out: dict[str, EncounterVerdict] = {}
    for name in res.ships:
        busy = np.zeros(len(res.t), dtype=bool)
        for other, m in duty.items():
            if other != name:
                busy |= m
        d = run.dist[name]
        i = int(np.argmin(d))
        found: dict[str, list[Check]] = {"clearance": [Check(
            bool(d[i] > 0.0), float(d[i]), 0.0,
            f"smallest hull-to-hull distance {d[i]:.3f} m at t={run.times[i]:.2f}s", ">")]}
        for w in wins[name]:
            for key, c in _window_checks(run, name, rels[name], w, busy):
                found.setdefault(key, []).append(c)
        out[name] = EncounterVerdict(
            situation=wins[name][0].situation if wins[name] else "none",
            checks=_combine(found, res.ship_dims[name][1], cfg), windows=wins[name])
    return out


def _combine(found: dict[str, list[Check]], width: float, cfg: ComplianceSettings
             ) -> dict[str, Check]:
    higher = {"clearance", "head_on_starboard", "overtaking_passing_distance",
              "rule_8b_apparent"}
    thr = {"overtaking_passing_distance": width, "head_on_starboard": cfg.starboard_turn_deg,
           "no_port_turn_towards": cfg.port_tolerance_deg,
           "stand_on_course": cfg.stand_on_heading_deg,
           "stand_on_speed": cfg.stand_on_speed_mps, "rule_8b_apparent": 1.0}
    checks: dict[str, Check] = {}
    for key in ENCOUNTER_CHECKS:
        got = [c for c in found.get(key, []) if c.passed is not None]
        if got:
            checks[key] = worst(got, key in higher)
        elif key in found:
            checks[key] = found[key][0]
        else:
            checks[key] = na(thr.get(key, 0.0), _OPS[key])
    return checks
