"""Random encounters: scenario mappings with ships on collision or near-collision courses.

Everything is drawn from one seed (``numpy.random.default_rng(seed)``), so the same
seed and settings always give the same mapping. Geometry (NED): the ASV starts at
(0, 0) heading north at ``reference_speed`` on a straight path of ``path_length_m``.
For each ship a *meeting time* t_c is drawn; on its undisturbed transit the ASV is at
p_e = (V t_c, 0) then. The ship's course and speed come from its situation, and its
start is chosen so that, both moving straight, it passes p_e at t_c at a signed miss
distance m (|m| <= ``miss_max_m``, measured across the relative velocity): the
closest point of approach is exactly |m| at t_c.

Situations, named from the ASV's point of view (relative course psi_c = psi^i - psi,
sectors of (3.22) with psi_h = 0.25 rad):

- ``head_on``: psi_c within +-0.8 psi_h of 180 deg (T_hdn).
- ``crossing_starboard``: a ship from starboard, psi_c in (180 deg + psi_h, 292.5 deg)
  (T_str); the ASV gives way (Rule 15).
- ``crossing_port``: the mirror image from port; the ship gives way, the ASV stands on.
- ``overtaking``: the ASV overtakes a slower ship ahead (Rule 13, ASV gives way).
- ``overtaken``: a faster ship overtakes the ASV from astern (the ASV stands on).

Behaviours: a share ``non_compliant_share`` of the ships is ``non_compliant`` (keeps
course whatever happens). The others comply: a ship that must keep out of the way
is ``give_way`` (head-on, crossing from port) or, when it overtakes the ASV,
``waypoints`` that take it past the ASV at ``overtaken_pass_m`` abeam; a ship that
stands on (crossing from starboard, being overtaken) or that is not power-driven
(Rule 18, a share ``rule18_share`` of the ships) is ``constant_velocity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

SITUATIONS: tuple[str, ...] = ("head_on", "crossing_starboard", "crossing_port",
                               "overtaking", "overtaken")
RULE18_STATUSES: tuple[str, ...] = ("not_under_command", "restricted_maneuverability",
                                    "fishing", "sailing")
THRUSTERS: tuple[str, ...] = ("left", "right", "bow")
_PSI_H = 0.25          # rad, head-on sector half-width (table 3.2)


def _range(v: Any, name: str, lo: float = -math.inf, hi: float = math.inf
           ) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise ValueError(f"{name}: expected [low, high] (got {v!r})")
    a, b = (float(x) for x in v)
    if not (lo <= a <= b <= hi) or not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name}: need {lo:g} <= low <= high <= {hi:g} (got {v!r})")
    return a, b


@dataclass(frozen=True)
class RandomEncounterSettings:
    """What to draw and from where (metres, seconds, m/s; ranges are [low, high])."""

    ships: tuple[int, int] = (1, 6)                       # number of ships, inclusive
    situations: tuple[str, ...] = SITUATIONS              # drawn uniformly
    speed_mps: tuple[float, float] = (0.9, 1.2)           # head-on and crossing ships (ch. 3)
    overtaking_speed_mps: tuple[float, float] = (0.3, 0.6)  # the slow ship the ASV overtakes
    overtaken_speed_mps: tuple[float, float] = (1.1, 1.2)   # the fast ship overtaking the ASV
    miss_max_m: float = 1.0                               # |CPA| of the straight-line motion
    meet_time_s: tuple[float, float] = (25.0, 70.0)       # when the ASV reaches the meeting point
    min_start_distance_m: float = 23.0     # head-on / crossing ships start outside rho_enc
    min_start_distance_astern_m: float = 6.0   # overtaking / overtaken ships
    min_separation_m: float = 4.0          # between any two ships at the start
    non_compliant_share: float = 0.1
    rule18_share: float = 0.0              # share of ships not power-driven
    overtaken_pass_m: float = 4.0          # abeam distance a complying overtaking ship keeps
    path_length_m: float = 120.0
    reference_speed: float = 1.0
    dt: float = 0.25
    duration_factor: float = 1.6           # duration = factor * path length / speed
    fault_probability: float = 0.0         # chance of one thruster fault per scenario
    fault_thrusters: tuple[str, ...] = THRUSTERS
    fault_effectiveness: tuple[float, float] = (0.0, 0.5)
    fault_time_s: tuple[float, float] = (10.0, 60.0)
    planner: dict[str, Any] = field(default_factory=lambda: {"type": "mpcc", "backend": "rti"})
    diagnosis: dict[str, Any] = field(default_factory=lambda: {"type": "none"})
    environment: dict[str, Any] = field(default_factory=dict)
    name_prefix: str = "random"

    def __post_init__(self) -> None:
        lo, hi = self.ships
        if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi <= 50):
            raise ValueError(f"ships: need 1 <= min <= max <= 50 integers (got {self.ships!r})")
        bad = [s for s in self.situations if s not in SITUATIONS]
        if bad or not self.situations:
            raise ValueError(f"situations: unknown {bad} (one of {', '.join(SITUATIONS)})")
        bad = [t for t in self.fault_thrusters if t not in THRUSTERS]
        if bad or not self.fault_thrusters:
            raise ValueError(f"fault_thrusters: unknown {bad} (one of {', '.join(THRUSTERS)})")
        _range(self.speed_mps, "speed_mps", 0.0, 20.0)
        _range(self.overtaking_speed_mps, "overtaking_speed_mps", 0.0, 20.0)
        _range(self.overtaken_speed_mps, "overtaken_speed_mps", 0.0, 20.0)
        _range(self.meet_time_s, "meet_time_s", 1.0)
        _range(self.fault_effectiveness, "fault_effectiveness", 0.0, 1.0)
        _range(self.fault_time_s, "fault_time_s", 0.0)
        for name in ("non_compliant_share", "rule18_share", "fault_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be within [0, 1] (got {getattr(self, name)!r})")
        for name in ("miss_max_m", "min_start_distance_m", "min_start_distance_astern_m",
                     "min_separation_m", "overtaken_pass_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0 (got {getattr(self, name)!r})")
        for name in ("path_length_m", "reference_speed", "dt", "duration_factor"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0 (got {getattr(self, name)!r})")
        if self.overtaken_speed_mps[0] <= self.reference_speed / math.cos(0.15):
            raise ValueError("overtaken_speed_mps: an overtaking ship must be faster than "
                             f"the ASV ({self.reference_speed / math.cos(0.15):.3f} m/s)")
        if self.overtaking_speed_mps[1] >= self.reference_speed:
            raise ValueError("overtaking_speed_mps: the ship the ASV overtakes must be slower "
                             "than the ASV's reference speed")

    @classmethod
    def from_mapping(cls, raw: dict[str, Any] | None) -> RandomEncounterSettings:
        """Settings from a campaign spec's ``random`` section (unknown keys are errors)."""
        raw = dict(raw or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"unknown random-encounter option(s): {', '.join(unknown)} "
                             f"(known: {', '.join(sorted(known))})")
        out: dict[str, Any] = {}
        for k, v in raw.items():
            if isinstance(v, list):
                v = tuple(v)
            if isinstance(v, int) and not isinstance(v, bool) and k not in ("ships",):
                v = float(v)
            if k == "ships" and isinstance(v, int):
                v = (v, v)
            out[k] = v
        return cls(**out)


