"""CasADi functions as compiled C: batch evaluation over many configurations, and
functions with their derivatives in one cached library.

A scalar CasADi function ``f(q) -> (out_1, ...)`` is turned into C by CasADi's code
generator, wrapped in an OpenMP loop over configurations (:class:`BatchFunction`), or
compiled together with functions derived from it (:func:`compiled_functions`,
:func:`compiled_function_sets`; :func:`twice_differentiable`: with the derivatives CasADi's
own AD looks up), by :mod:`planner.model.compiler` into the compile cache
(:mod:`planner.model.cache`: a private directory, each library loaded only if it
matches the digest recorded when it was compiled), keyed by a hash of what is compiled.
Where no compiler is found, CasADi's interpreter is used instead.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import inspect
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from planner.model import cache
from planner.model.compiler import Job, build_libraries, compile_library, find_compiler, unloadable, unwritable

_LOOP = r"""
#include <stdlib.h>
#ifdef _OPENMP
#include <omp.h>
#endif
int {name}_batch(const casadi_real* x, casadi_real* y, long long npts, long long nin,
                 long long nout, int nthreads) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  {name}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  int failed = 0;
  #pragma omp parallel num_threads(nthreads) reduction(|:failed)
  {{
    const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 0 ? sz_arg : 1));
    casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 0 ? sz_res : 1));
    casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
    casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
    long long k;
    #pragma omp for schedule(static)
    for (k = 0; k < npts; ++k) {{
      arg[0] = x + k * nin;
      {res_assign}
      if ({name}(arg, res, iw, w, 0)) failed = 1;
    }}
    free(arg); free(res); free(iw); free(w);
  }}
  return failed;
}}
"""


class BatchFunction:
    """Evaluate a one-input CasADi function at many points.

    Parameters
    ----------
    fun : casadi.Function
        One dense column-vector input (nin,), any number of dense outputs.
    threads : int, optional
        Worker threads; default: the number of CPUs.

    Calling ``bf(x)`` with ``x`` of shape (N, nin) returns a tuple of arrays of shape
    (N, rows, cols) per output (column vectors give (N, rows)).
    """

    def __init__(self, fun: ca.Function, threads: int | None = None, compile: bool = True):
        self.fun = fun
        self.nin = fun.size1_in(0)
        self.shapes = [fun.size_out(i) for i in range(fun.n_out())]
        self.nout = sum(r * c for r, c in self.shapes)
        self.threads = threads or os.cpu_count() or 1
        self._lib = None
        self.compiled = False
        if compile and find_compiler():
            self._lib = self._build()
            self.compiled = True

    def _build(self):
        name = self.fun.name()
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_real": "double"})
            cg.add(self.fun)
            cg.generate(tmp + os.sep)
            src = Path(tmp, f"{name}.c").read_text()
        offsets, off = [], 0
        for r, c in self.shapes:
            offsets.append(off)
            off += r * c
        res_assign = " ".join(f"res[{i}] = y + k * nout + {o};" for i, o in enumerate(offsets))
        src += _LOOP.format(name=name, res_assign=res_assign)
        lib = compile_library(src, name, ("-O3", "-fopenmp"))
        try:
            fn = getattr(ctypes.CDLL(str(lib)), f"{name}_batch")
        except (OSError, AttributeError) as exc:
            raise unloadable(lib, exc) from None
        fn.restype = ctypes.c_int
        fn.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_longlong,
            ctypes.c_longlong,
            ctypes.c_longlong,
            ctypes.c_int,
        ]
        return fn

    def raw(self, x: np.ndarray) -> np.ndarray:
        """Outputs packed per point: (N, nout), each output flattened column-major."""
        x = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))
        if x.shape[1] != self.nin:
            raise ValueError(f"expected points of length {self.nin}, got shape {x.shape}")
        npts = x.shape[0]
        y = np.empty((npts, self.nout))
        if self._lib is not None:
            if self._lib(x.ctypes.data, y.ctypes.data, npts, self.nin, self.nout, self.threads):
                raise RuntimeError(f"{self.fun.name()}: evaluation failed")
            return y
        chunk = 4096
        fmap = self.fun.map(chunk, "thread", self.threads)
        for s in range(0, npts, chunk):
            xs = x[s : s + chunk]
            pad = chunk - xs.shape[0]
            outs = fmap(np.vstack([xs, np.repeat(xs[-1:], pad, axis=0)]).T if pad else xs.T)
            outs = outs if isinstance(outs, tuple) else (outs,)
            cols = []
            for (r, c), o in zip(self.shapes, outs):
                o = np.asarray(o).reshape(r, chunk, c)  # map stacks the per-point outputs horizontally
                cols.append(o.transpose(1, 2, 0).reshape(chunk, r * c))  # column-major flatten
            y[s : s + chunk] = np.hstack(cols)[: xs.shape[0]]
        return y

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        y = self.raw(x)
        out, off = [], 0
        for r, c in self.shapes:
            block = y[:, off : off + r * c].reshape(-1, c, r).transpose(0, 2, 1)
            out.append(block[:, :, 0] if c == 1 else block)
            off += r * c
        return tuple(out)


def compiled_functions(
    base: ca.Function, derived: Callable[[ca.Function], list[ca.Function]], flags: tuple[str, ...] = ("-O1",)
) -> list[ca.Function]:
    """``base`` and the functions ``derived(base)`` compiled into one cached shared library.

    Returns them in that order, each loaded back with ``casadi.external`` under its own
    name; a function named ``jac_<base name>`` (``base.jacobian()``) makes ``base``
    differentiable inside a CasADi graph, as CasADi looks derivatives up in the library
    by name. The library is keyed by ``base`` (serialised), the source text of
    ``derived`` and of its module's functions it calls (:func:`derivation_source`), the
    CasADi version and the flags: ``derived`` must be a deterministic function of
    ``base``; it is called (its symbolic derivatives built) only when the library is not
    cached. The names of the derived functions are stored next to the library. Without a
    C compiler the functions are returned as they are (interpreted by CasADi's VM).

    ``-O1`` because these are large straight-line functions (second derivatives of the
    momentum matrices): ``-O3`` compiles several times longer for little speed.
    """
    return compiled_function_sets([(base, derived, flags)])[0]


def ad_derivatives(base: ca.Function) -> list[ca.Function]:
    """The derivative functions CasADi's own AD looks up by name in ``base``'s library, so
    that the loaded ``base`` is differentiable twice inside any CasADi graph: the
    Jacobian (``jac_<name>``), one forward and one reverse sweep (``fwd1_<name>``,
    ``adj1_<name>``) and the reverse sweep's Jacobian (``jac_adj1_<name>``), from which
    CasADi takes a Hessian of the Lagrangian (the gradient by the reverse sweep, then its
    Jacobian) without differentiating ``base`` itself again."""
    adjoint = base.reverse(1)
    return [base.jacobian(), base.forward(1), adjoint, adjoint.jacobian()]


def twice_differentiable(bases: list[ca.Function], flags: tuple[str, ...] = ("-O1",)) -> list[ca.Function]:
    """Each of ``bases`` compiled with :func:`ad_derivatives` (the libraries not cached yet
    at once) and loaded back: functions that CasADi evaluates, and differentiates to
    second order, in compiled C, so that a problem built of their calls (an ``nlpsol`` on
    an MX graph, for IPOPT or FATROP) needs no derivatives of its own beyond the small
    graph around them. Without a C compiler, ``bases`` as they are (CasADi's VM)."""
    sets = compiled_function_sets([(base, ad_derivatives, flags) for base in bases])
    return [funs[0] for funs in sets]


def compiled_function_sets(requests: list[tuple]) -> list[list[ca.Function]]:
    """:func:`compiled_functions` of each ``(base, derived, flags)`` in ``requests``; the
    libraries not cached yet compile at once (:func:`planner.model.compiler.build_libraries`).

    Their locks are taken in one order (by path) in every process, so two callers that
    need overlapping sets wait for each other's compiles instead of deadlocking.
    """
    entries = [_library_of(base, derived, flags) for base, derived, flags in requests]
    missing = {lib: k for k, (lib, index) in enumerate(entries) if not cache.trusted(lib, index)}
    if missing and not find_compiler():  # CasADi's VM for what is not cached
        return [
            [base, *derived(base)] if lib in missing else _load(lib, index)
            for (base, derived, _), (lib, index) in zip(requests, entries)
        ]
    if missing:
        with contextlib.ExitStack() as locks:
            for lib in sorted(missing):
                locks.enter_context(cache.lock(lib))
            jobs = [
                _library_job(requests[k], *entries[k])
                for lib, k in missing.items()
                if not cache.trusted(*entries[k])  # not compiled meanwhile by another process
            ]
            build_libraries(jobs)
    return [_load(lib, index) for lib, index in entries]


def _library_of(base: ca.Function, derived: Callable, flags: tuple[str, ...]) -> tuple[Path, Path]:
    """The cache's library of ``base`` and ``derived(base)`` and its name index."""
    # the key covers what is compiled: ``base`` and the code of ``derived`` (its source
    # text), so a changed derivation never reuses an old library
    text = base.serialize() + derivation_source(derived) + ca.__version__ + " ".join(flags) + cache.CACHE_FORMAT
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    lib = cache.cache_dir() / f"{base.name()}_{key}.so"
    return lib, lib.with_suffix(".names")


def _load(lib: Path, index: Path) -> list[ca.Function]:
    try:
        return [ca.external(n, str(lib)) for n in index.read_text().split()]
    except (OSError, RuntimeError) as exc:
        raise unloadable(lib, exc) from None


def derivation_source(derived: Callable) -> str:
    """The source text of ``derived`` and of every function of its own module it calls by
    name, directly or through those: what a compiled library of its derivatives is keyed by."""
    seen, todo, parts = {derived}, [derived], []
    while todo:
        fun = todo.pop(0)
        parts.append(inspect.getsource(fun))
        for name in fun.__code__.co_names:
            helper = fun.__globals__.get(name)
            if inspect.isfunction(helper) and helper.__module__ == derived.__module__ and helper not in seen:
                seen.add(helper)
                todo.append(helper)
    return "".join(parts)


def _library_job(request: tuple, lib: Path, index: Path) -> Job:
    """The C source of ``base`` and ``derived(base)``, with the name index written first."""
    base, derived, flags = request
    funs = [base, *derived(base)]
    name = base.name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_real": "double"})
        for f in funs:
            cg.add(f)
        cg.generate(tmp + os.sep)
        src = Path(tmp, f"{name}.c").read_text()
    try:
        cache.write_private(index, "\n".join(f.name() for f in funs))
    except OSError as exc:
        raise unwritable(index, exc) from None
    return Job(src, lib, flags)
