"""C sources compiled into the compile cache's shared libraries, one or several at once.

A library is built by the machine's C compiler (``$CC``, gcc, cc, clang) into a unique
temporary next to its place in the cache and installed there by an atomic rename with
its digest (:func:`planner.model.cache.install`), so that a loader never sees a partial
library. Several libraries that one caller needs (an NLP's point functions) compile at
once, one compiler process each: on a cold cache of a two-core machine the wall time is
about half the sum of their compile times, not the sum.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from planner.errors import CacheError, PlannerError
from planner.model import cache


def find_compiler() -> str | None:
    """Path of a C compiler (``$CC``, gcc, cc, clang) or None."""
    for cand in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def unloadable(lib: Path, exc: Exception) -> CacheError:
    """The one line for a trusted cache entry that still cannot be used (no library, or
    without the expected symbol)."""
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return CacheError(f"{lib}: the compile cache's entry cannot be loaded ({first}); remove it to rebuild")


def unwritable(where: Path, exc: OSError) -> CacheError:
    """The one line for a cache entry that could not be written (a full disk, a quota)."""
    return CacheError(
        f"{where}: cannot write the compile cache's entry ({exc.strerror or exc}); free space or set PLANNER_CACHE"
    )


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
            build_libraries([Job(src() if callable(src) else src, lib, flags)])
    return lib


@dataclass(frozen=True)
class Job:
    """One library to build: its C source, where it is installed, the compiler flags."""

    src: str
    lib: Path
    flags: tuple[str, ...]


@dataclass(frozen=True)
class _Running:
    """A compile under way: its job, its temporaries and the compiler's process."""

    job: Job
    cfile: Path
    tmp_lib: Path
    which: str
    proc: subprocess.Popen


def build_libraries(jobs: list[Job]) -> None:
    """Compile every job, one compiler process each, all at once, and install each
    library; the caller holds each library's lock.

    The first failure (PlannerError with the C file and the compiler's first error line,
    or CacheError for an unwritable cache) stops the others and leaves none of their
    temporaries behind.
    """
    running: list[_Running] = []
    try:
        for job in jobs:
            running.append(_start(job))
        for run in running:
            _finish(run)
    finally:
        for run in running:
            _discard(run)


def _start(job: Job) -> _Running:
    """Write the job's source to a unique temporary and start the compiler on it."""
    compiler = find_compiler()
    if compiler is None:
        raise PlannerError(f"{job.lib.name}: no C compiler found ($CC, gcc, cc, clang)")
    try:
        fd, cname = tempfile.mkstemp(prefix=f".{job.lib.stem}.", suffix=".c", dir=job.lib.parent)
    except OSError as exc:
        raise unwritable(job.lib.parent, exc) from None
    cfile = Path(cname)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(job.src)
    except OSError as exc:  # a full disk: no partial source left behind
        cfile.unlink(missing_ok=True)
        raise unwritable(job.lib, exc) from None
    tmp_lib = cfile.with_suffix(".tmp")
    cmd = [compiler, *job.flags, "-fPIC", "-shared", str(cfile), "-o", str(tmp_lib), "-lm"]
    which = f"the C compiler {compiler}" + (" ($CC)" if os.environ.get("CC") else "")
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    except OSError as exc:
        cfile.unlink(missing_ok=True)
        raise PlannerError(f"{job.lib.stem}.c: {which} could not be started ({exc.strerror or exc})") from None
    return _Running(job, cfile, tmp_lib, which, proc)


def _finish(run: _Running) -> None:
    """Wait for the compiler and install the library it wrote."""
    _, err = run.proc.communicate()
    stem = run.job.lib.stem
    if run.proc.returncode:
        first = next((ln for ln in err.splitlines() if "error" in ln), err.strip()[:200])
        raise PlannerError(f"{stem}.c: {run.which} failed (exit {run.proc.returncode}): {first or 'no output'}")
    if not run.tmp_lib.is_file():  # e.g. CC=/bin/true
        raise PlannerError(f"{stem}.c: {run.which} exited 0 but wrote no library; expected a C compiler")
    try:
        cache.install(run.tmp_lib, run.job.lib)
    except OSError as exc:
        raise unwritable(run.job.lib, exc) from None


def _discard(run: _Running) -> None:
    """Stop the compiler if it still runs and remove the temporaries (the installed library stays)."""
    if run.proc.poll() is None:
        run.proc.kill()
        run.proc.communicate()
    run.cfile.unlink(missing_ok=True)
    run.tmp_lib.unlink(missing_ok=True)
