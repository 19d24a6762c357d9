"""The COLREGs-compliant MPCC planner of chapter 3 (Algorithm 1 around problem (3.2)).

Each control step: initialize s at the closest path point; assess roles with the
FSM (section 3.5); predict the ASV from the previous plan shifted by the control
period and the other ships at constant velocity; build one rotating half-space
per give-way/emergency ship and stage (section 3.6); set q_u to the minimum over
the ships' role weights; solve (3.2) warm-started; apply the first input. When a
solve fails, the shifted previous plan's first input is applied and the failure
counted (``status`` in the output); the planner never raises out of the loop.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from seaway.colregs.constraints import (
    Halfspaces,
    apparent_alteration,
    commitment_floor,
    generate,
    heading_floor,
)
from seaway.colregs.encounter import assess, ego_velocity, encounter, terms
from seaway.colregs.settings import ConstraintSettings
from seaway.geometry import turns, unwrap_near
from seaway.paths import Path
from seaway.planning import rti
from seaway.planning.backends import Backend, IpoptBackend, PlanResult, SolveStatus, WarmStart
from seaway.planning.problem import NA, NZ, MPCCProblem
from seaway.planning.settings import MPCCSettings
from seaway.types import ControlOutput, Observation, ObstacleState, Role
from seaway.vessel.model import HEALTHY, NU, VesselModel

log = logging.getLogger(__name__)


def make_backend(name: str, prob: MPCCProblem, settings: MPCCSettings | None = None) -> Backend:
    cfg = settings or MPCCSettings()
    if name == "ipopt":
        return IpoptBackend(prob, relax=True)
    if name == "rti":
        return rti.RTIBackend(prob, iterations=cfg.rti_iterations, step_tol=cfg.rti_step_tol)
    raise ValueError(f"unknown MPCC backend '{name}' (ipopt, rti)")


def _shift(Z: np.ndarray, U: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray]:
    """The plan moved forward by ``frac`` stages (linear in time; extrapolated at the end)."""
    n1 = len(Z)
    t = np.arange(n1) + frac
    ext = np.vstack([Z, 2 * Z[-1] - Z[-2]])           # one stage past the end
    idx = np.minimum(np.floor(t).astype(int), n1 - 1)
    a = (t - idx)[:, None]
    Zs = (1 - a) * ext[idx] + a * ext[idx + 1]
    ui = np.minimum(np.floor(np.arange(len(U)) + frac + 1e-9).astype(int), len(U) - 1)
    return Zs, U[ui].copy()


REINIT_AFTER = 2      # failed solves in a row after which the plan restarts from scratch
FLOOR_SCALE = 5.0      # m/rad: one degree of heading floor ~ 0.09 m of half-space
# m/s: the course the track floor starts from is psi + atan2(v, max(u, this)): over
# ground at speed, and with a bounded drift term when nearly stopped or going astern
COURSE_MIN_SURGE = 0.3
TURN_LAG_STAGES = 4     # the track floor asks for no turn in this many first stages (yaw inertia)


@dataclass
class StepData:
    """What :meth:`MPCCPlanner._prepare` hands to the solve: the initial stage, the
    shifted previous plan, the constraint data and the cost parameters of one step."""

    z0: np.ndarray
    Zs: np.ndarray
    Us: np.ndarray
    hs: Halfspaces
    cols: list[int]
    L: np.ndarray                 # (N, n, 3) pose-constraint coefficients, stages 1..N
    lv: np.ndarray                # (N, n)
    floor: np.ndarray | None
    q_u: float
    ref: np.ndarray               # (4, N + 1) path reference
    shift: int                    # whole stages per control period (0 if not whole)
    apparent: dict[str, bool] = field(default_factory=dict)     # Rule 8.b per ship


def _column_name(ships: tuple, hs: Halfspaces, c: int) -> str:
    name = ships[hs.ship[c]].name
    return name if c < len(ships) else f"{name} (Rule 8.b)"


def _bearing_rows(p0: np.ndarray, angle: np.ndarray, sign: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Rows a_k^T p_k <= b_k bounding the bearing of p_k from p0 by angle_k: from below
    (sign +1, a = (sin, -cos)) or from above (sign -1, a = (-sin, cos)); b_k = a_k^T p0."""
    a = np.column_stack([sign * np.sin(angle), -sign * np.cos(angle)])
    return a, a[:, 0] * p0[0] + a[:, 1] * p0[1]


