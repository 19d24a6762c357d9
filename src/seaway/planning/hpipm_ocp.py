"""Direct binding to the HPIPM OCP-QP solver bundled in the CasADi wheel.

``csrc/ocp_qp.c`` keeps one HPIPM workspace per QP structure and only copies
numbers on each solve; it is compiled at first use (see :mod:`seaway.codegen`).
Going through CasADi's ``conic`` interface instead costs about 1.5 ms per solve at
N = 41 in conversions and set-up; this binding passes numpy buffers by pointer.
"""

from __future__ import annotations

import ctypes
import functools
from importlib import resources

import numpy as np

from seaway.codegen import casadi_solver_flags, compile_c

_DP = ctypes.POINTER(ctypes.c_double)
MODES = {"speed_abs": 0, "speed": 1, "balance": 2, "robust": 3}


def _library() -> ctypes.CDLL | None:
    # one translation unit with the mirroring, which seaway_rti_qp calls
    folder = resources.files("seaway.planning").joinpath("csrc")
    src = folder.joinpath("mirror.c").read_text() + folder.joinpath("ocp_qp.c").read_text()
    lib = compile_c(src, "seaway_ocp_qp", casadi_solver_flags("hpipm", "blasfeo"))
    if lib is None:
        return None
    lib.seaway_ocp_create.restype = ctypes.c_void_p
    lib.seaway_ocp_create.argtypes = [ctypes.c_int] * 6 + [ctypes.c_double] * 3
    lib.seaway_ocp_free.argtypes = [ctypes.c_void_p]
    # buffers go by address (ints): ndarray.ctypes.data_as makes a reference cycle per
    # call, whose garbage set off 40 ms garbage-collector passes inside solves
    vp, ci = ctypes.c_void_p, ctypes.c_int
    lib.seaway_rti_qp.restype = ci
    lib.seaway_rti_qp.argtypes = [vp] * 11 + [ci, ci, ctypes.c_double, ci, vp, vp, ci, vp,
                                             vp, vp, vp, vp, ctypes.POINTER(ci), _DP, vp]
    return lib


@functools.cache
def library() -> ctypes.CDLL | None:
    """The compiled binding (built once per process), or None without a C compiler."""
    return _library()


class OcpQP:
    """One QP structure: horizon N, nx states, nu inputs, ng general constraints on
    x_k for k = 1..N, all inputs and x_0 boxed; soft_l1 > 0 softens the general
    constraints with an exact L1 penalty (see csrc/ocp_qp.c)."""

    def __init__(self, N: int, nx: int, nu: int, ng: int, mode: str = "speed",
                 iter_max: int = 40, tol: float = 1e-6, soft_l1: float = 0.0,
                 soft_l2: float = 0.0) -> None:
        lib = library()
        if lib is None:
            raise RuntimeError("the HPIPM binding could not be compiled")
        self.lib, self.N, self.nx, self.nu, self.ng = lib, N, nx, nu, ng
        self._h = lib.seaway_ocp_create(N, nx, nu, ng, MODES[mode], iter_max, tol, soft_l1,
                                        soft_l2)
        self.max_slack = 0.0
        self._slack = ctypes.c_double(0.0)
        self.pi = np.zeros((N, nx))
        self.iterations = 0
        self._iter = ctypes.c_int(0)
        nb = nx + nu
        self._work = np.zeros(N * nb * nb + nx * nx + nb * nb + 4 * nb + ng * (nb + 2))
        self.dw = np.zeros(N * nb + nx)
        self.viol = np.zeros(2)

    def __del__(self) -> None:
        h = getattr(self, "_h", None)
        if h:
            self.lib.seaway_ocp_free(h)
            self._h = None

    def solve_rti(self, H, HN, g, gN, J, f, w, lbw, ubw, hs, m: int, npose: int, eps: float,
                  groups: tuple[np.ndarray, np.ndarray], groups_N: tuple[np.ndarray, np.ndarray]
                  ) -> int:
        """The RTI backend's QP from its stage function's raw outputs (see
        ``seaway_rti_qp`` in csrc/ocp_qp.c): the Hessian blocks are mirrored (eps, index
        groups as (sizes, indices) int32 arrays) and the QP set up and solved in C. The
        step goes to ``self.dw`` (laid out as w), the dynamics multipliers to
        ``self.pi``, the largest gap and half-space violation at w to ``self.viol``.
        Returns HPIPM's status, or -2 for a non-finite Hessian block."""
        status = self.lib.seaway_rti_qp(
            self._h, H.ctypes.data, HN.ctypes.data, g.ctypes.data, gN.ctypes.data,
            J.ctypes.data, f.ctypes.data, w.ctypes.data, lbw.ctypes.data, ubw.ctypes.data,
            hs.ctypes.data, m, npose, eps, len(groups[0]), groups[0].ctypes.data,
            groups[1].ctypes.data, len(groups_N[0]), groups_N[0].ctypes.data,
            groups_N[1].ctypes.data, self._work.ctypes.data, self.dw.ctypes.data,
            self.pi.ctypes.data, ctypes.byref(self._iter), ctypes.byref(self._slack),
            self.viol.ctypes.data)
        self.iterations = int(self._iter.value)
        self.max_slack = float(self._slack.value)
        return int(status)
