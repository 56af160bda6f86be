"""Compiled batch evaluation of CasADi functions over many configurations.

A scalar CasADi function ``f(q) -> (out_1, ...)`` is turned into C by CasADi's code
generator, wrapped in an OpenMP loop over configurations and compiled once with the
machine's C compiler into the compile cache (:mod:`planner.model.cache`: a private
directory, each library loaded only if it matches the digest recorded when it was
compiled), keyed by a hash of the source. Where no compiler is found, the interpreter
(``Function.map`` with threads) is used instead.
"""

from __future__ import annotations

import ctypes
import hashlib
import inspect
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from planner.errors import CacheError, PlannerError
from planner.model import cache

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


def unloadable(lib: Path, exc: Exception) -> CacheError:
    """The one line for a trusted cache entry that still cannot be used (no library, or
    without the expected symbol)."""
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return CacheError(f"{lib}: the compile cache's entry cannot be loaded ({first}); remove it to rebuild")


def _unwritable(where: Path, exc: OSError) -> CacheError:
    """The one line for a cache entry that could not be written (a full disk, a quota)."""
    return CacheError(
        f"{where}: cannot write the compile cache's entry ({exc.strerror or exc}); free space or set PLANNER_CACHE"
    )


def find_compiler() -> str | None:
    """Path of a C compiler (``$CC``, gcc, cc, clang) or None."""
    for cand in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def compile_library(src, name: str, flags: tuple[str, ...], key: str | None = None) -> Path:
    """Compile C source into ``cache_dir()/name_<key>.so`` unless it is cached already.

    Parameters
    ----------
    src : str, or a callable returning it (called only when the library has to be built)
    name : library name prefix
    flags : compiler flags, e.g. ("-O3", "-fopenmp")
    key : cache key; default: a hash of the source and the flags (``src`` must be a str)

    Returns
    -------
    Path of the shared library, trusted by :func:`planner.model.cache.trusted`. Raises
    PlannerError (one line: the C file and the compiler's first error line) if there is
    no compiler or the compilation fails, CacheError if the cache holds a library this
    package did not write.
    """
    if key is None:
        key = hashlib.sha256((src + " ".join(flags) + cache.CACHE_FORMAT).encode()).hexdigest()[:16]
    lib = cache.cache_dir() / f"{name}_{key}.so"
    if cache.trusted(lib):
        return lib
    with cache.lock(lib):
        if not cache.trusted(lib):  # not compiled meanwhile by another process
            _build_library(src() if callable(src) else src, lib, flags)
    return lib


def _build_library(src: str, lib: Path, flags: tuple[str, ...]) -> None:
    """Compile ``src`` and install it as ``lib`` (with its digest); the caller holds the lock."""
    compiler = find_compiler()
    if compiler is None:
        raise PlannerError(f"{lib.name}: no C compiler found ($CC, gcc, cc, clang)")
    # unique temporaries and an atomic rename: a loader never sees a partial library
    try:
        fd, cname = tempfile.mkstemp(prefix=f".{lib.stem}.", suffix=".c", dir=lib.parent)
    except OSError as exc:
        raise _unwritable(lib.parent, exc) from None
    cfile, tmp_lib = Path(cname), Path(cname).with_suffix(".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        cmd = [compiler, *flags, "-fPIC", "-shared", str(cfile), "-o", str(tmp_lib), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        which = f"the C compiler {compiler}" + (" ($CC)" if os.environ.get("CC") else "")
        if done.returncode:
            first = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr.strip()[:200])
            raise PlannerError(f"{lib.stem}.c: {which} failed (exit {done.returncode}): {first or 'no output'}")
        if not tmp_lib.is_file():  # e.g. CC=/bin/true
            raise PlannerError(f"{lib.stem}.c: {which} exited 0 but wrote no library; expected a C compiler")
        cache.install(tmp_lib, lib)
    except OSError as exc:
        raise _unwritable(lib, exc) from None
    finally:
        cfile.unlink(missing_ok=True)
        tmp_lib.unlink(missing_ok=True)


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
    CasADi version and the flags: ``derived`` must be a deterministic
    function of ``base``; it is called (its symbolic derivatives built) only when the
    library is not cached. The names of the
    derived functions are stored next to the library. Without a C compiler the
    functions are returned as they are (interpreted by CasADi's VM).

    ``-O1`` because these are large straight-line functions (second derivatives of the
    momentum matrices): ``-O3`` compiles several times longer for little speed.
    """
    name = base.name()
    # the key covers what is compiled: ``base`` and the code of ``derived`` (its source
    # text), so a changed derivation never reuses an old library
    text = base.serialize() + derivation_source(derived) + ca.__version__ + " ".join(flags) + cache.CACHE_FORMAT
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    lib = cache.cache_dir() / f"{name}_{key}.so"
    index = lib.with_suffix(".names")
    if not cache.trusted(lib, index):
        if not find_compiler():
            return [base, *derived(base)]
        with cache.lock(lib):
            if not cache.trusted(lib, index):  # not compiled meanwhile by another process
                _compile_functions([base, *derived(base)], lib, flags, index)
    try:
        return [ca.external(n, str(lib)) for n in index.read_text().split()]
    except (OSError, RuntimeError) as exc:
        raise unloadable(lib, exc) from None


def derivation_source(derived: Callable) -> str:
    """The source text of ``derived`` and of the functions of its own module it calls by
    name (one level): what a compiled library of its derivatives is keyed by."""
    text = inspect.getsource(derived)
    for name in derived.__code__.co_names:
        helper = derived.__globals__.get(name)
        if inspect.isfunction(helper) and helper.__module__ == derived.__module__:
            text += inspect.getsource(helper)
    return text


def _compile_functions(funs: list[ca.Function], lib: Path, flags: tuple[str, ...], index: Path) -> None:
    """Compile ``funs`` into the cache's library ``lib`` and write its name index first."""
    name = funs[0].name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_real": "double"})
        for f in funs:
            cg.add(f)
        cg.generate(tmp + os.sep)
        src = Path(tmp, f"{name}.c").read_text()
    try:
        cache.write_private(index, "\n".join(f.name() for f in funs))
    except OSError as exc:
        raise _unwritable(index, exc) from None
    _build_library(src, lib, flags)
