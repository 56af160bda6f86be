"""Fixed-step RK4 integration of qdot = f(q, p, u) in one compiled call.

A reactionless phase of a record is integrated at the record's step (1 ms): tens of
thousands of RK4 steps, each four evaluations of the null-space rate. Called one point at
a time from Python, every evaluation pays the interpreter and the call (about 0.2 ms, most
of the integration's time). Here the rate function is turned into C by CasADi's code
generator and a C loop takes every step, so one call integrates the whole phase. The
arithmetic is the classic RK4 step as :func:`rk4_step` writes it; a control is given per
stage, so the caller decides how the control varies inside a step.

Where no C compiler is found the same steps are taken in Python with the CasADi function.
"""

from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from planner.model.compiler import compile_library, find_compiler, unloadable

RK4_STAGES = (0.0, 0.5, 0.5, 1.0)  # stage times as fractions of a step
RK4_WEIGHTS = (1.0, 2.0, 2.0, 1.0)  # times h / 6

_DRIVER = r"""
#include <stdlib.h>
#include <math.h>
/* q (steps + 1, m), row-major; u (steps, 4, nu); h (steps,); slopes (steps, m), each step's
   first stage slope, or NULL. 0: done, 1: the rate function failed, 2: a state is not
   finite (the step where it happened is not completed), 3: out of memory. */
int {name}_rk4(const casadi_real* p, const casadi_real* u, const casadi_real* h,
               casadi_real* q, casadi_real* slopes, long long steps, long long m, long long nu) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  {name}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 3 ? sz_arg : 3));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  casadi_real* k = malloc(sizeof(casadi_real) * 5 * m);  /* k1..k4 and the stage state */
  const casadi_real c[4] = {{{stages}}};  /* RK4_STAGES */
  int status = (arg && res && iw && w && k) ? 0 : 3;
  long long s, i, j;
  for (s = 0; s < steps && !status; ++s) {{
    const casadi_real* x = q + s * m;
    casadi_real* xn = q + (s + 1) * m;
    casadi_real* xs = k + 4 * m;
    for (j = 0; j < 4 && !status; ++j) {{
      for (i = 0; i < m; ++i) xs[i] = j ? x[i] + (c[j] * h[s]) * k[(j - 1) * m + i] : x[i];
      arg[0] = xs; arg[1] = p; arg[2] = u + (s * 4 + j) * nu; res[0] = k + j * m;
      if ({name}(arg, res, iw, w, 0)) status = 1;
    }}
    if (status) break;
    if (slopes) for (i = 0; i < m; ++i) slopes[s * m + i] = k[i];
    for (i = 0; i < m; ++i) {{
      xn[i] = x[i] + h[s] / 6.0 * (((k[i] + 2.0 * k[m + i]) + 2.0 * k[2 * m + i]) + k[3 * m + i]);
      if (!isfinite(xn[i])) status = 2;
    }}
  }}
  free(arg); free(res); free(iw); free(w); free(k);
  return status;
}}
"""


def rk4_step(f, q, h, stage_args, k1=None):
    """One RK4 step of length h [s] from q for qdot = f(q, a), numpy or CasADi alike.

    ``stage_args`` are the four stages' a (the control or the time at the step fractions
    :data:`RK4_STAGES`); ``k1``, if given, is the first stage's f(q, a_0), already evaluated.
    """
    k, ks = None, []
    for j, (c, a) in enumerate(zip(RK4_STAGES, stage_args)):
        k = k1 if j == 0 and k1 is not None else f(q if k is None else q + c * h * k, a)
        ks.append(k)
    return q + h / 6.0 * sum(w * k for w, k in zip(RK4_WEIGHTS, ks))


