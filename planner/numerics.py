"""The same floating point on x86-64 machines with and without AVX-512.

numpy runs its transcendental ufuncs (``exp``, ``log``, ``arccos``, ``arctan2``, ``power``,
...) through AVX-512 kernels where the CPU has them (numpy's ``X86_V4`` dispatch group), and
through AVX2 kernels otherwise. The two differ in the last bit of some results, and an NLP
solve of a few hundred iterations turns such bits into another local optimum: the same
reference run lands on a different cost on the two kinds of machine, so a cost regressed on
one fails on the other. Importing :mod:`planner` keeps numpy to its AVX2 kernels, so an
AVX-512 machine computes what an AVX2 machine does.

This works through numpy's ``NPY_DISABLE_CPU_FEATURES``, which numpy reads once, when it is
first imported: import ``planner`` before numpy (the ``planner`` command does), or set the
variable yourself. A value already set is left as it is.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import MutableMapping
from importlib import metadata

DISABLE_ENV = "NPY_DISABLE_CPU_FEATURES"
ENABLE_ENV = "NPY_ENABLE_CPU_FEATURES"  # numpy refuses to load with both set: the user's wins
# numpy >= 2.4's dispatch targets above AVX2 (numpy warns on a name it does not dispatch,
# so the list follows the version that names them so)
AVX512_TARGETS = ("X86_V4", "AVX512_ICL", "AVX512_SPR")
FIRST_NUMPY_NAMING = (2, 4)
X86_64 = ("x86_64", "amd64")  # platform.machine() of the machines these targets exist on


def _numpy_version() -> tuple[int, int] | None:
    try:
        major, minor = metadata.version("numpy").split(".")[:2]
        return int(major), int(minor)
    except (metadata.PackageNotFoundError, ValueError):
        return None


def _numpy_avx512_active() -> bool | None:
    """Whether the loaded numpy runs its AVX-512 kernels (None: it does not say)."""
    try:
        # here, not at the top: this module runs before numpy may load
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:
        return None
    return bool(__cpu_features__.get(AVX512_TARGETS[0]))


def pin_numpy_kernels(environ: MutableMapping[str, str] | None = None) -> bool:
    """Keep numpy to its AVX2 kernels (``NPY_DISABLE_CPU_FEATURES``) if numpy is not loaded yet.

    Parameters
    ----------
    environ : the environment to set (default ``os.environ``).

    Returns
    -------
    True if numpy runs, or will run, without its AVX-512 kernels: the variable set here or
    by the user before numpy loaded. False if numpy was loaded with them, the user chose
    the kernels otherwise (``NPY_DISABLE_CPU_FEATURES`` without these targets, or
    ``NPY_ENABLE_CPU_FEATURES``), numpy is older than the naming of these targets, or the
    machine is not x86-64 (numpy would warn of targets it does not have).
    """
    environ = os.environ if environ is None else environ
    version = _numpy_version()
    if version is None or version < FIRST_NUMPY_NAMING or platform.machine().lower() not in X86_64:
        return False
    if "numpy" in sys.modules:
        return _numpy_avx512_active() is False
    if ENABLE_ENV in environ:
        return False
    environ.setdefault(DISABLE_ENV, " ".join(AVX512_TARGETS))
    return set(environ[DISABLE_ENV].replace(",", " ").split()) >= set(AVX512_TARGETS)
