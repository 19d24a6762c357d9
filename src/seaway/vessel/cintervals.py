"""Compiled interval inclusion of a CasADi SX function (natural extension and centred form).

:class:`seaway.vessel.intervals.IntervalFunction` replays a CasADi SX instruction
list on codac intervals in Python: exact and general, but about 0.7 ms for the
natural extension of the RK4 drift f and 3 ms for its centred form (one sub-step),
more than the whole set-membership update may take. This module replays the *same*
instruction list as generated C code (compiled once with :func:`seaway.codegen.compile_c`
and cached), with outward rounding: every operation is evaluated in round-to-nearest
and its result widened by one ulp each way (two for sin and cos), which encloses the
exact result because IEEE arithmetic is correctly rounded (and glibc's sin/cos are
accurate to < 1 ulp). The results agree with codac's to a few ulps; the tests
compare them. Where no C compiler is available, :class:`CompiledIntervalFunction`
falls back to codac's :class:`IntervalFunction` (same enclosures, slower).

codac is imported only for that fallback: importing codac, and evaluating some of
its functions (sin, cos), leaves the processor's rounding mode at "upward" (measured
with codac 2.1.2: fegetround() = FE_UPWARD after ``import codac``, so that
float("0.29") parses as 0.29000000000000004 and every later numpy operation in the
process rounds up). The fallback restores round-to-nearest after each call
(:func:`restore_rounding`).

Supported operations: + - * / neg sq sqrt twice sin cos fabs sign assign const (those
of the vessel model); others raise :class:`NotImplementedError`, and the caller
may fall back to codac.
"""

from __future__ import annotations

import ctypes
import logging

import casadi as ca
import numpy as np

from seaway.codegen import compile_c
from seaway.vessel.intervals import restore_rounding

log = logging.getLogger(__name__)

Box = tuple[np.ndarray, np.ndarray]


class _CodacFallback:
    """codac's IntervalFunction, restoring the rounding mode after every call."""

    def __init__(self, fun: ca.Function) -> None:
        from seaway.vessel.intervals import IntervalFunction

        try:
            self._f = IntervalFunction(fun)
        finally:
            restore_rounding()

    def __getattr__(self, name: str):
        method = getattr(self._f, name)

        def call(*args):
            try:
                return method(*args)
            finally:
                restore_rounding()
        return call

_PRELUDE = r"""
#include <math.h>
typedef struct { double lo, hi; } iv;
static inline double dn(double x) { return nextafter(x, -INFINITY); }
static inline double up(double x) { return nextafter(x, INFINITY); }
static inline iv mk(double lo, double hi) { iv r; r.lo = lo; r.hi = hi; return r; }
static inline iv i_add(iv a, iv b) { return mk(dn(a.lo + b.lo), up(a.hi + b.hi)); }
static inline iv i_sub(iv a, iv b) { return mk(dn(a.lo - b.hi), up(a.hi - b.lo)); }
static inline iv i_neg(iv a) { return mk(-a.hi, -a.lo); }
static inline iv i_twice(iv a) { return mk(2.0 * a.lo, 2.0 * a.hi); }
static inline iv i_mul(iv a, iv b) {
  double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
  double lo = fmin(fmin(p1, p2), fmin(p3, p4)), hi = fmax(fmax(p1, p2), fmax(p3, p4));
  return mk(dn(lo), up(hi));
}
static inline iv i_div(iv a, iv b) {
  if (b.lo <= 0.0 && b.hi >= 0.0) return mk(-INFINITY, INFINITY);
  double p1 = a.lo / b.lo, p2 = a.lo / b.hi, p3 = a.hi / b.lo, p4 = a.hi / b.hi;
  double lo = fmin(fmin(p1, p2), fmin(p3, p4)), hi = fmax(fmax(p1, p2), fmax(p3, p4));
  return mk(dn(lo), up(hi));
}
static inline iv i_sq(iv a) {
  double l2 = a.lo * a.lo, h2 = a.hi * a.hi;
  if (a.lo >= 0.0) return mk(dn(l2), up(h2));
  if (a.hi <= 0.0) return mk(dn(h2), up(l2));
  return mk(0.0, up(fmax(l2, h2)));
}
static inline iv i_sqrt(iv a) {
  double lo = a.lo > 0.0 ? dn(sqrt(a.lo)) : 0.0;
  return mk(lo > 0.0 ? lo : 0.0, up(sqrt(a.hi > 0.0 ? a.hi : 0.0)));
}
static inline iv i_fabs(iv a) {
  if (a.lo >= 0.0) return a;
  if (a.hi <= 0.0) return mk(-a.hi, -a.lo);
  return mk(0.0, fmax(-a.lo, a.hi));
}
static inline iv i_sign(iv a) {
  return mk(a.lo > 0.0 ? 1.0 : (a.lo == 0.0 ? 0.0 : -1.0),
            a.hi < 0.0 ? -1.0 : (a.hi == 0.0 ? 0.0 : 1.0));
}
static const double TWO_PI = 6.283185307179586;
/* does [a, b] contain c + 2 k pi for some integer k? (a tiny slack: widening is safe) */
static inline int hits(double a, double b, double c) {
  double k = ceil((a - c) / TWO_PI - 1e-12);
  return c + k * TWO_PI <= b + 1e-12;
}
static inline iv clamp1(double lo, double hi) {
  return mk(lo < -1.0 ? -1.0 : lo, hi > 1.0 ? 1.0 : hi);
}
static inline iv i_sin(iv a) {
  if (!(a.hi - a.lo < TWO_PI)) return mk(-1.0, 1.0);
  double s1 = sin(a.lo), s2 = sin(a.hi);
  double lo = fmin(s1, s2), hi = fmax(s1, s2);
  if (hits(a.lo, a.hi, 1.5707963267948966)) hi = 1.0;
  if (hits(a.lo, a.hi, -1.5707963267948966)) lo = -1.0;
  return clamp1(dn(dn(lo)), up(up(hi)));
}
static inline iv i_cos(iv a) {
  if (!(a.hi - a.lo < TWO_PI)) return mk(-1.0, 1.0);
  double c1 = cos(a.lo), c2 = cos(a.hi);
  double lo = fmin(c1, c2), hi = fmax(c1, c2);
  if (hits(a.lo, a.hi, 0.0)) hi = 1.0;
  if (hits(a.lo, a.hi, 3.141592653589793)) lo = -1.0;
  return clamp1(dn(dn(lo)), up(up(hi)));
}
"""

