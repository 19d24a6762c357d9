"""Angles, rotations and rectangle geometry in the NED plane (x north, y east).

Headings psi are measured clockwise from north, so a body vector (a, b) (forward,
starboard) maps to NED through R(psi) = [[cos, -sin], [sin, cos]].
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_to_pi(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi if isinstance(a, np.ndarray) else (
        (a + math.pi) % TWO_PI - math.pi
    )


def wrap_to_2pi(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to [0, 2 pi)."""
    return np.asarray(a) % TWO_PI if isinstance(a, np.ndarray) else a % TWO_PI


def turns(a: float | np.ndarray, ref: float | np.ndarray) -> float | np.ndarray:
    """The whole turns (a multiple of 2 pi) that bring angle ``a`` nearest ``ref``."""
    if isinstance(a, np.ndarray) or isinstance(ref, np.ndarray):
        return TWO_PI * np.round((ref - a) / TWO_PI)
    return TWO_PI * round((ref - a) / TWO_PI)


def unwrap_near(a: float | np.ndarray, ref: float | np.ndarray) -> float | np.ndarray:
    """Angle ``a`` plus whole turns, nearest ``ref``."""
    return a + turns(a, ref)


def rot2(psi: float) -> np.ndarray:
    """2x2 rotation R~(psi) from the body frame to NED (Fossen)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


def rectangle_corners(x: float, y: float, psi: float, length: float, width: float) -> np.ndarray:
    """Corners (4x2, NED) of a hull rectangle centred at (x, y) with heading psi.

    Order: bow-starboard, stern-starboard, stern-port, bow-port.
    """
    hl, hw = length / 2.0, width / 2.0
    body = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return body @ rot2(psi).T + np.array([x, y])


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex quadrilaterals given by their corners."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def ship_outline(x: float, y: float, psi: float, length: float, width: float) -> np.ndarray:
    """A five-point hull outline with a pointed bow (for drawing), NED coordinates."""
    hl, hw = length / 2.0, width / 2.0
    body = np.array([[hl, 0.0], [0.6 * hl, hw], [-hl, hw], [-hl, -hw], [0.6 * hl, -hw]])
    return body @ rot2(psi).T + np.array([x, y])
