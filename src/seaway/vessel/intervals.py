"""Interval inclusion functions derived from the model's CasADi expressions (codac).

The vessel dynamics are written once, as CasADi SX expressions
(:mod:`seaway.vessel.model`). This module turns any SX :class:`casadi.Function`
into an interval inclusion function by replaying its instruction list with
codac's outward-rounded interval operations, so the interval version can never
drift from the numeric one:

- the *natural extension* [f]([x]) evaluates every elementary operation on
  intervals;
- the *centred (mean-value) form* f(c) + [J]([x]) ([x] - c), with c the box
  centre and [J] the natural extension of the symbolic Jacobian, is tighter on
  small boxes (its overestimation shrinks quadratically with the width, the
  natural extension's only linearly);
- :meth:`IntervalFunction.tight` returns the intersection of the two, which is
  still an enclosure.

Boxes cross the API as pairs of numpy arrays ``(lo, hi)``. The first input is
the boxed variable; further inputs may be boxes or plain arrays (points).

Used by chapter 4's thresholds (|f(x) - f(x_hat)| over x in [y - n, y + n]) and
chapter 5's slabs (h_f of (5.15)).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

_FE_TONEAREST = 0


def restore_rounding() -> None:
    """Set the floating-point rounding mode back to round-to-nearest.

    codac 2.1.2 leaves the processor at FE_UPWARD after ``import codac`` and after some
    of its operations (sin, cos): float("0.29") then parses as 0.29000000000000004 and
    every later numpy operation of the process rounds up. Called after the import and
    after every evaluation here.
    """
    try:
        libm = ctypes.CDLL("libm.so.6")
    except OSError:       # not glibc: nothing known to restore
        return
    if libm.fegetround() != _FE_TONEAREST:
        libm.fesetround(_FE_TONEAREST)


import codac  # noqa: E402  (after restore_rounding, which must follow it)

restore_rounding()


def _nearest_after(method):
    @functools.wraps(method)
    def call(*args, **kwargs):
        try:
            return method(*args, **kwargs)
        finally:
            restore_rounding()
    return call

Box = tuple[np.ndarray, np.ndarray]

_UNARY = {
    ca.OP_NEG: "(-{0})", ca.OP_SQ: "sqr({0})", ca.OP_SQRT: "sqrt({0})",
    ca.OP_SIN: "sin({0})", ca.OP_COS: "cos({0})", ca.OP_TAN: "tan({0})",
    ca.OP_FABS: "iabs({0})", ca.OP_EXP: "exp({0})", ca.OP_LOG: "log({0})",
    ca.OP_TANH: "tanh({0})", ca.OP_ATAN: "atan({0})", ca.OP_ASIN: "asin({0})",
    ca.OP_ACOS: "acos({0})", ca.OP_SINH: "sinh({0})", ca.OP_COSH: "cosh({0})",
    ca.OP_TWICE: "(2.0 * {0})", ca.OP_INV: "(1.0 / {0})", ca.OP_ASSIGN: "{0}",
    ca.OP_SIGN: "sign({0})",
}
_BINARY = {
    ca.OP_ADD: "({0} + {1})", ca.OP_SUB: "({0} - {1})", ca.OP_MUL: "({0} * {1})",
    ca.OP_DIV: "({0} / {1})", ca.OP_FMIN: "imin({0}, {1})", ca.OP_FMAX: "imax({0}, {1})",
    ca.OP_ATAN2: "atan2({0}, {1})", ca.OP_POW: "ipow({0}, {1})",
    ca.OP_CONSTPOW: "ipow({0}, {1})",
}


def _ipow(a: codac.Interval, b: codac.Interval) -> codac.Interval:
    if b.is_degenerated() and float(b.mid()).is_integer():
        return codac.pow(a, int(b.mid()))
    return codac.pow(a, b)


_NAMESPACE = {
    "I": codac.Interval, "sqr": codac.sqr, "sqrt": codac.sqrt, "sin": codac.sin,
    "cos": codac.cos, "tan": codac.tan, "iabs": codac.abs, "exp": codac.exp,
    "log": codac.log, "tanh": codac.tanh, "atan": codac.atan, "asin": codac.asin,
    "acos": codac.acos, "sinh": codac.sinh, "cosh": codac.cosh, "sign": codac.sign,
    "imin": codac.min, "imax": codac.max, "atan2": codac.atan2, "ipow": _ipow,
}


def _compile(fun: ca.Function) -> Callable[..., list[list[codac.Interval]]]:
    """Python source replaying ``fun``'s SX algorithm on codac intervals, exec'ed once."""
    if not fun.is_a("SXFunction"):
        fun = fun.expand()
    lines = [f"def _f({', '.join(f'a{i}' for i in range(fun.n_in()))}):"]
    outs = [f"o{j} = [I(0.0)] * {fun.nnz_out(j)}" for j in range(fun.n_out())]
    lines += ["    " + o for o in outs]
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        ins, out = fun.instruction_input(k), fun.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{out[0]} = a{ins[0]}[{ins[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    o{out[0]}[{out[1]}] = w{ins[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{out[0]} = I({fun.instruction_constant(k)!r})")
        elif op in _UNARY:
            lines.append(f"    w{out[0]} = " + _UNARY[op].format(f"w{ins[0]}"))
        elif op in _BINARY:
            lines.append(f"    w{out[0]} = " + _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}"))
        else:
            raise NotImplementedError(
                f"{fun.name()}: CasADi operation {op} has no interval counterpart here")
    lines.append(f"    return [{', '.join(f'o{j}' for j in range(fun.n_out()))}]")
    namespace = dict(_NAMESPACE)
    exec("\n".join(lines), namespace)  # noqa: S102 -- source generated from the model above
    return namespace["_f"]


def _as_intervals(arg: Box | np.ndarray | Sequence[float], n: int) -> list[codac.Interval]:
    if isinstance(arg, tuple) and len(arg) == 2 and np.ndim(arg[0]) == 1:
        lo, hi = (np.asarray(a, dtype=float).ravel() for a in arg)
        if np.any(lo > hi):
            raise ValueError("interval box with lo > hi")
        iv = [codac.Interval(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
    else:
        iv = [codac.Interval(float(a)) for a in np.asarray(arg, dtype=float).ravel()]
    if len(iv) != n:
        raise ValueError(f"expected {n} entries, got {len(iv)}")
    return iv


def _to_box(values: list[codac.Interval]) -> Box:
    return (np.array([v.lb() for v in values]), np.array([v.ub() for v in values]))


class IntervalFunction:
    """Interval inclusion of a CasADi SX function (natural extension, centred form).

    ``fun`` may have several inputs; the first is the one the centred form
    linearizes around. Outputs are returned as boxes of their nonzeros, in
    column-major order (``np.reshape(lo, shape, order="F")`` for matrices).
    """

    def __init__(self, fun: ca.Function) -> None:
        self.fun = fun if fun.is_a("SXFunction") else fun.expand()
        self.n_in = [self.fun.nnz_in(i) for i in range(self.fun.n_in())]
        self._nat = _compile(self.fun)
        restore_rounding()
        ins = [ca.SX.sym(f"a{i}", self.fun.sparsity_in(i)) for i in range(self.fun.n_in())]
        outs = self.fun(*ins)
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        jac = [ca.densify(ca.jacobian(ca.vec(o), ins[0])) for o in outs]
        self._jac = _compile(ca.Function(f"{self.fun.name()}_jac", ins, jac))

    @_nearest_after
    def natural(self, *args: Box | np.ndarray) -> list[Box]:
        """The natural interval extension [f]([x], ...)."""
        iv = [_as_intervals(a, n) for a, n in zip(args, self.n_in, strict=True)]
        return [_to_box(o) for o in self._nat(*iv)]

    @_nearest_after
    def centered(self, *args: Box | np.ndarray) -> list[Box]:
        """The centred form f(c, ...) + [J]([x], ...) ([x] - c), c = mid([x])."""
        iv = [_as_intervals(a, n) for a, n in zip(args, self.n_in, strict=True)]
        c = [x.mid() for x in iv[0]]
        iv_c = [[codac.Interval(v) for v in c], *iv[1:]]
        # f at the centre, itself enclosed (outward rounding; other boxed inputs stay boxes)
        f_c = self._nat(*iv_c)
        jacs = self._jac(*iv)
        dx = [x - codac.Interval(m) for x, m in zip(iv[0], c, strict=True)]
        n0 = len(dx)
        out = []
        for fc, jac in zip(f_c, jacs, strict=True):
            rows = len(fc)
            res = list(fc)
            for j in range(n0):                     # jac is column-major (rows x n0)
                for r in range(rows):
                    res[r] = res[r] + jac[j * rows + r] * dx[j]
            out.append(_to_box(res))
        return out

    def tight(self, *args: Box | np.ndarray) -> list[Box]:
        """Intersection of the natural extension and the centred form."""
        out = []
        for (lo1, hi1), (lo2, hi2) in zip(self.natural(*args), self.centered(*args),
                                          strict=True):
            out.append((np.maximum(lo1, lo2), np.minimum(hi1, hi2)))
        return out


def box_width(box: Box) -> np.ndarray:
    """Per-entry width hi - lo."""
    return box[1] - box[0]
