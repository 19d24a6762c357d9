"""Constraint generation (section 3.6, Algorithm 1 lines 9-35): one rotating half-space
per ship and prediction stage.

Geometry, in NED (x north, y east). For ship i at stage k, the inflated hull
rectangle (3.27) -- the ship's own heading rotates the offsets (the printed
R~(x(t)) is a slip) -- has corners c_j, and the ASV's circular footprint of
radius rho turns it into the rounded rectangle (rectangle + B(rho)). With the ASV's
predicted position p_hat (the shifted previous plan), the supporting half-space
of corner circle j is

    n^T p <= n^T c_j - rho,      n = (c_j - p_hat) / ||c_j - p_hat||,

which p_hat satisfies whenever ||c_j - p_hat|| >= rho. (The printed (3.24)-(3.25)
take d = -n and write the inequality the other way round, which as printed
would keep the ASV *inside* the corner circle: the geometry, figure 3.8, is the
one above.) Rotating n by -alpha theta, theta = arccos(rho / ||c_j - p_hat||)
(3.28)-(3.29), i.e. counter-clockwise on a north-up chart, keeps p_hat feasible
and tilts the boundary so that the ASV is pushed to starboard and astern of the
ship; alpha -> 1 for give-way, alpha -> 0 for emergency. The offset is always the
support of the rounded rectangle along the rotated normal, so the half-space
never cuts it, and the active corner (3.32) is the one attaining that support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seaway.colregs.settings import ConstraintSettings
from seaway.types import ObstacleState, Role


def inflated_corners(ship: ObstacleState, position: np.ndarray, cfg: ConstraintSettings
                     ) -> np.ndarray:
    """Corners (4x2) of the inflated rectangle (3.27) of ``ship`` placed at ``position``
    ((K, 4, 2) for positions (K, 2)).

    Order: bow-port, bow-starboard, stern-starboard, stern-port.
    """
    fwd = ship.length / 2 + cfg.bow_margin_lengths * ship.length
    aft = ship.length / 2 + cfg.stern_margin_lengths * ship.length
    port = ship.width / 2 + cfg.port_margin_widths * ship.width
    stbd = ship.width / 2 + cfg.starboard_margin_widths * ship.width
    body = np.array([[fwd, -port], [fwd, stbd], [-aft, stbd], [-aft, -port]])
    c, s = math.cos(ship.psi), math.sin(ship.psi)
    R = np.array([[c, -s], [s, c]])
    pos = np.asarray(position, dtype=float)
    return (pos[..., None, :] if pos.ndim > 1 else pos) + body @ R.T


def max_rotation(dist: float, rho: float) -> float:
    """theta of (3.28): the largest rotation that keeps the prediction feasible."""
    return math.acos(rho / dist) if dist > rho else 0.0


def rotate(v: np.ndarray, angle: float) -> np.ndarray:
    """R~(angle) v in NED coordinates (positive angle: clockwise on a north-up chart)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def closest_on_rectangle(p: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The point of the (filled) rectangle with these corners closest to p.

    Batched: p (..., 2), corners (..., 4, 2).
    """
    o = corners[..., 3, :]                                   # stern-port
    ax, ay = corners[..., 0, :] - o, corners[..., 2, :] - o   # along the length, across
    q = p - o
    tx = np.clip(np.sum(q * ax, -1) / np.sum(ax * ax, -1), 0.0, 1.0)[..., None]
    ty = np.clip(np.sum(q * ay, -1) / np.sum(ay * ay, -1), 0.0, 1.0)[..., None]
    return o + tx * ax + ty * ay


def ship_halfspaces(p_hat: np.ndarray, corners: np.ndarray, centres: np.ndarray, rho: float,
                    alpha: float | np.ndarray, margin: np.ndarray | float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, l, j) of (3.31)-(3.32) for K stages at once: L^T p <= l and the active corner j.

    p_hat (K, 2), corners (K, 4, 2), centres (K, 2). n_0 points from p_hat to the
    closest point of the inflated rectangle (a corner in the usual encounter geometry,
    where it is (3.25) with the sign of figure 3.8); it is rotated by -alpha theta
    (3.28)-(3.29), and the offset l is the support of the rounded rectangle along the
    rotated normal, so the half-space never cuts it ((3.30) exactly when the corner
    stays the support point). Should the rotated half-space exclude p_hat (possible
    when the closest point lies on a side), the rotation is halved until p_hat is
    feasible again; with ||p_hat - rectangle|| >= rho + margin the unrotated one always
    is.
    Where p_hat lies inside the inflated rectangle (no side is defined there), the
    normal of the nearest earlier stage is kept, so the plan is pushed out on the
    side the encounter has already chosen.

    ``margin`` (per stage, m): a planner that tightens the half-spaces by this much (the
    tube of chapter 6, (6.38)) gets the largest rotation that keeps p_hat feasible for the
    *tightened* half-space, arccos((rho + margin) / dist). With the rotation of (3.28)
    the prediction lies on the boundary, and every re-plan would have to move each stage
    by its tightening again. The offset l stays untightened.
    """
    q = closest_on_rectangle(p_hat, corners)
    rel = q - p_hat
    dist = np.hypot(rel[:, 0], rel[:, 1])
    away = centres - p_hat
    norm_away = np.hypot(away[:, 0], away[:, 1])
    fwd = corners[:, 0] - corners[:, 3]
    fwd = fwd / np.hypot(fwd[:, 0], fwd[:, 1])[:, None]
    n0 = np.where((dist > 1e-9)[:, None], rel / np.maximum(dist, 1e-12)[:, None],
                  np.where((norm_away > 1e-9)[:, None],
                           away / np.maximum(norm_away, 1e-12)[:, None], fwd))
    margin = np.broadcast_to(np.asarray(margin, dtype=float), dist.shape)
    r_rot = rho + margin
    theta = np.where(dist > r_rot,
                     np.arccos(np.minimum(r_rot / np.maximum(dist, 1e-12), 1.0)), 0.0)
    phi = -np.asarray(alpha, dtype=float) * theta
    todo = np.ones(len(dist), dtype=bool)
    n = np.empty_like(n0)
    b = np.empty(len(dist))
    j = np.empty(len(dist), dtype=int)
    for _ in range(30):
        c, s_ = np.cos(phi), np.sin(phi)
        nn = np.column_stack([c * n0[:, 0] - s_ * n0[:, 1], s_ * n0[:, 0] + c * n0[:, 1]])
        proj = np.einsum("kmc,kc->km", corners, nn)
        jj = np.argmin(proj, axis=1)
        bb = proj[np.arange(len(jj)), jj] - rho
        ok = (np.sum(nn * p_hat, 1) <= bb - margin + 1e-12) | (phi == 0.0)
        done = todo & ok
        n[done], b[done], j[done] = nn[done], bb[done], jj[done]
        todo &= ~ok
        if not todo.any():
            break
        phi = np.where(todo, phi * 0.5, phi)
        phi = np.where(np.abs(phi) < 1e-6, 0.0, phi)
    if todo.any():
        n[todo], b[todo], j[todo] = nn[todo], bb[todo], jj[todo]
    inside = dist <= 1e-9
    if inside.any() and not inside.all():
        # p_hat inside the inflated rectangle: its own geometry names no side, so keep
        # the side chosen at the nearest earlier stage (the nearest later one if none)
        k_out = np.nonzero(~inside)[0]
        pos = np.searchsorted(k_out, np.nonzero(inside)[0]) - 1
        src = k_out[np.where(pos >= 0, pos, 0)]
        ins = np.nonzero(inside)[0]
        n[ins] = n[src]
        proj = np.einsum("kmc,kc->km", corners[ins], n[ins])
        j[ins] = np.argmin(proj, axis=1)
        b[ins] = proj[np.arange(len(ins)), j[ins]] - rho
    return n, b, j


def ship_halfspace(p_hat: np.ndarray, corners: np.ndarray, centre: np.ndarray, rho: float,
                   alpha: float) -> tuple[np.ndarray, float, int]:
    """One stage of :func:`ship_halfspaces`."""
    n, b, j = ship_halfspaces(np.asarray(p_hat, float)[None], np.asarray(corners, float)[None],
                              np.asarray(centre, float)[None], rho, alpha)
    return n[0], float(b[0]), int(j[0])


@dataclass(frozen=True)
class Halfspaces:
    """Stage-wise constraints L[k, c] . p_k <= l[k, c]; rows of SO ships are inactive.

    Column c < n_ships belongs to ship c; further columns are the Rule 8.b
    constraints of ships in their first metres of a role, ``ship[c]`` naming the
    ship each column belongs to.
    """

    L: np.ndarray           # (N + 1, n_cols, 2)
    l: np.ndarray           # (N + 1, n_cols)
    active: np.ndarray      # (N + 1, n_cols) bool
    corner: np.ndarray      # (N + 1, n_cols) int, -1 where inactive
    ship: np.ndarray = None  # (n_cols,) int: the ship of each column

    def __post_init__(self) -> None:
        if self.ship is None:
            object.__setattr__(self, "ship", np.arange(self.L.shape[1]))


def predict_ship(ship: ObstacleState, n_stages: int, dk: float) -> np.ndarray:
    """Constant-velocity prediction (3.26) with the ship's own heading: (N + 1, 2)."""
    k = np.arange(n_stages + 1)[:, None]
    return ship.position + k * dk * ship.velocity


def shifted_prediction(prev_positions: np.ndarray | None, p_now: np.ndarray, n_stages: int,
                       dk: float, heading: float, speed: float) -> np.ndarray:
    """The ASV's predicted positions p_hat_{0..N} (Algorithm 1, line 10).

    From the previous plan shifted by one stage, its last stage extrapolated linearly;
    without a previous plan, straight ahead at the current speed.
    """
    if prev_positions is None:
        d = np.array([math.cos(heading), math.sin(heading)]) * max(speed, 0.1) * dk
        return p_now + np.arange(n_stages + 1)[:, None] * d
    prev = np.asarray(prev_positions)
    out = np.empty((n_stages + 1, 2))
    out[:-1] = prev[1:]
    out[-1] = 2 * prev[-1] - prev[-2]
    return out


def generate(p_hat: np.ndarray, ships: tuple[ObstacleState, ...], roles: dict[str, Role],
             rho: float, dk: float, cfg: ConstraintSettings,
             apparent: dict[str, bool] | None = None,
             margin: np.ndarray | None = None) -> Halfspaces:
    """Half-spaces for every ship and stage k = 0..N (stage 0 is informational).

    ``apparent[name]`` True applies Rule 8.b to a give-way ship: the constraint built from
    the current positions (stage 1) is imposed at every stage, forcing an early, clear
    maneuver. Not to an emergency (EM) ship: Rule 8.b asks the give-way vessel's action to
    be readily apparent, and freezing the constraint of a ship that closes from astern
    hides where it will be (three complying overtaking ships ran into the ASV so in the
    1000-run campaign, docs/scoring.md).
    With ``cfg.apparent_adds`` it is added as an extra column next to the
    prediction-based one (which alone knows where the ship will be); otherwise it
    replaces it, as printed. ``margin`` (N + 1,): the planner's tightening per stage
    (ship_halfspaces; None: 0, chapter 3).
    """
    n1 = len(p_hat)
    m = len(ships)
    apparent = apparent or {}
    frozen = [i for i, sh in enumerate(ships) if apparent.get(sh.name)
              and roles.get(sh.name, Role.STAND_ON) is Role.GIVE_WAY]
    extra = frozen if cfg.apparent_adds else []
    ncol = m + len(extra)
    L = np.zeros((n1, ncol, 2))
    lb = np.ones((n1, ncol))
    active = np.zeros((n1, ncol), dtype=bool)
    corner = -np.ones((n1, ncol), dtype=int)
    owner = np.concatenate([np.arange(m), np.asarray(extra, dtype=int)])
    stages = np.arange(n1)
    for c, i in enumerate(owner):
        sh = ships[i]
        role = roles.get(sh.name, Role.STAND_ON)
        if role is Role.STAND_ON:
            continue
        alpha = cfg.alpha_give_way if role is Role.GIVE_WAY else cfg.alpha_emergency
        centres = predict_ship(sh, n1 - 1, dk)
        freeze = c >= m or (i in frozen and not cfg.apparent_adds)
        idx = np.minimum(stages, 1) if freeze else stages
        corners = inflated_corners(sh, centres[idx], cfg)
        n, b, j = ship_halfspaces(p_hat[idx], corners, centres[idx], rho, alpha,
                                  0.0 if margin is None else margin[idx])
        L[:, c], lb[:, c], active[:, c], corner[:, c] = n, b, True, j
    return Halfspaces(L=L, l=lb, active=active, corner=corner, ship=owner)


def heading_floor(p_hat: np.ndarray, psi_hat: np.ndarray, ship: ObstacleState, dk: float,
                  psi_entry: float, since_entry_s: float, psi_now: float,
                  cfg: ConstraintSettings, role: Role = Role.GIVE_WAY) -> np.ndarray:
    """Course-alteration rules as a floor on the heading, per stage k = 0..N.

    GW (Rules 8.b, 13-15): psi_k >= psi_entry + H min(1, (t_e + k dk) / T) at the
    stages where the other ship's predicted centre is forward of the ASV's predicted
    beam. EM (Rule 17 (c), no turn to port for a ship on the own port side):
    psi_k >= psi_entry - tol at the stages where the ship is predicted on the port
    side. Elsewhere -inf. Both are capped at psi_now + rate k dk so that the floor
    never asks for more than a moderate turn rate. H, T, tol, rate:
    ``apparent_heading_deg``, ``apparent_ramp_s``, ``port_tolerance_deg``,
    ``floor_rate_deg_s``; t_e = ``since_entry_s``. Returns the floor (N+1,).
    """
    n1 = len(p_hat)
    centres = predict_ship(ship, n1 - 1, dk)
    rel = centres - p_hat
    c, s_ = np.cos(psi_hat), np.sin(psi_hat)
    fwd, stbd = c * rel[:, 0] + s_ * rel[:, 1], -s_ * rel[:, 0] + c * rel[:, 1]
    if role is Role.EMERGENCY:
        where = stbd < 0.0
        floor = np.minimum(psi_entry - math.radians(cfg.port_tolerance_deg),
                           psi_now + math.radians(cfg.floor_rate_deg_s) * np.arange(n1) * dk)
    else:
        where = fwd > 0.0
        floor = apparent_alteration(n1, dk, psi_entry, since_entry_s, psi_now, cfg)
    return np.where(where, floor, -np.inf)


def apparent_alteration(n1: int, dk: float, psi_entry: float, since_entry_s: float,
                        psi_now: float, cfg: ConstraintSettings, sign: float = 1.0
                        ) -> np.ndarray:
    """psi_entry + sign H min(1, (t_e + k dk) / T) per stage k = 0..n1-1, reached no
    faster than ``floor_rate_deg_s`` from psi_now: the apparent alteration of Rule 8 (b)
    to starboard (sign +1, a floor) or to port (sign -1, a ceiling). H, T:
    ``apparent_heading_deg``, ``apparent_ramp_s``; t_e = ``since_entry_s``."""
    k = np.arange(n1)
    ramp = np.minimum(1.0, (since_entry_s + k * dk) / max(cfg.apparent_ramp_s, 1e-9))
    reach = math.radians(cfg.floor_rate_deg_s) * k * dk
    if sign > 0:
        return np.minimum(psi_entry + math.radians(cfg.apparent_heading_deg) * ramp,
                          psi_now + reach)
    return np.maximum(psi_entry - math.radians(cfg.apparent_heading_deg) * ramp,
                      psi_now - reach)


def _bearing_deg(rel: np.ndarray, heading: float | np.ndarray) -> np.ndarray:
    """Bearing (deg, positive to starboard) of offsets ``rel`` (K, 2) from ``heading``."""
    c, s_ = np.cos(heading), np.sin(heading)
    return np.degrees(np.arctan2(-s_ * rel[:, 0] + c * rel[:, 1], c * rel[:, 0] + s_ * rel[:, 1]))


def commitment_floor(p_hat: np.ndarray, psi_return: np.ndarray, ship: ObstacleState,
                     dk: float, psi_peak: float, psi_now: float, clear_m: float,
                     cfg: ConstraintSettings, hold_s: float = 0.0) -> np.ndarray:
    """Rule 8 (d): hold the alteration until the ship is past and clear, per stage k.

    psi_k >= psi_peak - ``commit_tolerance_deg`` at the stages where the ship's predicted
    centre, seen from
    the ASV's predicted position, lies at most ``commit_ahead_deg`` to starboard of the
    committed heading psi_peak and is not yet 112.5 deg abaft the heading the ASV will
    return to, ``psi_return`` (per stage: turning back to it then brings the bow no
    nearer than that; a bearing from the predicted heading would move with the turn and
    switch the floor on and off), up to ``hold_s`` after the first stage at which the
    two are predicted opening and at least ``clear_m`` apart; -inf elsewhere. psi_peak:
    the most starboard heading since the role was taken; capped at psi_now + rate k dk
    like ``heading_floor``.
    """
    n1 = len(p_hat)
    centres = predict_ship(ship, n1 - 1, dk)
    rel = centres - p_hat
    ahead = _bearing_deg(rel, psi_peak) <= cfg.commit_ahead_deg
    forward = _bearing_deg(rel, np.asarray(psi_return, dtype=float)) >= -112.5
    d = np.hypot(rel[:, 0], rel[:, 1])
    opening = np.concatenate([[False], np.diff(d) > 0.0])
    clear = opening & (d >= clear_m)
    k = np.arange(n1)
    first = int(np.argmax(clear)) if clear.any() else n1
    before = k < first + math.ceil(hold_s / dk - 1e-9)
    where = before & ahead & forward
    floor = np.full(n1, psi_peak - math.radians(cfg.commit_tolerance_deg))
    floor = np.minimum(floor, psi_now + math.radians(cfg.floor_rate_deg_s) * k * dk)
    return np.where(where, floor, -np.inf)