@dataclass(frozen=True)
class ShipPlan:
    """How one generated ship was drawn (kept with the run for scoring)."""

    name: str
    situation: str
    behaviour: str
    status: str
    complying: bool
    speed_mps: float
    course_deg: float
    meet_time_s: float
    miss_m: float


@dataclass(frozen=True)
class GeneratedEncounter:
    """A scenario mapping (schema version 1) and how its ships were drawn."""

    seed: int
    mapping: dict[str, Any]
    ships: tuple[ShipPlan, ...]


def _course_and_speed(sit: str, rng: np.random.Generator, st: RandomEncounterSettings
                      ) -> tuple[float, float]:
    """Absolute course (rad; the ASV heads north) and speed of a ship in situation ``sit``."""
    if sit == "head_on":
        course = math.pi + rng.uniform(-0.8, 0.8) * _PSI_H
    elif sit == "crossing_starboard":
        course = rng.uniform(math.pi + _PSI_H + 0.05, 13 * math.pi / 8 - 0.05)
    elif sit == "crossing_port":
        course = rng.uniform(3 * math.pi / 8 + 0.05, math.pi - _PSI_H - 0.05)
    else:   # overtaking / overtaken: nearly parallel
        course = rng.uniform(-0.15, 0.15)
    rng_v = {"overtaking": st.overtaking_speed_mps,
             "overtaken": st.overtaken_speed_mps}.get(sit, st.speed_mps)
    return course, float(rng.uniform(*rng_v))


