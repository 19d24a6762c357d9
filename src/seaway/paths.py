"""Reference paths parameterized by arc length s (section 3.4).

A path is stored as a dense table (s, x, y, heading, curvature) sampled every
``ds`` metres from an exact C^1 construction: straight legs between waypoints
joined by circular arcs (Dubins-style corner rounding), or an analytic sinusoid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seaway.geometry import wrap_to_pi

MAX_LENGTH_M = 50_000.0      # longest path seaway tabulates (5e5 samples at 0.1 m)
MIN_LEG_M = 0.01             # shortest distance between consecutive waypoints


@dataclass(frozen=True)
class Path:
    """A planar path in NED: positions, headings and curvature tabulated in s."""

    s: np.ndarray
    xy: np.ndarray          # (n, 2)
    heading: np.ndarray     # path tangent angle, clockwise from north
    curvature: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def end(self) -> np.ndarray:
        return self.xy[-1]

    def point(self, s: float) -> np.ndarray:
        s = float(np.clip(s, 0.0, self.length))
        return np.array([np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])])

    def points(self, s: np.ndarray) -> np.ndarray:
        """Positions (n, 2) at many arc lengths at once (clamped to the path)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.column_stack([np.interp(s, self.s, self.xy[:, 0]),
                                np.interp(s, self.s, self.xy[:, 1])])

    def tangent_angles(self, s: np.ndarray) -> np.ndarray:
        """Tangent angles at many arc lengths at once."""
        i = np.clip(np.searchsorted(self.s, np.asarray(s, dtype=float)), 0, len(self.s) - 1)
        return self.heading[i]

    def tangent_angle(self, s: float) -> float:
        i = int(np.clip(np.searchsorted(self.s, s), 0, len(self.s) - 1))
        return float(self.heading[i])

    def closest(self, p: np.ndarray, s_hint: float | None = None, window: float = 20.0) -> float:
        """Arc length of the closest path point to p (global, or within a window of s_hint)."""
        if s_hint is None:
            idx = np.arange(len(self.s))
        else:
            idx = np.nonzero(np.abs(self.s - s_hint) <= window)[0]
            if idx.size == 0:
                idx = np.arange(len(self.s))
        d2 = np.sum((self.xy[idx] - p) ** 2, axis=1)
        i = idx[int(np.argmin(d2))]
        # refine on the adjacent segments
        best_s, best_d = self.s[i], d2.min()
        for j in (i - 1, i):
            if 0 <= j < len(self.s) - 1:
                a, b = self.xy[j], self.xy[j + 1]
                ab = b - a
                t = float(np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
                q = a + t * ab
                d = float(np.sum((p - q) ** 2))
                if d < best_d:
                    best_d, best_s = d, self.s[j] + t * (self.s[j + 1] - self.s[j])
        return float(best_s)

    def errors(self, p: np.ndarray, s: float) -> tuple[float, float]:
        """Lag and contouring errors (3.10)-(3.11) of position p w.r.t. path point s.

        Contouring error is positive when p lies to starboard of the path.
        """
        g = self.tangent_angle(s)
        d = p - self.point(s)
        lag = math.cos(g) * d[0] + math.sin(g) * d[1]
        cont = -math.sin(g) * d[0] + math.cos(g) * d[1]
        return lag, cont

    def cross_track(self, p: np.ndarray, s_hint: float | None = None) -> float:
        """Signed distance from p to the path (positive to starboard)."""
        s = self.closest(p, s_hint)
        return self.errors(p, s)[1]


def _tabulate(xy: np.ndarray) -> Path:
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    xy = xy[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    d = np.gradient(xy, s, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    dh = np.gradient(np.unwrap(heading), s)
    return Path(s=s, xy=xy, heading=heading, curvature=dh)


def waypoint_path(points: list[list[float]] | np.ndarray, turn_radius: float = 5.0,
                  ds: float = 0.1) -> Path:
    """Straight legs through the waypoints, corners rounded by arcs of ``turn_radius``.

    The arc at a corner is shrunk when the adjacent legs are too short for it.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError("a waypoint path needs at least two [x, y] points")
    if not np.all(np.isfinite(pts)):
        raise ValueError("waypoints must be finite numbers")
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(legs < MIN_LEG_M):
        raise ValueError(f"consecutive waypoints must be at least {MIN_LEG_M} m apart")
    if legs.sum() > MAX_LENGTH_M:
        raise ValueError(f"the path is {legs.sum():.3g} m long; at most {MAX_LENGTH_M:g} m")
    if not 0.0 < turn_radius <= MAX_LENGTH_M:
        raise ValueError("the turn radius must be positive and at most the maximum path length")
    out = [pts[0]]
    cursor = pts[0]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[k - 1], pts[k], pts[k + 1]
        u1 = (b - a) / np.linalg.norm(b - a)
        u2 = (c - b) / np.linalg.norm(c - b)
        turn = float(wrap_to_pi(math.atan2(u2[1], u2[0]) - math.atan2(u1[1], u1[0])))
        if abs(turn) < 1e-6:
            continue
        half = abs(turn) / 2
        tan_len = turn_radius * math.tan(half)
        limit = 0.5 * min(np.linalg.norm(b - cursor), np.linalg.norm(c - b))
        r = turn_radius if tan_len <= limit else limit / math.tan(half)
        tan_len = r * math.tan(half)
        p1 = b - u1 * tan_len
        out.extend(_line(cursor, p1, ds)[1:])
        sign = 1.0 if turn > 0 else -1.0
        normal = sign * np.array([-u1[1], u1[0]])   # towards the turn centre
        centre = p1 + normal * r
        a0 = math.atan2(p1[1] - centre[1], p1[0] - centre[0])
        n = max(2, int(math.ceil(r * abs(turn) / ds)))
        angles = a0 + sign * np.linspace(0.0, abs(turn), n + 1)
        arc = centre + r * np.column_stack([np.cos(angles), np.sin(angles)])
        out.extend(arc[1:])
        cursor = arc[-1]
    out.extend(_line(cursor, pts[-1], ds)[1:])
    return _tabulate(np.array(out))


def _line(a: np.ndarray, b: np.ndarray, ds: float) -> np.ndarray:
    n = max(1, int(math.ceil(np.linalg.norm(b - a) / ds)))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return a + t * (b - a)


def sinusoid_path(start: tuple[float, float], heading: float, length: float,
                  amplitude: float, wavelength: float, ds: float = 0.1) -> Path:
    """p(q) = start + q t + A sin(2 pi q / lambda) n, q in [0, length] along ``heading``."""
    if length <= 0 or wavelength <= 0:
        raise ValueError("a sinusoid path needs positive length and wavelength")
    if length < ds:
        raise ValueError(f"a sinusoid path must be at least {ds:g} m long (got {length:g} m)")
    # arc length <= length * sqrt(1 + (2 pi A / lambda)^2)
    bound = length * math.hypot(1.0, 2 * math.pi * amplitude / wavelength)
    if not math.isfinite(bound) or bound > MAX_LENGTH_M:
        raise ValueError(f"the sinusoid is up to {bound:.3g} m long; at most {MAX_LENGTH_M:g} m")
    t = np.array([math.cos(heading), math.sin(heading)])
    nrm = np.array([-math.sin(heading), math.cos(heading)])
    q = np.linspace(0.0, length, int(math.ceil(length / (ds / 4))) + 1)
    xy = np.asarray(start) + q[:, None] * t + (amplitude * np.sin(2 * np.pi * q / wavelength))[
        :, None] * nrm
    # resample at roughly uniform arc length
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    su = np.linspace(0.0, s[-1], int(math.ceil(s[-1] / ds)) + 1)
    xy_u = np.column_stack([np.interp(su, s, xy[:, 0]), np.interp(su, s, xy[:, 1])])
    return _tabulate(xy_u)