_UNARY = {ca.OP_NEG: "i_neg", ca.OP_SQ: "i_sq", ca.OP_SQRT: "i_sqrt", ca.OP_TWICE: "i_twice",
          ca.OP_SIN: "i_sin", ca.OP_COS: "i_cos", ca.OP_FABS: "i_fabs", ca.OP_SIGN: "i_sign",
          ca.OP_ASSIGN: ""}
_BINARY = {ca.OP_ADD: "i_add", ca.OP_SUB: "i_sub", ca.OP_MUL: "i_mul", ca.OP_DIV: "i_div"}


def interval_c_source(fun: ca.Function, name: str) -> str:
    """C source of ``void name(const double *lo, const double *hi, double *olo, double *ohi)``
    evaluating the natural interval extension of ``fun``; inputs and outputs are the
    concatenated nonzeros of all of ``fun``'s inputs and outputs."""
    if not fun.is_a("SXFunction"):
        fun = fun.expand()
    in_off = np.concatenate([[0], np.cumsum([fun.nnz_in(i) for i in range(fun.n_in())])])
    out_off = np.concatenate([[0], np.cumsum([fun.nnz_out(j) for j in range(fun.n_out())])])
    nw = fun.sz_w()
    body = [f"void {name}(const double *lo, const double *hi, double *olo, double *ohi) {{",
            f"  iv w[{max(nw, 1)}];"]
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        ins, out = fun.instruction_input(k), fun.instruction_output(k)
        if op == ca.OP_INPUT:
            idx = int(in_off[ins[0]] + ins[1])
            body.append(f"  w[{out[0]}] = mk(lo[{idx}], hi[{idx}]);")
        elif op == ca.OP_OUTPUT:
            idx = int(out_off[out[0]] + out[1])
            body.append(f"  olo[{idx}] = w[{ins[0]}].lo; ohi[{idx}] = w[{ins[0]}].hi;")
        elif op == ca.OP_CONST:
            c = float(fun.instruction_constant(k))
            body.append(f"  w[{out[0]}] = mk({c!r}, {c!r});")
        elif op in _UNARY:
            body.append(f"  w[{out[0]}] = {_UNARY[op]}(w[{ins[0]}]);")
        elif op in _BINARY:
            body.append(f"  w[{out[0]}] = {_BINARY[op]}(w[{ins[0]}], w[{ins[1]}]);")
        else:
            raise NotImplementedError(f"{fun.name()}: CasADi operation {op} has no compiled "
                                      "interval counterpart here")
    body.append("}")
    return _PRELUDE + "\n".join(body) + "\n"


class _Compiled:
    """One compiled natural extension: boxes of concatenated inputs -> box of outputs."""

    def __init__(self, fun: ca.Function, name: str) -> None:
        lib = compile_c(interval_c_source(fun, name), name)
        if lib is None:
            raise RuntimeError(f"could not compile {name}")
        self._f = getattr(lib, name)
        self._f.restype = None
        self.n_in = sum(fun.nnz_in(i) for i in range(fun.n_in()))
        self.n_out = sum(fun.nnz_out(j) for j in range(fun.n_out()))
        self._lo, self._hi = np.zeros(self.n_in), np.zeros(self.n_in)
        self._olo, self._ohi = np.zeros(self.n_out), np.zeros(self.n_out)
        p = ctypes.POINTER(ctypes.c_double)
        self._args = [a.ctypes.data_as(p) for a in (self._lo, self._hi, self._olo, self._ohi)]

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> Box:
        self._lo[:] = lo
        self._hi[:] = hi
        self._f(*self._args)
        return self._olo.copy(), self._ohi.copy()


