"""Predefined facet directions of the outer approximation (section 5.5, Algorithm 3).

Starting from the 2p axis directions {±e_i} (the bounding box, phi = 0), each
recursion replaces the set by the normalized non-zero sums of every combination of
1..p of its elements, so new directions point "between" adjacent facets; as phi
grows the set approaches the sphere. Algorithm 3 as printed collects the sums in a
set: sums that coincide (e.g. e_1 + e_2 + (-e_2) = e_1) are kept once here,
compared after rounding to 12 decimals. The result is computed offline and cached
per (p, phi).

Counts (p = 3): phi = 0 -> 6 (the cube), phi = 1 -> 26 (6 faces, 12 edges, 8
corners), phi = 2 -> see :func:`direction_count` (docs/diagnosis.md lists them).
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np


def _unique_rows(rows: np.ndarray, decimals: int = 12) -> np.ndarray:
    keys = np.round(rows, decimals) + 0.0          # + 0.0 turns -0.0 into 0.0
    _, idx = np.unique(keys, axis=0, return_index=True)
    return rows[np.sort(idx)]


@lru_cache(maxsize=32)
def _directions(p: int, phi: int) -> np.ndarray:
    eye = np.eye(p)
    E = np.vstack([eye, -eye])
    for _ in range(phi):
        new = []
        for j in range(1, p + 1):
            for combo in combinations(range(len(E)), j):
                e = E[list(combo)].sum(axis=0)
                norm = float(np.linalg.norm(e))
                if norm > 1e-12:
                    new.append(e / norm)
        E = _unique_rows(np.array(new))
    E.flags.writeable = False
    return E


def predefined_directions(p: int, phi: int) -> np.ndarray:
    """Algorithm 3: the unit directions E (one per row, shape (n_e, p)) for p
    parameters and accuracy iterator phi >= 0. Cached; the array is read-only."""
    if p < 1 or phi < 0:
        raise ValueError("predefined_directions needs p >= 1 and phi >= 0")
    if phi > 3 or (phi > 2 and p > 3):
        raise ValueError(f"phi = {phi} for p = {p} gives too many directions to be useful")
    return _directions(int(p), int(phi))


def direction_count(p: int, phi: int) -> int:
    """Number of predefined directions |E| for (p, phi)."""
    return len(predefined_directions(p, phi))