@dataclass
class _Watch:
    """A ship at risk of collision while the FSM holds no role towards it
    (``MPCCPlanner._watch_floor``)."""

    entry: float       # the course at the first risk, rad
    since: float       # the time of the first risk, s
    peak: float        # the most starboard course since, rad
    gives_way: bool    # the ASV alters for it (Rule 8 (a), early action)


class MPCCPlanner:
    """Controller protocol implementation of the chapter-3 planner."""

    #: the floor row binds the track (``course_floor``); the path's pull is bounded
    #: (``return_error_m``). Subclasses whose constraint rows mean more than a linear
    #: bound (the RAMPC's tube tightening) keep the rows as printed
    track_floor = True
    bounded_return = True

    def __init__(self, model: VesselModel, path: Path, reference_speed: float, dt_s: float,
                 settings: MPCCSettings | None = None) -> None:
        self.model, self.path, self.u_ref, self.dt = model, path, reference_speed, dt_s
        self.cfg = settings or MPCCSettings()
        self.prob = MPCCProblem(model, self.cfg.size, self.cfg.weights)
        self.backend = make_backend(self.cfg.backend, self.prob, self.cfg)
        self._init_state()

    def _init_state(self) -> None:
        """The memory carried from step to step (roles, entries, plan, duals, s)."""
        self.rho = self.model.params.radius_m
        self.roles: dict[str, Role] = {}
        self._role_start: dict[str, np.ndarray] = {}
        # GW/EM ships, and ships whose role has ended while they are not yet past and clear:
        self._entry: dict[str, tuple[float, float]] = {}   # (heading, time) at entry
        self._peak: dict[str, float] = {}    # the most starboard heading since entry
        self._acted: dict[str, Role] = {}    # the role taken at entry
        self._watch: dict[str, _Watch] = {}  # ships at risk, no role held yet
        self._hold: float | None = None      # the course held standing on (Rule 17)
        self._ceiling: np.ndarray | None = None   # its upper bound, stages 1..N
        self._rule_stages: np.ndarray | None = None   # set by each ``_floor``
        self._cleared: set[str] = set()      # GW/EM ships found past and clear since entry
        self._clear_since: dict[str, float] = {}   # since when each has been past and clear
        self._plan: tuple[np.ndarray, np.ndarray] | None = None
        self._duals: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        self._s: float | None = None
        self.failures = 0
        self._failed_in_a_row = 0
        self.theta = HEALTHY.copy()

    # -- pieces ----------------------------------------------------------------
    def _initial_guess(self, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        N, dk = self.prob.N, self.prob.size.dk_s
        speed = max(z0[3], 0.3)
        thrust = self.model.steady_surge_thrust(self.u_ref) / 2
        U = np.tile([thrust, thrust, 0.0, 0.0, 0.0], (N, 1))
        Z = np.empty((N + 1, NZ))
        Z[0] = z0
        for k in range(N):
            Z[k + 1] = Z[k]
            Z[k + 1, 0] += math.cos(z0[2]) * speed * dk
            Z[k + 1, 1] += math.sin(z0[2]) * speed * dk
            Z[k + 1, 6] += speed * dk
            Z[k + 1, 4:6] = 0.0
        return Z, U

    def _apparent(self, p: np.ndarray) -> dict[str, bool]:
        """Rule 8.b: within the first metres travelled since a role was taken."""
        out = {}
        for name, role in self.roles.items():
            if role is Role.STAND_ON:
                self._role_start.pop(name, None)
                continue
            start = self._role_start.setdefault(name, p.copy())
            out[name] = float(np.hypot(*(p - start))) < self.cfg.constraints.apparent_distance_m
        return out

    def _entries(self, t: float, y: np.ndarray, prev: dict[str, Role]
                 ) -> dict[str, tuple[float, float]]:
        """Angle (``_committed``) and time at entry of every GW or EM role held now; the
        most starboard angle since (``_peak``, unwrapped near the entry)."""
        psi = self._committed(y)
        keep = self.cfg.constraints.heading_floors and self.cfg.constraints.commit_until_clear
        for name, role in self.roles.items():
            if role is Role.STAND_ON:
                if keep and name in self._entry and name not in self._cleared:
                    continue        # role over, ship not yet past and clear: the
                    #                 commitment of Rule 8 (d) stays (``_floor``)
                self._entry.pop(name, None)
                self._peak.pop(name, None)
                self._acted.pop(name, None)
                self._cleared.discard(name)
            elif prev.get(name, Role.STAND_ON) is not role and not (
                    prev.get(name) is Role.STAND_ON and name in self._entry):
                # a new role (a kept commitment taken up again keeps its entry and peak)
                self._entry[name] = (psi, t)
                self._peak[name] = psi
                if (w := self._watch.pop(name, None)) is not None and w.gives_way:
                    # the alteration began at the first risk: the role continues it
                    wrap = turns(w.entry, psi)
                    self._entry[name] = (w.entry + wrap, w.since)
                    self._peak[name] = max(psi, w.peak + wrap)
                self._cleared.discard(name)
                self._acted[name] = role
            else:
                peak = self._peak.get(name, psi)
                now = unwrap_near(psi, peak)
                self._peak[name] = max(peak, now)
        return self._entry

    def _floor(self, t: float, y: np.ndarray, obs: Observation, Zs: np.ndarray
               ) -> np.ndarray | None:
        """The floor of Rules 8.b, 13-15 (GW) and 17 (c) (EM) over stages 1..N, in
        heading terms (None if inactive); ``_floor_row`` applies it to the track."""
        cfg = self.cfg.constraints
        self._ceiling = None
        if not cfg.heading_floors:
            return None
        floor = np.full(self.prob.N + 1, -np.inf)
        dk = self.prob.size.dk_s
        psi = float(y[2])
        if cfg.port_corridor_deg is not None:
            floor = self._corridor(Zs, psi, cfg)
        corridor = floor[1:].copy()
        ceiling = np.full(self.prob.N + 1, np.inf)
        acting = False                 # giving way to a ship, or in an emergency
        for sh in obs.obstacles:
            role = self.roles.get(sh.name, Role.STAND_ON)
            if sh.name not in self._entry:
                if cfg.commit_from_risk and (w := self._watch_floor(t, y, sh, Zs)) is not None:
                    floor = np.maximum(floor, w)
                    acting |= self._watch[sh.name].gives_way
                continue
            e = encounter(y, sh)
            clear_m = self.rho + sh.radius + self.cfg.roles.rho_s_m
            trend = self._range_trend(y, sh)
            if trend > 0 and e.d >= clear_m:
                # past and clear for clear_hold_s: no floor until a new risk
                since = self._clear_since.setdefault(sh.name, t)
                if t - since >= cfg.clear_hold_s - 1e-9:
                    self._cleared.add(sh.name)
            else:
                self._clear_since.pop(sh.name, None)
                if (sh.name in self._cleared and trend < 0 and e.d_cpa < clear_m
                        and e.t_cpa <= cfg.commit_risk_horizon_s):
                    # a risk of collision again (the ASV turning back towards the ship,
                    # say): a new commitment from the present heading
                    self._cleared.discard(sh.name)
                    self._peak[sh.name] = unwrap_near(self._committed(y),
                                                      self._entry[sh.name][0])
            if sh.name in self._cleared:
                continue
            acting = True
            wrap = turns(self._entry[sh.name][0], psi)
            if cfg.commit_until_clear:
                held = t - self._clear_since.get(sh.name, t)
                peak = self._peak[sh.name] + wrap
                ret = np.minimum(self._tangents(Zs, peak), peak) - math.radians(
                    cfg.commit_return_margin_deg)
                floor = np.maximum(floor, commitment_floor(
                    Zs[:, :2], ret, sh, dk, peak, psi, clear_m, cfg,
                    hold_s=max(cfg.clear_hold_s - held, 0.0)))
            if trend > 0:
                continue                    # the apparent alteration: until the ship opens
            psi_e, t_e = self._entry[sh.name]
            acted = role if role is not Role.STAND_ON else self._acted.get(sh.name, role)
            if acted is Role.EMERGENCY and cfg.emergency_alteration:
                floor, ceiling = self._emergency_alteration(
                    floor, ceiling, psi_e + wrap, t - t_e, psi, e.bearing < 0.0)
            floor = np.maximum(floor, heading_floor(Zs[:, :2], Zs[:, 2], sh, dk, psi_e + wrap,
                                                    t - t_e, psi, cfg, acted))
        floor = self._stand_on_hold(y, floor, standing=bool(self._watch) and not acting)
        if (np.isfinite(ceiling[1:]).any() and not (floor[1:] > corridor).any()
                and cfg.course_floor and self.track_floor):
            # a port alteration only where no ship's floor binds: never towards a ship
            # the ASV gives way to or watches; a track row, so only with track floors
            self._ceiling = (ceiling[1:] if self._ceiling is None
                             else np.minimum(self._ceiling, ceiling[1:]))
        self._rule_stages = floor[1:] > corridor     # stages where a ship's floor binds
        return floor[1:] if np.isfinite(floor[1:]).any() else None

    def _emergency_alteration(self, floor: np.ndarray, ceiling: np.ndarray, psi_e: float,
                              since_s: float, psi: float, to_port: bool
                              ) -> tuple[np.ndarray, np.ndarray]:
        """Rules 8 (b) and 17 (b) in an emergency: an apparent alteration away from the
        ship, ``apparent_heading_deg`` from the course at EM entry psi_e, reached
        ``apparent_ramp_s`` after it and never faster than ``floor_rate_deg_s`` from
        the present heading: to starboard (a floor) for a ship on the port side, Rule
        17 (c); to port (a ceiling) for one to starboard. Held while the ship closes."""
        alt = apparent_alteration(len(floor), self.prob.size.dk_s, psi_e, since_s, psi,
                                  self.cfg.constraints, 1.0 if to_port else -1.0)
        if to_port:
            return np.maximum(floor, alt), ceiling
        return floor, np.minimum(ceiling, alt)

    def _stand_on_hold(self, y: np.ndarray, floor: np.ndarray, standing: bool) -> np.ndarray:
        """Rule 17 (a)(i): while the ASV stands on for a watched ship and neither gives
        way to another nor is in an emergency, it keeps the course it had when that
        began, within ``stand_on_hold_deg``: a floor, and a ceiling (``_ceiling``, its
        own track row). Only with track floors; the floor with the others'."""
        cfg = self.cfg.constraints
        if not (standing and cfg.stand_on_hold_deg is not None and cfg.course_floor
                and self.track_floor):
            self._hold = None
            return floor
        chi, psi = self._committed(y), float(y[2])
        if self._hold is None:
            self._hold = chi
        hold = unwrap_near(self._hold, chi)
        tol, k = math.radians(cfg.stand_on_hold_deg), np.arange(len(floor))
        rate = math.radians(cfg.floor_rate_deg_s) * self.prob.size.dk_s
        self._ceiling = np.full(len(floor) - 1, hold + tol)
        return np.maximum(floor, np.minimum(hold - tol, psi + rate * k))

    def _watch_floor(self, t: float, y: np.ndarray, sh: ObstacleState, Zs: np.ndarray
                     ) -> np.ndarray | None:
        """Rules 8, 14-17 while no role is held, from the first risk of collision by the
        straight-line CPA (d_CPA below rho + rho^i + rho_s within
        ``commit_risk_horizon_s``) until the ship is past and clear; None for a ship not
        watched. The ASV does not turn towards the ship: ``commitment_floor`` from the
        most starboard course since the risk began, held ``clear_hold_s`` beyond the
        stage predicted past and clear so that the ship is past and clear before the ASV
        turns. With ``early_alteration``, a ship the geometry at that first risk makes the
        ASV give way to (head-on, crossing from starboard, overtaking, not power-driven)
        also gets the alteration floor of ``heading_floor`` from the course at that risk:
        Rule 8 (a), early action, with no half-space until the role FSM acts at rho_enc."""
        cfg = self.cfg.constraints
        psi, chi, name = float(y[2]), self._committed(y), sh.name
        e = encounter(y, sh)
        clear_m = self.rho + sh.radius + self.cfg.roles.rho_s_m
        trend = self._range_trend(y, sh)
        if name not in self._watch:
            if not (trend < 0 and e.d_cpa < clear_m and e.t_cpa <= cfg.commit_risk_horizon_s):
                return None
            tm = terms(e, self.rho, sh.radius, self.cfg.roles)
            gives_way = (tm.hdn or tm.str or (tm.brn and (tm.ovr or tm.stb))
                         or sh.status.forces_give_way)
            self._watch[name] = _Watch(chi, t, chi, gives_way and cfg.early_alteration)
        if trend > 0 and e.d >= clear_m:
            del self._watch[name]           # past and clear
            return None
        w = self._watch[name]
        w.peak = max(w.peak, unwrap_near(chi, w.peak))
        wrap = turns(w.peak, psi)
        peak, dk = w.peak + wrap, self.prob.size.dk_s
        ret = np.minimum(self._tangents(Zs, peak), peak) - math.radians(
            cfg.commit_return_margin_deg)
        floor = commitment_floor(Zs[:, :2], ret, sh, dk, peak, psi, clear_m, cfg,
                                 hold_s=cfg.clear_hold_s)
        if w.gives_way and trend <= 0:
            floor = np.maximum(floor, heading_floor(
                Zs[:, :2], Zs[:, 2], sh, dk, w.entry + wrap, t - w.since, psi, cfg))
        return floor

    def _committed(self, y: np.ndarray) -> float:
        """The angle alterations and commitments are measured in: the course over ground
        where the floors bind the track, else the heading."""
        if self.cfg.constraints.course_floor and self.track_floor:
            return self._course(y)
        return float(y[2])

    def _course(self, y: np.ndarray) -> float:
        """The course over ground psi + atan2(v, max(u, COURSE_MIN_SURGE)), rad."""
        return float(y[2] + math.atan2(y[4], max(float(y[3]), COURSE_MIN_SURGE)))

    def _range_trend(self, y: np.ndarray, ship: ObstacleState) -> int:
        """+1 opening, -1 closing, 0 neither: the range rate against a band of
        ``steady_range_rate`` of the reference speed, so that a ship on a nearly parallel
        course at the same speed (t_CPA ill-conditioned, flipping sign) counts as neither."""
        dp = np.asarray(y[:2], dtype=float) - ship.position
        rate = float(dp @ (ego_velocity(y) - ship.velocity)) / max(float(np.hypot(*dp)), 1e-9)
        band = self.cfg.constraints.steady_range_rate * self.u_ref
        return 1 if rate > band else -1 if rate < -band else 0

    def _tangents(self, Zs: np.ndarray, near: float | np.ndarray) -> np.ndarray:
        """The path tangent at each predicted arc length, unwrapped near ``near``."""
        tan = self.path.tangent_angles(np.clip(Zs[:, 6], 0.0, self.path.length))
        return unwrap_near(tan, near)

    def _corridor(self, Zs: np.ndarray, psi_now: float, cfg: ConstraintSettings
                  ) -> np.ndarray:
        """The port limit of the heading: the path tangent at each predicted arc length
        minus ``port_corridor_deg`` (unwrapped near the predicted heading), capped like
        the rule floors so that it never asks for more than ``floor_rate_deg_s``."""
        tan = self._tangents(Zs, Zs[:, 2])
        k = np.arange(len(Zs))
        cap = psi_now + math.radians(cfg.floor_rate_deg_s) * k * self.prob.size.dk_s
        return np.minimum(tan - math.radians(cfg.port_corridor_deg), cap)

    def _azimuth_cost(self, request: dict[str, float]) -> np.ndarray:
        """(4.22): q_alpha alpha^2 normally; q_alpha0 (alpha - alpha0)^2 for an azimuth
        a diagnoser asks to hold at alpha0 ({"alpha_l": ..} or {"alpha_r": ..})."""
        az = self.prob.healthy_azimuth_cost()
        if not (request and self.cfg.honour_reconfigure):
            return az
        for key, j in (("alpha_l", 0), ("alpha_r", 3)):
            if key in request:
                az[j:j + 3] = (0.0, self.cfg.weights.q_azimuth_target, float(request[key]))
        return az

    def _path_reference(self, s_hat: np.ndarray, p_hat: np.ndarray | None = None
                        ) -> np.ndarray:
        """The linearized path of (3.10)-(3.11) per stage: (x^P, y^P, psi^P, s_hat).

        With ``return_error_m`` E (heading floors on), a reference point farther than E
        across the path from ``p_hat`` (per stage; the planner passes the present position
        for every stage, so that the reference moves smoothly from step to step) is moved
        towards it until the contouring error is E: the path pulls an ASV that has left
        it with a bounded force, so it rejoins along a steady intercept instead of at full
        thrust."""
        sc = np.clip(s_hat, 0.0, self.path.length)
        pts = self.path.points(sc)
        tan = self.path.tangent_angles(sc)
        E, cfg = self.cfg.constraints.return_error_m, self.cfg.constraints
        if E is not None and cfg.heading_floors and p_hat is not None and self.bounded_return:
            n = np.column_stack([np.sin(tan), -np.cos(tan)])       # e_c grows along n
            e = np.sum(n * (p_hat - pts), axis=1)
            pts = pts + (e - np.clip(e, -E, E))[:, None] * n
        return np.vstack([pts[:, 0], pts[:, 1], tan, sc])

    def _rotation_margin(self, plan: str = "primary") -> np.ndarray | None:
        """Per-stage tightening of one plan's rule half-spaces (m), for their rotation
        (constraints.ship_halfspaces); chapter 3 tightens nothing."""
        return None

    # -- the control step ------------------------------------------------------------
    def _prepare(self, obs: Observation) -> StepData:
        """Everything of a step before the solve (Algorithm 1): s, roles, the shifted
        plan, the half-spaces and heading floor, q_u and the path reference."""
        y = np.asarray(obs.y, dtype=float)
        dk = self.prob.size.dk_s
        self._s = self.path.closest(y[:2], self._s)
        z0 = np.concatenate([y, [self._s]])
        if self.cfg.adapt_to_estimate and obs.health.estimate is not None:
            self.theta = np.asarray(obs.health.estimate, dtype=float)

        # roles (FSM memory passed through) and Rule 8.b flags
        prev_roles = self.roles
        self.roles = assess(y, obs.obstacles, self.rho, self.roles, self.cfg.roles)
        apparent = self._apparent(y[:2])
        self._entries(obs.t, y, prev_roles)

        # ASV prediction: previous plan shifted by one control period
        # a fresh guess at the first step and after REINIT_AFTER failed solves in a row:
        # the shifted plan of a failed solve is shifted again at every failure, its end
        # extrapolated each time, and a cold solve from it can keep failing (random
        # campaign, seed 611: 356 failed steps in a row, the ASV circling astern)
        first = self._plan is None or self._failed_in_a_row >= REINIT_AFTER
        if first and self._plan is not None:
            self._duals = (None, None)
        Zs, Us = self._initial_guess(z0) if first else _shift(*self._plan, self.dt / dk)
        Zs[:, 2] += turns(Zs[0, 2], y[2])
        Zs[:, 6] += self._s - Zs[0, 6]
        Zs[0] = z0

        floor = self._floor(obs.t, y, obs, Zs)
        hs, cols, L, lv = self._pose_rows(Zs, obs, apparent, self._rotation_margin(), floor)
        w = self.cfg.weights
        q_em = w.q_u_em_floors if self.cfg.constraints.heading_floors else w.q_u_em
        q_of = {Role.STAND_ON: w.q_u_so, Role.GIVE_WAY: w.q_u_gw, Role.EMERGENCY: q_em}
        q_u = min((q_of[r] for r in self.roles.values()), default=w.q_u_so)
        shift = int(round(self.dt / dk)) if abs(self.dt / dk - round(self.dt / dk)) < 1e-9 else 0
        here = np.broadcast_to(z0[:2], Zs[:, :2].shape)     # the pull from the present offset
        return StepData(z0=z0, Zs=Zs, Us=Us, hs=hs, cols=cols, L=L, lv=lv, floor=floor,
                        q_u=q_u, shift=shift, ref=self._path_reference(Zs[:, 6], here),
                        apparent=apparent)

    def _pose_rows(self, Zs: np.ndarray, obs: Observation, apparent: dict[str, bool],
                   margin: np.ndarray | None, floor: np.ndarray | None,
                   cols: list[int] | None = None
                   ) -> tuple[Halfspaces, list[int], np.ndarray, np.ndarray]:
        """The pose constraints of stages 1..N for the predicted poses ``Zs`` (Algorithm 1:
        a half-space per GW / EM ship and stage, (3.24)-(3.32)), packed into at most m
        slots (nearest ships first, or the given ``cols``), plus the heading floor in one
        more slot. Returns the half-spaces, the columns kept and L (N, n, 3), l (N, n)."""
        m, y = self.prob.m, np.asarray(obs.y, dtype=float)
        hs = generate(Zs[:, :2], obs.obstacles, self.roles, self.rho, self.prob.size.dk_s,
                      self.cfg.constraints, apparent, margin)
        if cols is None:
            cols = [c for c in range(hs.L.shape[1]) if hs.active[1:, c].any()]
            if len(cols) > m:
                dist = [float(np.hypot(*(obs.obstacles[hs.ship[c]].position - y[:2])))
                        for c in cols]
                cols = [cols[i] for i in np.argsort(dist, kind="stable")[:m]]
                log.warning("more constrained ships than max_ships=%d: keeping the nearest", m)
        L = np.zeros((self.prob.N, len(cols), NA))
        L[:, :, :2] = hs.L[1:, cols]
        lv = hs.l[1:, cols]
        if floor is not None and len(cols) < m:
            chi = self._course(y)
            rows = [self._floor_row(Zs, floor, chi)]
            if len(cols) + 1 < m and (guard := self._heading_guard(floor)) is not None:
                rows.append(guard)
            if len(cols) + len(rows) < m and self._ceiling is not None:
                rows.append(self._ceiling_row(Zs, self._ceiling, chi))
            L = np.concatenate([L, np.stack([A for A, _ in rows], axis=1)], axis=1)
            lv = np.concatenate([lv, np.stack([b for _, b in rows], axis=1)], axis=1)
        return hs, cols, L, lv

    def _ceiling_row(self, Zs: np.ndarray, ceiling: np.ndarray, track_now: float
                     ) -> tuple[np.ndarray, np.ndarray]:
        """A course ceiling as track rows: the bearing of p_k from p_0 at most c_k,
        n_k^T (p_k - p_0) <= 0 with n_k = (-sin c_k, cos c_k); c_k no lower than the
        chord of a turn at ``floor_rate_deg_s`` from the present course begun after
        TURN_LAG_STAGES (as ``_floor_row``)."""
        c = np.maximum(ceiling, track_now - self._chord(len(ceiling)))
        A = np.zeros((len(ceiling), NA))
        A[:, :2], b = _bearing_rows(Zs[0, :2], c, -1.0)
        return A, b

    def _heading_guard(self, floor: np.ndarray, rule_stages: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray] | None:
        """With track floors, a second row at the stages where a ship's floor binds:
        psi_k >= floor_k - ``guard_slack_deg``. The track row bounds the mean course from
        the present position, which a plan meets by swinging out and back; the guard
        keeps the heading from coming back, so the plan turns once and holds. None
        without track floors or binding stages."""
        cfg = self.cfg.constraints
        if not (cfg.course_floor and self.track_floor) or cfg.guard_slack_deg is None:
            return None
        rule = self._rule_stages if rule_stages is None else rule_stages
        if rule is None or not rule.any():
            return None
        A = np.zeros((len(floor), NA))
        A[rule, 2] = -FLOOR_SCALE
        b = np.ones(len(floor))
        b[rule] = -FLOOR_SCALE * (floor[rule] - math.radians(cfg.guard_slack_deg))
        return A, b

    def _floor_row(self, Zs: np.ndarray, floor: np.ndarray, track_now: float,
                   rule_stages: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The floor as one constraint row per stage, a (N, NA) and b (N,).

        ``course_floor``, at the stages where a ship's floor binds (``rule_stages``, by
        default those of the last ``_floor``; the port corridor stays on the heading): on
        the track, the bearing of the planned position p_k from the present one p_0 at
        least floor_k, n_k^T (p_k - p_0) >= 0 with n_k the starboard
        normal (-sin f_k, cos f_k): the mean course over ground to stage k, which sway
        cannot dodge the way it dodges a heading bound, and linear in the position. The
        floor is capped at chi_0 + rate (k - TURN_LAG_STAGES) dk / 2, the chord of a turn
        at ``floor_rate_deg_s`` begun after the yaw lag.
        Otherwise on the heading, -c psi_k <= -c floor_k with c = FLOOR_SCALE m/rad: the same
        hard constraint, but in the relaxed QP's exact L1 penalty one degree below the floor
        weighs like c pi / 180 m of a half-space (a steeper scale makes HPIPM fail on
        relaxed QPs in crowds: docs/planner.md)."""
        ok = np.isfinite(floor)
        A = np.zeros((len(floor), NA))
        A[ok, 2] = -FLOOR_SCALE
        b = np.where(ok, -FLOOR_SCALE * np.where(ok, floor, 0.0), 1.0)
        if not (self.cfg.constraints.course_floor and self.track_floor):
            return A, b
        if rule_stages is None:
            rule_stages = (self._rule_stages if self._rule_stages is not None
                           else np.zeros_like(ok))
        rule = ok & rule_stages
        f = np.minimum(np.where(ok, floor, 0.0), track_now + self._chord(len(floor)))
        A[rule, :2], b[rule] = _bearing_rows(Zs[0, :2], f[rule], 1.0)
        A[rule, 2] = 0.0
        return A, b

    def _chord(self, n: int) -> np.ndarray:
        """The course change to stages 1..n of a turn at ``floor_rate_deg_s`` begun after
        TURN_LAG_STAGES (yaw inertia), seen from the present position: half the turn."""
        rate = math.radians(self.cfg.constraints.floor_rate_deg_s) * self.prob.size.dk_s
        return 0.5 * rate * np.maximum(np.arange(1, n + 1) - TURN_LAG_STAGES, 0)

    def _extras(self, obs: Observation, sd: StepData, Z: np.ndarray) -> dict:
        return {"plan_xy": Z[:, :2].copy(), "plan_psi": Z[:, 2].copy(),
                "heading_floor": sd.floor,
                "halfspaces": {_column_name(obs.obstacles, sd.hs, c): np.column_stack(
                    [sd.hs.L[1:, c], sd.hs.l[1:, c]]) for c in sd.cols}}

    def step(self, obs: Observation) -> ControlOutput:
        sd = self._prepare(obs)
        z0, Zs, Us, L, q_u = sd.z0, sd.Zs, sd.Us, sd.L, sd.q_u
        az = self._azimuth_cost(obs.health.reconfigure)
        p = self.prob.parameters(self.theta, self.u_ref, q_u, sd.ref, L, sd.lv, az)
        lbw, ubw = self.prob.bounds(z0)
        warm = WarmStart(self.prob.pack(Zs, Us), *self.prob.shift_duals(*self._duals, sd.shift))
        res: PlanResult = self.backend.solve(p, lbw, ubw, warm)
        if res.status is not SolveStatus.OK:
            self.failures += 1             # counted: failed, or relaxed (constraints violated)
        self._failed_in_a_row = 0 if res.usable else self._failed_in_a_row + 1
        if res.usable:
            Z, U = self.prob.unpack(res.w)
            self._plan = (Z, U)
            self._duals = (res.lam_g, res.lam_x)
            u_cmd = U[0].copy()
        else:
            self._plan = (Zs, Us)          # duals kept: they belong to this shifted plan
            u_cmd = Us[0].copy()
            Z = Zs
        u_cmd = np.clip(u_cmd, self.model.input_lower, self.model.input_upper)[:NU]
        log_row = {"solve_ms": res.solve_ms, "iterations": float(res.iterations),
                   "reconfigured": float(az[1] > 0.0 or az[4] > 0.0),
                   "q_u": q_u, "n_constrained": float(L.shape[1]),
                   "n_ships_constrained": float(len({int(sd.hs.ship[c]) for c in sd.cols})),
                   "cost": res.cost,
                   "violation": res.max_violation, "s": self._s,
                   "failures": float(self.failures),
                   "slack": float(getattr(self.backend, "max_slack", 0.0))}
        status = str(res.status)
        extras = self._extras(obs, sd, Z)
        return ControlOutput(u=u_cmd, roles=dict(self.roles), log=log_row, status=status,
                             extras=extras)


__all__ = ["MPCCPlanner", "MPCCSettings", "SolveStatus"]
