"""Importing planner keeps numpy to its AVX2 kernels (planner.numerics): in a fresh
interpreter the AVX-512 dispatch is off, numpy's transcendental ufuncs give the bits they give
with NPY_DISABLE_CPU_FEATURES set by hand, and (on a CPU with AVX-512) not those of numpy left
alone; a value the user set is kept, and nothing is set once numpy is loaded."""

import json
import os
import platform
import subprocess
import sys

import pytest

from planner.numerics import AVX512_TARGETS, DISABLE_ENV, FIRST_NUMPY_NAMING, X86_64, _numpy_version, pin_numpy_kernels

X86_NUMPY = pytest.mark.skipif(
    platform.machine().lower() not in X86_64 or (_numpy_version() or (0, 0)) < FIRST_NUMPY_NAMING,
    reason="numpy's x86 targets are pinned on x86-64 with numpy >= 2.4 only",
)

# exp, log, arccos, arctan2 and power differ between numpy's AVX2 and AVX-512 kernels
PROBE = """
import hashlib, json, sys
{first}
import numpy as np
from numpy._core._multiarray_umath import __cpu_features__
x = np.random.default_rng(0).uniform(0.01, 3.0, 20000)
out = [np.exp(x), np.log(x), np.arccos(x / 3.01), np.arctan2(x, x[::-1]), np.power(x, 1.7)]
digest = hashlib.sha256(b"".join(a.tobytes() for a in out)).hexdigest()
print(json.dumps({{"digest": digest, "avx512": bool(__cpu_features__.get("X86_V4")),
                  "env": __import__("os").environ.get("NPY_DISABLE_CPU_FEATURES")}}))
"""


def _probe(first: str, env: dict | None = None) -> dict:
    environ = {k: v for k, v in os.environ.items() if k not in (DISABLE_ENV, "NPY_ENABLE_CPU_FEATURES")}
    environ.update(env or {})
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(first=first)], env=environ, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


@X86_NUMPY
def test_importing_planner_first_gives_numpys_avx2_results_on_any_x86_machine():
    pinned = _probe("import planner")
    by_hand = _probe("", {DISABLE_ENV: " ".join(AVX512_TARGETS)})
    alone = _probe("")
    assert pinned["env"] == " ".join(AVX512_TARGETS) and not pinned["avx512"]
    assert pinned["digest"] == by_hand["digest"]
    if alone["avx512"]:  # this CPU has the AVX-512 kernels: the pin must change their bits
        assert alone["digest"] != pinned["digest"]


def test_a_value_the_user_set_is_kept():
    assert _probe("import planner", {DISABLE_ENV: "AVX512_SPR"})["env"] == "AVX512_SPR"


def test_once_numpy_is_loaded_nothing_is_set_and_the_answer_is_numpys_own_state():
    environ: dict = {}
    assert "numpy" in sys.modules  # this test process imported it (conftest: planner first)
    from numpy._core._multiarray_umath import __cpu_features__

    assert pin_numpy_kernels(environ) is (not __cpu_features__.get("X86_V4")) and environ == {}


def test_a_users_choice_of_kernels_is_kept_and_planner_still_imports():
    """numpy refuses to load with both NPY_ENABLE_ and NPY_DISABLE_CPU_FEATURES set."""
    got = _probe("import planner", {"NPY_ENABLE_CPU_FEATURES": "X86_V3"})
    assert got["env"] is None


def test_nothing_is_set_on_a_machine_without_these_targets(monkeypatch):
    monkeypatch.setattr(platform, "machine", lambda: "aarch64")
    monkeypatch.delitem(sys.modules, "numpy")  # as if numpy were not loaded yet
    environ: dict = {}
    assert pin_numpy_kernels(environ) is False and environ == {}


@X86_NUMPY
def test_the_targets_are_set_on_x86_64_before_numpy_loads(monkeypatch):
    monkeypatch.setattr(platform, "machine", lambda: "x86_64")
    monkeypatch.delitem(sys.modules, "numpy")
    environ: dict = {}
    assert pin_numpy_kernels(environ) is True and environ == {DISABLE_ENV: " ".join(AVX512_TARGETS)}
