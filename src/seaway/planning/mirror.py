"""Eigenvalue mirroring of the RTI backend's stage Hessian blocks.

H_c = V max(|Lambda|, eps) V' per symmetric block H = V Lambda V'. ``csrc/mirror.c``
does it by Householder tridiagonalization and the implicit QL method, skipping the
groups that are positive definite beyond eps; it is compiled at first use (see
:mod:`seaway.codegen`). Without a C compiler numpy's ``eigh`` does it.
"""

from __future__ import annotations

import ctypes
import functools
from importlib import resources

import numpy as np
from scipy.sparse.csgraph import connected_components

from seaway.codegen import compile_c


@functools.cache
def library() -> ctypes.CDLL | None:
    """The compiled routine (built once per process), or None without a C compiler."""
    src = resources.files("seaway.planning").joinpath("csrc").joinpath("mirror.c").read_text()
    lib = compile_c(src, "seaway_mirror")
    if lib is None:
        return None
    lib.seaway_mirror.restype = ctypes.c_int
    # arrays go by address (ints): ndarray.ctypes.data_as makes a reference cycle per call
    vp = ctypes.c_void_p
    lib.seaway_mirror.argtypes = [ctypes.c_int, ctypes.c_int, vp, ctypes.c_double, vp,
                                  ctypes.c_int, vp, vp]
    return lib


def mirror_eigh(H: np.ndarray, eps: float) -> np.ndarray:
    """Reference: the mirrored blocks of H (..., n, n) by numpy's eigh."""
    lam, vec = np.linalg.eigh(0.5 * (H + np.swapaxes(H, -1, -2)))
    return np.einsum("...ij,...j,...lj->...il", vec, np.maximum(np.abs(lam), eps), vec)


class Mirror:
    """Mirrors batches of ``nblk`` symmetric n x n blocks.

    ``groups`` partitions range(n) into index sets with no coupling between them (the
    blocks are block-diagonal after a permutation, the entries between groups are
    zero); each group is mirrored on its own, which gives the same result as
    mirroring the whole block. Default: one group. ``sweeps``: the QL iterations of
    the last call (0 when every group was positive definite beyond eps).
    """

    def __init__(self, nblk: int, n: int, eps: float, groups: list[list[int]] | None = None,
                 use_c: bool = True) -> None:
        self.nblk, self.n, self.eps = nblk, n, eps
        groups = groups or [list(range(n))]
        if sorted(i for g in groups for i in g) != list(range(n)):
            raise ValueError(f"groups {groups} do not partition range({n})")
        self.groups = groups
        self.lib = library() if use_c else None
        self._gsize = np.array([len(g) for g in groups], dtype=np.int32)
        self._gidx = np.array([i for g in groups for i in g], dtype=np.int32)
        self._out = np.zeros((nblk, n, n))
        self.sweeps = 0

    def group_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The groups as (sizes, indices) int32 arrays, the C routine's arguments."""
        return self._gsize, self._gidx

    def __call__(self, H: np.ndarray) -> np.ndarray:
        """The mirrored blocks of H (nblk, n, n); a new array."""
        if self.lib is None:
            out = np.zeros_like(H, dtype=float)
            for g in self.groups:
                ix = np.ix_(range(self.nblk), g, g)
                out[ix] = mirror_eigh(H[ix], self.eps)
            return out
        h = np.ascontiguousarray(H, dtype=float)
        sw = self.lib.seaway_mirror(self.nblk, self.n, h.ctypes.data, self.eps,
                                    self._out.ctypes.data, len(self.groups),
                                    self._gsize.ctypes.data, self._gidx.ctypes.data)
        if sw < 0:
            raise np.linalg.LinAlgError("Hessian block not finite or QL did not converge")
        self.sweeps = sw
        return self._out.copy()


def coupled_groups(pattern: np.ndarray) -> list[list[int]]:
    """The connected components of a symmetric structural pattern (n x n, nonzero =
    coupled): index groups with no entries between them, each sorted, ordered by
    their first index."""
    _, labels = connected_components(np.asarray(pattern != 0, dtype=np.int8), directed=False)
    groups = [np.flatnonzero(labels == c).tolist() for c in range(labels.max() + 1)]
    return sorted(groups)