class RK4Stepper:
    """RK4 steps of qdot = f(q, p, u) for a CasADi function ``f`` (q (m,), p (np,), u (nu,)) -> (m,).

    Calling ``stepper(q0, p, u, h)`` with the start q0 (m,), the parameters p (np,), the
    control at every stage u (steps, 4, nu) and the step lengths h (steps,) [s] (negative
    to integrate backward) returns the states (steps + 1, m), or None if a state (the
    start included) is not finite; :meth:`run` returns each step's first stage slope
    f(q_k, p, u_k0) as well. ``compile=False`` (or no C compiler) takes the steps in Python.
    """

    def __init__(self, f: ca.Function, compile: bool = True):
        m = f.size1_in(0)
        ins = [f.size_in(i) for i in range(f.n_in())]
        outs = [f.size_out(i) for i in range(f.n_out())]
        if len(ins) != 3 or ins[0] != (m, 1) or ins[2][1] != 1 or outs != [(m, 1)]:
            raise ValueError(f"{f.name()}: expected (q (m,), p, u (nu,)) -> (m,), got {ins} -> {outs}")
        self.f, self.m, self.np, self.nu = f, m, f.nnz_in(1), f.size1_in(2)
        self._lib = self._build() if compile and find_compiler() else None

    @property
    def compiled(self) -> bool:
        """True if the steps run in compiled C."""
        return self._lib is not None

    def _build(self):
        name = self.f.name()

        def source() -> str:
            with tempfile.TemporaryDirectory() as tmp:
                cg = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_real": "double"})
                cg.add(self.f)
                cg.generate(tmp + "/")
                stages = ", ".join(repr(c) for c in RK4_STAGES)
                return Path(tmp, f"{name}.c").read_text() + _DRIVER.format(name=name, stages=stages)

        # no fused multiply-adds: the same bits as the Python steps on every machine
        lib = compile_library(source(), f"{name}_rk4", ("-O2", "-ffp-contract=off"))
        try:
            fn = getattr(ctypes.CDLL(str(lib)), f"{name}_rk4")
        except (OSError, AttributeError) as exc:
            raise unloadable(lib, exc) from None
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p] * 5 + [ctypes.c_longlong] * 3
        return fn

    def __call__(self, q0: np.ndarray, p: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        return self.run(q0, p, u, h)[0]

    def run(self, q0, p, u, h) -> tuple[np.ndarray | None, np.ndarray]:
        """The states (steps + 1, m), or None if one is not finite, and each step's first
        stage slope f(q_k, p, u_k0) (steps, m) (undefined from a step whose state is not finite)."""
        u = np.ascontiguousarray(u, dtype=float)
        h = np.ascontiguousarray(h, dtype=float)
        p = np.ascontiguousarray(p, dtype=float).ravel()
        q0 = np.asarray(q0, dtype=float)
        steps = len(h)
        if h.ndim != 1 or u.shape != (steps, 4, self.nu):
            raise ValueError(
                f"expected steps h (steps,) and stage controls {(steps, 4, self.nu)}, got {h.shape}, {u.shape}"
            )
        if q0.shape != (self.m,) or p.shape != (self.np,):
            raise ValueError(f"expected q0 ({self.m},) and p ({self.np},), got {q0.shape} and {p.shape}")
        q, slopes = np.empty((steps + 1, self.m)), np.full((steps, self.m), np.nan)
        if not np.all(np.isfinite(q0)):
            return None, slopes
        q[0] = q0
        if self._lib is None:
            return self._python(q, slopes, p, u, h), slopes
        status = self._lib(
            p.ctypes.data, u.ctypes.data, h.ctypes.data, q.ctypes.data, slopes.ctypes.data, steps, self.m, self.nu
        )
        if status in (1, 3):
            raise RuntimeError(f"{self.f.name()}: " + ("evaluation failed" if status == 1 else "out of memory"))
        return (None if status else q), slopes

    def _python(self, q, slopes, p, u, h):
        def f(x, a):
            return np.asarray(self.f(x, p, a)).ravel()

        for s in range(len(h)):
            slopes[s] = f(q[s], u[s][0])
            q[s + 1] = rk4_step(f, q[s], h[s], u[s], slopes[s])
            if not np.all(np.isfinite(q[s + 1])):
                return None
        return q