def _flatten(args: tuple[Box | np.ndarray, ...], sizes: list[int]) -> Box:
    los, his = [], []
    for a, n in zip(args, sizes, strict=True):
        if isinstance(a, tuple) and len(a) == 2 and np.ndim(a[0]) == 1:
            lo, hi = (np.asarray(v, dtype=float).ravel() for v in a)
        else:
            lo = hi = np.asarray(a, dtype=float).ravel()
        if lo.size != n or hi.size != n:
            raise ValueError(f"expected {n} entries, got {lo.size}")
        if np.any(lo > hi):
            raise ValueError("interval box with lo > hi")
        los.append(lo)
        his.append(hi)
    return np.concatenate(los), np.concatenate(his)


def interval_matvec(j_lo: np.ndarray, j_hi: np.ndarray, d_lo: np.ndarray,
                    d_hi: np.ndarray) -> Box:
    """Outward-rounded enclosure of [J] [d] for an interval matrix and interval vector."""
    p = np.stack([j_lo * d_lo, j_lo * d_hi, j_hi * d_lo, j_hi * d_hi])
    lo, hi = p.min(axis=0), p.max(axis=0)
    # each product and the k-term sum carry at most k+1 roundings of the largest term
    k = j_lo.shape[1]
    slack = (k + 1) * np.finfo(float).eps * np.abs(p).max(axis=0).sum(axis=1)
    return lo.sum(axis=1) - slack, hi.sum(axis=1) + slack


class CompiledIntervalFunction:
    """Natural extension and centred form of an SX function, in compiled C.

    Same interface as :class:`seaway.vessel.intervals.IntervalFunction` (boxes as
    ``(lo, hi)`` pairs; the first input is the one the centred form linearizes
    about; a list of output boxes), with codac's class as the fallback.
    """

    def __init__(self, fun: ca.Function, name: str | None = None) -> None:
        self.fun = fun if fun.is_a("SXFunction") else fun.expand()
        self.n_in = [self.fun.nnz_in(i) for i in range(self.fun.n_in())]
        self.n_out = [self.fun.nnz_out(j) for j in range(self.fun.n_out())]
        name = name or f"iv_{self.fun.name()}"
        ins = [ca.SX.sym(f"a{i}", self.fun.sparsity_in(i)) for i in range(self.fun.n_in())]
        outs = self.fun(*ins)
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        jac = [ca.densify(ca.jacobian(ca.vec(o), ins[0])) for o in outs]
        jfun = ca.Function(f"{self.fun.name()}_jac", ins, jac)
        self.backend = "c"
        try:
            self._nat = _Compiled(self.fun, name)
            self._jac = _Compiled(jfun, name + "_jac")
        except (RuntimeError, NotImplementedError) as exc:
            log.warning("compiled intervals unavailable for %s (%s): using codac", name, exc)
            self.backend = "codac"
            self._codac = _CodacFallback(self.fun)

    def _split(self, lo: np.ndarray, hi: np.ndarray) -> list[Box]:
        off = np.concatenate([[0], np.cumsum(self.n_out)])
        return [(lo[a:b], hi[a:b]) for a, b in zip(off[:-1], off[1:], strict=True)]

    def natural(self, *args: Box | np.ndarray) -> list[Box]:
        """The natural interval extension [f]([x], ...)."""
        if self.backend == "codac":
            return self._codac.natural(*args)
        return self._split(*self._nat(*_flatten(args, self.n_in)))

    def centered(self, *args: Box | np.ndarray) -> list[Box]:
        """The centred (mean-value) form f(c, ...) + [J]([x], ...) ([x] - c), c = mid([x])."""
        if self.backend == "codac":
            return self._codac.centered(*args)
        lo, hi = _flatten(args, self.n_in)
        n0 = self.n_in[0]
        c = 0.5 * (lo[:n0] + hi[:n0])
        clo, chi = lo.copy(), hi.copy()
        clo[:n0] = chi[:n0] = c
        f_c = self._split(*self._nat(clo, chi))
        j_lo, j_hi = self._jac(lo, hi)
        d_lo, d_hi = np.nextafter(lo[:n0] - c, -np.inf), np.nextafter(hi[:n0] - c, np.inf)
        out, pos = [], 0
        for (flo, fhi), rows in zip(f_c, self.n_out, strict=True):
            size = rows * n0
            jl = j_lo[pos:pos + size].reshape(n0, rows).T      # column-major Jacobian
            jh = j_hi[pos:pos + size].reshape(n0, rows).T
            pos += size
            mlo, mhi = interval_matvec(jl, jh, d_lo, d_hi)
            out.append((np.nextafter(flo + mlo, -np.inf), np.nextafter(fhi + mhi, np.inf)))
        return out

    def tight(self, *args: Box | np.ndarray) -> list[Box]:
        """Intersection of the natural extension and the centred form."""
        return [(np.maximum(a[0], b[0]), np.minimum(a[1], b[1]))
                for a, b in zip(self.natural(*args), self.centered(*args), strict=True)]
