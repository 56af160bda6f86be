"""Importing planner keeps numpy to its AVX2 kernels (planner.numerics): in a fresh
interpreter the AVX-512 dispatch is off, numpy's transcendental ufuncs give the bits they give
with NPY_DISABLE_CPU_FEATURES set by hand, and (on a CPU with AVX-512) not those of numpy left
alone; a value the user set is kept, and nothing is set once numpy is loaded."""

import json
import os
import platform
import subprocess
import sys

from planner.numerics import AVX512_TARGETS, DISABLE_ENV, pin_numpy_kernels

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
    environ = {k: v for k, v in os.environ.items() if k != DISABLE_ENV}
    environ.update(env or {})
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(first=first)], env=environ, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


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


def test_nothing_is_set_once_numpy_is_loaded():
    environ: dict = {}
    assert "numpy" in sys.modules  # this test process imported it
    assert pin_numpy_kernels(environ) is False and environ == {}
    assert pin_numpy_kernels({DISABLE_ENV: ",".join(AVX512_TARGETS)}) is True


def test_nothing_is_set_on_a_machine_without_these_targets(monkeypatch):
    monkeypatch.setattr(platform, "machine", lambda: "aarch64")
    monkeypatch.delitem(sys.modules, "numpy")  # as if numpy were not loaded yet
    environ: dict = {}
    assert pin_numpy_kernels(environ) is False and environ == {}


def test_the_targets_are_set_on_x86_64_before_numpy_loads(monkeypatch):
    monkeypatch.setattr(platform, "machine", lambda: "x86_64")
    monkeypatch.delitem(sys.modules, "numpy")
    environ: dict = {}
    assert pin_numpy_kernels(environ) is True and environ == {DISABLE_ENV: " ".join(AVX512_TARGETS)}
