"""What both evaluations share: the verdict of one check and hull geometry."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seaway.colregs.encounter import RoleSettings
from seaway.geometry import rectangle_corners
from seaway.sim.loop import RunResult
from seaway.types import ObstacleState, Rule18Status


@dataclass(frozen=True)
class ComplianceSettings:
    """Thresholds of both evaluations (degrees, metres, seconds); reasons in
    docs/colregs.md. The first group serves both, the second the dissertation's
    windows, the third whole encounters and the run as a whole."""

    roles: RoleSettings = field(default_factory=RoleSettings)
    starboard_turn_deg: float = 10.0      # head-on: the alteration to starboard
    port_tolerance_deg: float = 2.0       # largest port turn tolerated where none is allowed
    apparent_heading_deg: float = 10.0    # Rule 8.b: H
    apparent_speed_mps: float = 0.2       # Rule 8.b: V
    stand_on_heading_deg: float = 5.0     # Rule 17: course kept within
    stand_on_speed_mps: float = 0.1       # Rule 17: speed kept within
    clearance_substeps: int = 4           # poses per control period in the clearance check

    apparent_window_s: float = 10.0       # Rule 8.b: T, from role entry

    risk_horizon_s: float = 60.0          # a straight-line CPA this far ahead is a risk
    clear_hold_s: float = 10.0            # past and clear for less than this: same encounter
    port_sector_deg: tuple[float, float] = (-112.5, 5.0)   # bearings where a port turn
    #                                       heads towards the ship: port side to dead ahead
    round_turn_deg: float = 180.0         # heading excursion from the path tangent
    reversal_heading_deg: float = 4.0     # a heading reversal swings at least this much
    reversal_speed_fraction: float = 0.1  # a speed reversal: this share of the reference
    reversals_per_minute: int = 4         # most reversals allowed in any 60 s
    stall_window_s: float = 60.0          # progress judged over windows this long
    stall_fraction: float = 0.75          # least mean progress speed / reference speed


@dataclass(frozen=True)
class Check:
    """One check's verdict: ``passed`` is None when it does not apply. ``op`` says how
    ``value`` is compared with ``threshold`` to pass (">", ">=", "<", "<=")."""

    passed: bool | None
    value: float
    threshold: float
    detail: str
    op: str = ""

    def __post_init__(self) -> None:      # plain Python types (numpy bools are not JSON)
        if self.passed is not None:
            object.__setattr__(self, "passed", bool(self.passed))
        object.__setattr__(self, "value", float(self.value))
        object.__setattr__(self, "threshold", float(self.threshold))


NA = float("nan")


def na(threshold: float, op: str, why: str = "not applicable") -> Check:
    return Check(passed=None, value=NA, threshold=threshold, detail=why, op=op)


def worst(checks: list[Check], higher_is_better: bool) -> Check:
    """Combine one check over several episodes: fails if any fails, value the worst."""
    if len(checks) == 1:
        return checks[0]
    vals = [c.value for c in checks if not math.isnan(c.value)]
    value = (min(vals) if higher_is_better else max(vals)) if vals else NA
    passed = all(c.passed for c in checks if c.passed is not None)
    return Check(passed, value, checks[0].threshold, "; ".join(c.detail for c in checks),
                 checks[0].op)


def course_over_ground(x: np.ndarray, min_speed: float = 0.1) -> np.ndarray:
    """The ASV's course over ground psi + atan2(v, u), unwrapped, in degrees, for states
    x (K, 6); the heading where the surge is below ``min_speed`` (m/s): nearly stopped
    the direction of motion is not defined, and going astern is a change of speed, not
    a turn of 180 deg."""
    if not len(x):
        return np.zeros(0)
    drift = np.where(x[:, 3] >= min_speed, np.arctan2(x[:, 4], x[:, 3]), 0.0)
    return np.degrees(np.unwrap(x[:, 2] + drift))


def num(v: float | None, nd: int = 6) -> float | None:
    """A JSON number: rounded, None for NaN and infinities."""
    return round(float(v), nd) if v is not None and math.isfinite(v) else None


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to segments a-b (..., 2)."""
    ab = b - a
    den = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / den, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def hull_distances(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Distance between convex quadrilaterals A[i] and B[i] (shapes (n, 4, 2)); 0 where
    they overlap (separating-axis test, then the smallest vertex-to-edge distance)."""
    A = np.asarray(A, dtype=float).reshape(-1, 4, 2)
    B = np.asarray(B, dtype=float).reshape(-1, 4, 2)
    separated = np.zeros(len(A), dtype=bool)
    for poly in (A, B):
        for i in range(4):
            edge = poly[:, (i + 1) % 4] - poly[:, i]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=-1)[:, None, :]
            pa, pb = np.sum(A * axis, axis=-1), np.sum(B * axis, axis=-1)
            separated |= (pa.max(axis=1) < pb.min(axis=1)) | (pb.max(axis=1) < pa.min(axis=1))
    best = np.full(len(A), np.inf)
    for P, Q in ((A, B), (B, A)):
        for i in range(4):
            a, b = Q[:, i][:, None, :], Q[:, (i + 1) % 4][:, None, :]
            best = np.minimum(best, _seg_dist(P, a, b).min(axis=1))
    return np.where(separated, best, 0.0)


def hull_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two hull rectangles (4x2 corners each), 0 when they overlap."""
    return float(hull_distances(a[None], b[None])[0])


def boxes(poses: np.ndarray, length: float, width: float) -> np.ndarray:
    return np.array([rectangle_corners(p[0], p[1], p[2], length, width) for p in poses])


def interp_poses(poses: np.ndarray, t: np.ndarray, sub: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (x, y, psi) with ``sub`` - 1 linear interpolations between rows; returns
    the poses, the row each one belongs to and its time."""
    n = len(poses)
    if sub <= 1 or n < 2:
        return poses.copy(), np.arange(n), np.asarray(t, dtype=float).copy()
    un = poses.copy()
    un[:, 2] = np.unwrap(poses[:, 2])
    a = np.arange(sub) / sub
    lo, hi = un[:-1, None, :], un[1:, None, :]
    mid = (lo + a[None, :, None] * (hi - lo)).reshape(-1, 3)
    times = (t[:-1, None] + a[None, :] * np.diff(t)[:, None]).reshape(-1)
    rows = np.concatenate([np.repeat(np.arange(n - 1), sub), [n - 1]])
    return np.vstack([mid, un[-1:]]), rows, np.concatenate([times, t[-1:]])


def crossing_astern(res: RunResult, name: str, start: int, stop: int, span: str) -> Check:
    """Rules 15-16: wherever the ASV crosses ship ``name``'s track line in rows
    [start, stop) (its lateral coordinate in the ship's body frame changes sign), the
    forward coordinate there, interpolated to the zero of the lateral one, is < 0: the
    ship had passed that point. ``span`` names the rows in the detail."""
    rec = res.ships[name]
    rel = res.x[:, :2] - rec[:, :2]
    c, s = np.cos(rec[:, 2]), np.sin(rec[:, 2])
    f, lat = c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]
    worst, when, crossings = -math.inf, NA, 0
    nz = [k for k in range(start, stop) if lat[k] != 0.0]   # exact zeros carry no side
    for k0, k1 in zip(nz, nz[1:], strict=False):
        if np.sign(lat[k0]) != np.sign(lat[k1]):
            w = float(lat[k0] / (lat[k0] - lat[k1]))
            fc = float(f[k0] + w * (f[k1] - f[k0]))
            crossings += 1
            if fc > worst:
                worst, when = fc, float(res.t[k0] + w * (res.t[k1] - res.t[k0]))
    if crossings == 0:
        return Check(True, NA, 0.0, f"did not cross the other ship's track line {span}", "<")
    where = "astern" if worst < 0 else "AHEAD"
    return Check(worst < 0.0, worst, 0.0,
                 f"{crossings} crossing(s) of the track line; the most forward at t={when:.2f}s, "
                 f"{abs(worst):.2f} m {where} of the other ship's centre", "<")


def ship_state(res: RunResult, name: str, k: int) -> ObstacleState:
    """Ship ``name`` at row ``k`` of a run, as the encounter geometry takes it."""
    rec = res.ships[name][k]
    length, width = res.ship_dims[name]
    status = Rule18Status(res.ship_info.get(name, {}).get("status", "power_driven"))
    return ObstacleState(name=name, x=float(rec[0]), y=float(rec[1]), psi=float(rec[2]),
                         speed=float(rec[3]), length=length, width=width, status=status)
