"""Compiled CasADi functions called from numpy with little overhead.

``compiled(fun)`` generates C code for a CasADi Function, compiles it once with
the system C compiler into a cache folder (``$SEAWAY_CACHE`` or
``~/.cache/seaway``), keyed by a hash of the function's serialization, and
returns a callable taking and returning numpy arrays through ctypes. Where no
compiler is found, or compilation fails, it falls back to the CasADi Function
itself (same numbers, slower calls) and logs why.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

log = logging.getLogger(__name__)

_INT = ctypes.c_longlong          # casadi_int in generated code
_REAL_P = ctypes.POINTER(ctypes.c_double)


def cache_dir() -> Path:
    root = os.environ.get("SEAWAY_CACHE") or Path.home() / ".cache" / "seaway"
    return Path(root)


def _compiler() -> str | None:
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


class CompiledFunction:
    """A compiled CasADi function: dense numpy inputs in, dense numpy outputs out."""

    def __init__(self, fun: ca.Function, lib: ctypes.CDLL) -> None:
        self.fun = fun
        self._lib = lib
        name = fun.name()
        self._f = getattr(self._lib, name)
        self._f.restype = ctypes.c_int
        # functions that hold memory (e.g. calls to QP solvers) must be checked out
        self._mem = 0
        if hasattr(self._lib, f"{name}_incref"):
            getattr(self._lib, f"{name}_incref")()
        if hasattr(self._lib, f"{name}_checkout"):
            checkout = getattr(self._lib, f"{name}_checkout")
            checkout.restype = ctypes.c_int
            self._mem = int(checkout())
        work = getattr(self._lib, f"{name}_work")
        sz = [_INT() for _ in range(4)]
        work(*[ctypes.byref(s) for s in sz])
        n_arg, n_res, n_iw, n_w = (int(s.value) for s in sz)
        self._iw = (_INT * max(n_iw, 1))()
        self._w = np.zeros(max(n_w, 1))
        self._in_shapes = [fun.size_in(i) for i in range(fun.n_in())]
        self._out_shapes = [fun.size_out(i) for i in range(fun.n_out())]
        self._arg = (_REAL_P * max(n_arg, 1))()
        self._res = (_REAL_P * max(n_res, 1))()
        self._ins = [np.zeros(r * c) for r, c in self._in_shapes]
        self._outs = [np.zeros(r * c) for r, c in self._out_shapes]
        for i, a in enumerate(self._ins):
            self._arg[i] = a.ctypes.data_as(_REAL_P)
        for i, o in enumerate(self._outs):
            self._res[i] = o.ctypes.data_as(_REAL_P)
        self._wp = self._w.ctypes.data_as(_REAL_P)
        self._vec_in = [c == 1 for _, c in self._in_shapes]
        self._single = len(self._outs) == 1

    def call_raw(self, *args) -> list[np.ndarray]:
        """Evaluate; the outputs are the function's own flat buffers, each output in
        column-major order, overwritten by the next call (no copies)."""
        for buf, a, vec in zip(self._ins, args, self._vec_in, strict=True):
            buf[:] = a if vec else np.asarray(a, dtype=float).ravel(order="F")
        if self._f(self._arg, self._res, self._iw, self._wp, self._mem) != 0:
            raise RuntimeError(f"compiled function {self.fun.name()} failed")
        return self._outs

    def __call__(self, *args) -> np.ndarray | tuple[np.ndarray, ...]:
        self.call_raw(*args)
        outs = [o.copy() if c == 1 else o.reshape(c, r).T.copy()
                for o, (r, c) in zip(self._outs, self._out_shapes, strict=True)]
        return outs[0] if self._single else tuple(outs)


def casadi_solver_flags(*libs: str) -> list[str]:
    """Compiler flags to build generated code that calls solvers bundled in the CasADi
    wheel (e.g. ``casadi_solver_flags("hpipm", "blasfeo")``): its headers and libraries."""
    root = Path(ca.__file__).resolve().parent
    return [f"-I{root / 'include'}", f"-L{root}", f"-Wl,-rpath,{root}",
            *[f"-l{lib}" for lib in libs]]


def compile_c(source: str, name: str, flags: list[str] | None = None) -> ctypes.CDLL | None:
    """Compile C source text into a cached shared library; None if that is impossible."""
    flags = list(flags or [])
    cc = _compiler()
    if cc is None or os.environ.get("SEAWAY_NO_COMPILE"):
        return None
    key = hashlib.sha256((source + " ".join(flags)).encode()).hexdigest()[:16]
    folder = cache_dir()
    lib = folder / f"{name}_{key}.so"
    if not lib.is_file():
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder) as tmp:
                cfile = Path(tmp) / f"{name}.c"
                cfile.write_text(source)
                out = Path(tmp) / lib.name
                subprocess.run([cc, "-O2", "-fPIC", "-shared", "-o", str(out), str(cfile),
                                *flags, "-lm"], check=True, capture_output=True, timeout=300)
                os.replace(out, lib)        # atomic: parallel runs never see a partial file
        except (OSError, subprocess.SubprocessError) as exc:
            log.warning("compiling %s failed (%s)", name, exc)
            return None
    try:
        return ctypes.CDLL(str(lib))
    except OSError as exc:
        log.warning("loading %s failed (%s)", lib, exc)
        return None


def compiled(fun: ca.Function, flags: list[str] | None = None) -> Callable[..., np.ndarray]:
    """A fast numpy-callable version of ``fun`` (see the module docstring).

    ``flags`` are extra compiler/linker flags (see :func:`casadi_solver_flags`).
    """
    fun = _dense(fun)
    gen = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
    gen.add(fun)
    lib = compile_c(gen.dump(), fun.name(), flags)
    if lib is None:
        log.info("no compiled %s: using CasADi's interpreter", fun.name())
        return interpreted(fun)
    return CompiledFunction(fun, lib)


class QuietCOutput:
    """Silence what C/C++ code prints to the process's stdout and stderr (file
    descriptors 1 and 2) inside the block; CasADi's HPIPM interface dumps whole
    problems there when a QP fails."""

    def __enter__(self) -> QuietCOutput:
        import sys

        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(AttributeError, ValueError):
                stream.flush()
        self._null = os.open(os.devnull, os.O_WRONLY)
        self._saved = [os.dup(1), os.dup(2)]
        os.dup2(self._null, 1)
        os.dup2(self._null, 2)
        return self

    def __exit__(self, *exc) -> None:
        os.dup2(self._saved[0], 1)
        os.dup2(self._saved[1], 2)
        for fd in (*self._saved, self._null):
            os.close(fd)


def _dense(fun: ca.Function) -> ca.Function:
    """The same function with dense inputs and outputs (Jacobians are often sparse)."""
    dense = all(fun.sparsity_in(i).is_dense() for i in range(fun.n_in())) and all(
        fun.sparsity_out(i).is_dense() for i in range(fun.n_out()))
    if dense:
        return fun
    ins = fun.sx_in() if fun.is_a("SXFunction") else fun.mx_in()
    ins = [type(a).sym(fun.name_in(i), *a.shape) for i, a in enumerate(ins)]
    outs = [ca.densify(o) for o in fun.call(ins)]
    return ca.Function(f"{fun.name()}_dense", ins, outs, fun.name_in(), fun.name_out())


def interpreted(fun: ca.Function) -> Callable[..., np.ndarray]:
    def call(*args):
        outs = fun(*args)
        if isinstance(outs, tuple | list):
            return tuple(np.asarray(o).squeeze(axis=1) if o.shape[1] == 1 else np.asarray(o)
                         for o in outs)
        a = np.asarray(outs)
        return a.ravel() if a.shape[1] == 1 else a

    return call