def _draw_ship(name: str, rng: np.random.Generator, st: RandomEncounterSettings,
               starts: list[np.ndarray]) -> tuple[dict[str, Any], ShipPlan] | None:
    """One ship, or None when its start comes too close to the ASV or another ship."""
    V = st.reference_speed
    sit = st.situations[int(rng.integers(len(st.situations)))]
    course, speed = _course_and_speed(sit, rng, st)
    t_c = float(rng.uniform(*st.meet_time_s))
    miss = float(rng.uniform(-st.miss_max_m, st.miss_max_m))
    non_compliant = bool(rng.random() < st.non_compliant_share)
    status = "power_driven"
    if rng.random() < st.rule18_share:
        status = RULE18_STATUSES[int(rng.integers(len(RULE18_STATUSES)))]

    v_s = speed * np.array([math.cos(course), math.sin(course)])
    v_rel = v_s - np.array([V, 0.0])
    n = np.array([-v_rel[1], v_rel[0]]) / max(float(np.hypot(*v_rel)), 1e-9)
    p_meet = np.array([V * t_c, 0.0])
    p_ship_meet = p_meet + miss * n
    p0 = p_ship_meet - v_s * t_c
    astern = sit in ("overtaking", "overtaken")
    d_min = st.min_start_distance_astern_m if astern else st.min_start_distance_m
    if np.hypot(*p0) < d_min or any(np.hypot(*(p0 - q)) < st.min_separation_m for q in starts):
        return None
    if sit == "overtaken" and p0[0] >= 0.0:
        return None

    behaviour: dict[str, Any]
    if non_compliant:
        behaviour = {"type": "non_compliant"}
    elif status != "power_driven" or sit in ("crossing_starboard", "overtaking"):
        behaviour = {"type": "constant_velocity"}
    elif sit in ("head_on", "crossing_port"):
        behaviour = {"type": "give_way"}
    else:   # overtaken by a complying ship: it keeps out of the way (Rule 13)
        side = 1.0 if miss >= 0 else -1.0
        pass_pt = p_meet + np.array([0.0, side * st.overtaken_pass_m])
        ahead = pass_pt + 40.0 * v_s / speed
        behaviour = {"type": "waypoints", "acceptance_radius": 2.0,
                     "waypoints": [[round(float(c), 4) for c in pass_pt],
                                   [round(float(c), 4) for c in ahead]]}
    ship = {"name": name,
            "start": {"x": round(float(p0[0]), 4), "y": round(float(p0[1]), 4),
                      "psi_deg": round(math.degrees(course), 4)},
            "speed": round(speed, 4), "length": 1.25, "width": 0.29, "status": status,
            "behaviour": behaviour}
    plan = ShipPlan(name=name, situation=sit, behaviour=behaviour["type"], status=status,
                    complying=not non_compliant, speed_mps=round(speed, 4),
                    course_deg=round(math.degrees(course), 4), meet_time_s=round(t_c, 4),
                    miss_m=round(miss, 4))
    return ship, plan


def generate(seed: int, settings: RandomEncounterSettings | None = None,
             max_tries: int = 500) -> GeneratedEncounter:
    """The random encounter of ``seed``: a mapping that ``validate_mapping`` accepts."""
    if not (isinstance(seed, int) and 0 <= seed < 2**63):
        raise ValueError(f"seed must be a non-negative integer (got {seed!r})")
    st = settings or RandomEncounterSettings()
    rng = np.random.default_rng(seed)
    n_ships = int(rng.integers(st.ships[0], st.ships[1] + 1))
    ships: list[dict[str, Any]] = []
    plans: list[ShipPlan] = []
    starts: list[np.ndarray] = []
    for i in range(n_ships):
        for _ in range(max_tries):
            got = _draw_ship(f"OV{i + 1}", rng, st, starts)
            if got is not None:
                break
        else:
            raise ValueError(f"seed {seed}: could not place ship {i + 1} of {n_ships} in "
                             f"{max_tries} tries; loosen min_separation_m or the ranges")
        ships.append(got[0])
        plans.append(got[1])
        starts.append(np.array([got[0]["start"]["x"], got[0]["start"]["y"]]))

    faults = []
    if rng.random() < st.fault_probability:
        faults.append({
            "thruster": st.fault_thrusters[int(rng.integers(len(st.fault_thrusters)))],
            "effectiveness": round(float(rng.uniform(*st.fault_effectiveness)), 4),
            "time": round(float(rng.uniform(*st.fault_time_s)), 2)})
    V, L = st.reference_speed, st.path_length_m
    steps = math.ceil(st.duration_factor * L / V / st.dt)
    env = {"disturbance": {"distribution": "uniform", "enters": "state", "bound": [0.0] * 6},
           "noise": {"distribution": "uniform", "bound": [0.0] * 6}, **st.environment}
    desc = "; ".join(f"{p.name} {p.situation} {p.behaviour} {p.status}" for p in plans)
    mapping: dict[str, Any] = {
        "schema_version": 1,
        "name": f"{st.name_prefix}_{seed}",
        "description": f"random encounter, generator seed {seed}: {desc}",
        "duration": round(steps * st.dt, 6),
        "dt": st.dt,
        "seed": seed,
        "stop_at_goal": True,
        "ego": {"start": {"x": 0.0, "y": 0.0, "psi_deg": 0.0, "speed": V},
                "path": {"type": "waypoints", "points": [[0.0, 0.0], [L, 0.0]]},
                "reference_speed": V, "vessel": "cybership2", "goal_radius": 2.0},
        "obstacles": ships,
        "faults": faults,
        "environment": env,
        "planner": dict(st.planner),
        "diagnosis": dict(st.diagnosis),
    }
    return GeneratedEncounter(seed=seed, mapping=mapping, ships=tuple(plans))


def random_encounter(seed: int, **options: Any) -> dict[str, Any]:
    """The scenario mapping of ``generate(seed, RandomEncounterSettings(**options))``."""
    return generate(seed, RandomEncounterSettings.from_mapping(options)).mapping
