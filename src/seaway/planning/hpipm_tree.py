"""Direct binding to HPIPM's tree OCP-QP solver (bundled in the CasADi wheel).

The contingency problem (6.7) is a tree: one root (the measured state and the shared
first input, (6.7j)) and one branch per plan. ``csrc/tree_qp.c`` keeps one HPIPM
workspace for that structure and copies numbers on each solve; it is compiled at first
use (see :mod:`seaway.codegen`). CasADi's ``conic`` interface to HPIPM takes chains
only, and stacking the four plans into one chain would make every stage 4x wider
(the Riccati recursion costs the cube of the width).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence
from importlib import resources

import numpy as np

from seaway.codegen import casadi_solver_flags, compile_c
from seaway.planning.hpipm_ocp import MODES

_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)


def _library() -> ctypes.CDLL | None:
    src = resources.files("seaway.planning").joinpath("csrc").joinpath("tree_qp.c").read_text()
    lib = compile_c(src, "seaway_tree_qp", casadi_solver_flags("hpipm", "blasfeo"))
    if lib is None:
        return None
    lib.seaway_tree_create.restype = ctypes.c_void_p
    lib.seaway_tree_create.argtypes = ([ctypes.c_int] * 6 + [_IP, _IP, ctypes.c_int]
                                       + [_IP, ctypes.c_int, ctypes.c_int]
                                       + [ctypes.c_double] * 4)
    lib.seaway_tree_free.argtypes = [ctypes.c_void_p]
    lib.seaway_tree_node.restype = ctypes.c_int
    lib.seaway_tree_node.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    lib.seaway_tree_set_soft.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                         ctypes.c_double]
    lib.seaway_tree_branch_slack.restype = ctypes.c_double
    lib.seaway_tree_branch_slack.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.seaway_tree_solve.restype = ctypes.c_int
    # arrays go by address (ints): ndarray.ctypes.data_as makes a reference cycle per call
    lib.seaway_tree_solve.argtypes = [ctypes.c_void_p] * 34 + [_IP, _DP]
    return lib


@functools.cache
def library() -> ctypes.CDLL | None:
    """The compiled binding (built once per process), or None without a C compiler."""
    return _library()


#: the solve arguments in order, with their shapes (see :meth:`TreeQP.solve`)
ROOT_FIELDS = ("Q0", "S0", "R0", "q0", "r0", "x0", "lbu0", "ubu0", "D0", "lg0", "ug0",
               "A0", "B0", "b0")
BRANCH_FIELDS = ("Q", "S", "R", "q", "r", "lbx", "ubx", "lbu", "ubu", "C", "D", "lg", "ug",
                 "A", "B", "b")


class TreeQP:
    """A QP on a tree with ``md`` branches of ``N`` nodes below one root.

    Root: ``nx0`` states fixed to ``x0``, ``nu0`` boxed inputs, ``ng0`` general constraints
    ``lg0 <= D0 u0 <= ug0``. Branch nodes (stages 1..N): ``nx`` states, of which those in
    ``idxbx`` are boxed, ``nu`` boxed inputs (one number, or one per branch; none at
    stage N), ``ng`` general constraints ``lg <= C x + D u <= ug`` (one number, or one
    per branch: HPIPM's cost per node grows with its rows); edges
    x_child = A x + B u + b. Every matrix is given as a dense array of its natural shape
    (rows, cols), the input and row dimensions padded to max(nu) and max(ng) (the
    leading entries count);
    the wrapper passes it column-major. ``soft_l1 > 0`` softens the general constraints of
    every node but the root with an exact L1 penalty (plus ``soft_l2`` / 2 s^2): the hard
    solution when there is one, the least violation otherwise (``max_slack``)."""

    def __init__(self, md: int, N: int, nx0: int, nu0: int, ng0: int, nx: int,
                 nu: int | Sequence[int], ng: int | Sequence[int], idxbx: Sequence[int],
                 mode: str = "speed",
                 iter_max: int = 50, tol: float = 1e-6, reg: float = 0.0,
                 soft_l1: float = 0.0, soft_l2: float = 0.0) -> None:
        lib = library()
        if lib is None:
            raise RuntimeError("the HPIPM tree binding could not be compiled")
        self.lib = lib
        self.md, self.N, self.nx0, self.nu0, self.ng0 = md, N, nx0, nu0, ng0
        nub = [int(nu)] * md if np.isscalar(nu) else [int(v) for v in nu]
        nu = max(nub)
        ngb = [int(ng)] * md if np.isscalar(ng) else [int(v) for v in ng]
        if len(nub) != md or len(ngb) != md:
            raise ValueError(f"TreeQP: nu and ng need one entry per branch ({md})")
        ng = max(ngb)
        self.nx, self.nu, self.nub, self.ng, self.ngb = nx, nu, nub, ng, ngb
        idx = (ctypes.c_int * max(len(idxbx), 1))(*idxbx)
        self.nbx = len(idxbx)
        self._h = lib.seaway_tree_create(md, N, nx0, nu0, ng0, nx, (ctypes.c_int * md)(*nub),
                                         (ctypes.c_int * md)(*ngb), self.nbx, idx, MODES[mode],
                                         iter_max, tol, reg, soft_l1, soft_l2)
        self.u0 = np.zeros(nu0)
        self.x = np.zeros((md, N, nx))
        self.u = np.zeros((md, N, nu))
        self.iterations = 0
        self.max_slack = 0.0
        self._iter = ctypes.c_int(0)
        self._slack = ctypes.c_double(0.0)

    def __del__(self) -> None:
        h = getattr(self, "_h", None)
        if h:
            self.lib.seaway_tree_free(h)
            self._h = None

    def set_soft(self, branch: int, l1: float, l2: float) -> None:
        """The slack weights of one branch (a soft QP only; others keep soft_l1/_l2)."""
        self.lib.seaway_tree_set_soft(self._h, branch, l1, l2)

    def branch_slack(self, branch: int) -> float:
        """The largest slack of one branch's nodes at the last solution."""
        return float(self.lib.seaway_tree_branch_slack(self._h, branch))

    def node(self, branch: int, stage: int) -> int:
        """HPIPM's index of the node of ``branch`` at ``stage`` (1..N)."""
        return int(self.lib.seaway_tree_node(self._h, branch, stage))

    @staticmethod
    def _colmajor(a: np.ndarray) -> np.ndarray:
        """Stacked matrices (..., rows, cols) to contiguous column-major blocks."""
        return np.ascontiguousarray(np.swapaxes(np.asarray(a, dtype=float), -1, -2))

    def shapes(self) -> dict[str, tuple[int, ...]]:
        """The shape :meth:`solve` expects of each argument."""
        md, N, nx0, nu0, ng0 = self.md, self.N, self.nx0, self.nu0, self.ng0
        nx, nu, ng, nbx = self.nx, self.nu, self.ng, self.nbx
        return {"Q0": (nx0, nx0), "S0": (nu0, nx0), "R0": (nu0, nu0), "q0": (nx0,),
                "r0": (nu0,), "x0": (nx0,), "lbu0": (nu0,), "ubu0": (nu0,),
                "D0": (ng0, nu0), "lg0": (ng0,), "ug0": (ng0,), "A0": (md, nx, nx0),
                "B0": (md, nx, nu0), "b0": (md, nx), "Q": (md, N, nx, nx),
                "S": (md, N, nu, nx), "R": (md, N, nu, nu), "q": (md, N, nx),
                "r": (md, N, nu), "lbx": (md, N, nbx), "ubx": (md, N, nbx),
                "lbu": (md, N, nu), "ubu": (md, N, nu), "C": (md, N, ng, nx),
                "D": (md, N, ng, nu), "lg": (md, N, ng), "ug": (md, N, ng),
                "A": (md, N - 1, nx, nx), "B": (md, N - 1, nx, nu), "b": (md, N - 1, nx)}

    def solve(self, **data: np.ndarray) -> int:
        """Arguments by name (ROOT_FIELDS, BRANCH_FIELDS): matrices with their natural
        shape, per branch and stage stacked in front ((md, N, rows, cols) for the nodes,
        (md, N - 1, ...) for the edges between branch nodes, (md, ...) for the root's
        edges). Returns HPIPM's status (0 = solved); results in u0, x, u."""
        mats = {"Q0", "S0", "R0", "D0", "A0", "B0", "Q", "S", "R", "C", "D", "A", "B"}
        shapes = self.shapes()
        arrs = []
        for name in ROOT_FIELDS + BRANCH_FIELDS:
            a = data[name]
            if np.shape(a) != shapes[name]:     # the C side reads exactly these sizes
                raise ValueError(f"TreeQP.solve: {name} has shape {np.shape(a)}, the QP "
                                 f"needs {shapes[name]}")
            a = self._colmajor(a) if name in mats else np.ascontiguousarray(a, dtype=float)
            if a.size == 0:
                a = np.zeros(1)
            arrs.append(a)
        status = self.lib.seaway_tree_solve(
            self._h, *[a.ctypes.data for a in arrs], self.u0.ctypes.data, self.x.ctypes.data,
            self.u.ctypes.data, ctypes.byref(self._iter), ctypes.byref(self._slack))
        self.iterations = int(self._iter.value)
        self.max_slack = float(self._slack.value)
        return int(status)
