"""Zero angular momentum solved for the rates, and the wheel momenta that hold the base.

With the base linear velocity eliminated (the reduced inertia ``A`` of eq. 2, batched
numpy (N, 3+n+nr, 3+n+nr)), zero angular momentum gives
* the base rate and, with free wheels, the wheel rates for given wheel momenta
  (:func:`base_rates`; locked wheels: ``omega_b = -M~_w^-1 M~_wm qdot``);
* the wheel momenta that keep ``omega_b = 0`` (:func:`wheel_momentum_demand`, eq. 26
  integrated);
* their tracking by wheels with torque and speed limits (:func:`saturated_momenta`),
  through the wheel rates as an affine map of the wheel momenta.
"""

from __future__ import annotations

import ctypes

import numpy as np

from planner.model.compiler import compile_library, find_compiler, unloadable
from planner.model.momentum import reduced_blocks


def _solve(a, b):
    return np.linalg.solve(a, b[..., None])[..., 0]


def _coupled_system(A: np.ndarray, qdot: np.ndarray, n: int, nr: int) -> tuple[np.ndarray, np.ndarray]:
    """K (N, 3+nr, 3+nr) and r (N, 3+nr) of zero momentum with free wheels: K [omega_b, phidot] = r + [0, s].

    s (N, nr) are the generalized wheel momenta dT/dphidot.
    """
    b = reduced_blocks(A, n, nr)
    h_c = np.einsum("kij,kj->ki", b["Mwm"], qdot)
    idx = np.r_[0:3, 3 + n : 3 + n + nr]
    mrm = A[:, 3 + n :, 3 : 3 + n]
    return A[:, idx][:, :, idx], np.concatenate([-h_c, -np.einsum("kij,kj->ki", mrm, qdot)], axis=1)


def base_rates(A: np.ndarray, qdot: np.ndarray, n: int, nr: int, wheel_momentum=None):
    """Base angular velocity and wheel rates from zero angular momentum.

    Parameters
    ----------
    A : (N, 3+n+nr, 3+n+nr) reduced inertias
    qdot : (N, n) joint rates
    wheel_momentum : (N, nr) generalized wheel momenta dT/dphidot, or None for locked wheels

    Returns omega (N, 3) and wheel rates (N, nr).
    """
    if wheel_momentum is None or nr == 0:
        b = reduced_blocks(A, n, nr)
        return -_solve(b["Mw"], np.einsum("kij,kj->ki", b["Mwm"], qdot)), np.zeros((len(qdot), nr))
    K, r = _coupled_system(A, qdot, n, nr)
    r[:, 3:] += wheel_momentum
    sol = _solve(K, r)
    return sol[:, :3], sol[:, 3:]


def wheel_momentum_demand(A: np.ndarray, qdot: np.ndarray, n: int, nr: int) -> np.ndarray:
    """Wheel momenta that keep omega_b = 0 (eq. 26 integrated): (N, nr)."""
    b = reduced_blocks(A, n, nr)
    h_c = np.einsum("kij,kj->ki", b["Mwm"], qdot)
    phidot = -np.einsum("kij,kj->ki", np.linalg.pinv(b["Mwr"]), h_c)
    mrm = A[:, 3 + n :, 3 : 3 + n]
    return np.einsum("kij,kj->ki", b["Mr"], phidot) + np.einsum("kij,kj->ki", mrm, qdot)


def wheel_rate_map(A: np.ndarray, qdot: np.ndarray, n: int, nr: int) -> tuple[np.ndarray, np.ndarray]:
    """phidot = G s + g per node, affine in the wheel momenta s: G (N, nr, nr), g (N, nr)."""
    K, r = _coupled_system(A, qdot, n, nr)
    Kinv = np.linalg.inv(K)
    return Kinv[:, 3:, 3:], np.einsum("kij,kj->ki", Kinv[:, 3:], r)


# the tracking loop of saturated_momenta in C: the steps of the numpy loop below, in the same
# order (to round-off: numpy may sum the matrix-vector product otherwise); a numpy step
# costs about 30 us of calls for three wheels, 30 k steps a 30 s maneuver at 1 kHz
_TRACKING_C = r"""
#include <math.h>
/* as np.clip: a NaN stays NaN */
static double clip(double w, double e) { return w < -e ? -e : (w > e ? e : w); }
void saturated_tracking(const double* demand, const double* G, const double* g, double h,
                        const double* effort, const double* speed, double* s, double* tau,
                        unsigned char* sat, long long N, long long nr) {
  double want[64], step[64], nxt[64], rate[64];
  long long k, i, j;
  for (i = 0; i < nr; ++i) s[i] = demand[i];
  for (k = 0; k < N; ++k) {
    const double* sk = s + k * nr;
    const double* Gk = G + (k + 1) * nr * nr;
    const double* gk = g + (k + 1) * nr;
    int over_any = 0;
    for (i = 0; i < nr; ++i) {
      want[i] = (demand[(k + 1) * nr + i] - sk[i]) / h;
      step[i] = clip(want[i], effort[i]);
      nxt[i] = sk[i] + h * step[i];
    }
    for (i = 0; i < nr; ++i) {
      double acc = 0.0;
      for (j = 0; j < nr; ++j) acc += Gk[i * nr + j] * nxt[j];
      rate[i] = acc + gk[i];
      if (fabs(rate[i]) > speed[i]) over_any = 1;
    }
    if (over_any) {
      for (i = 0; i < nr; ++i) {
        if (fabs(rate[i]) > speed[i]) {
          double target = (rate[i] > 0 ? 1.0 : (rate[i] < 0 ? -1.0 : 0.0)) * speed[i];
          nxt[i] = nxt[i] + (target - rate[i]) / Gk[i * nr + i];
        }
      }
      for (i = 0; i < nr; ++i) {
        step[i] = clip((nxt[i] - sk[i]) / h, effort[i]);
        nxt[i] = sk[i] + h * step[i];
      }
    }
    sat[k] = 0;
    for (i = 0; i < nr; ++i) {
      double a = fabs(want[i]);
      if (fabs(step[i] - want[i]) > 1e-12 * (a > 1.0 ? a : 1.0)) sat[k] = 1;
      s[(k + 1) * nr + i] = nxt[i];
      tau[k * nr + i] = step[i];
    }
  }
}
"""
MAX_TRACKED_WHEELS = 64  # the C loop's buffers


def saturated_momenta(demand, G, g, h: float, effort, speed, compiled: bool = True):
    """Wheel momenta (N + 1, nr), torques (N, nr) and saturated steps (N,) of limited wheels.

    Each step's torque tracks the demanded momentum ``demand`` (N + 1, nr): (demand_{k+1}
    - s_k) / h, clipped at ``effort`` (nr,) [N m]; where the wheel rate G s + g would
    then pass ``speed`` (nr,) [rad/s], that wheel's momentum is set so that it lands on
    the limit (a torque that speeds it up further is not given). The steps run in compiled
    C where a C compiler is found (``compiled``), else in numpy.
    """
    demand = np.ascontiguousarray(demand, dtype=float)
    N, nr = len(demand) - 1, demand.shape[1]
    effort, speed = (np.ascontiguousarray(np.broadcast_to(v, (nr,)), dtype=float) for v in (effort, speed))
    G, g = np.ascontiguousarray(G, dtype=float), np.ascontiguousarray(g, dtype=float)
    if G.shape != (N + 1, nr, nr) or g.shape != (N + 1, nr):
        raise ValueError(f"expected G {(N + 1, nr, nr)} and g {(N + 1, nr)}, got {G.shape} and {g.shape}")
    if compiled and nr <= MAX_TRACKED_WHEELS and find_compiler():
        s, tau, sat = np.empty_like(demand), np.empty((N, nr)), np.zeros(N, dtype=np.uint8)
        _tracking_loop()(demand, G, g, float(h), effort, speed, s, tau, sat, N, nr)
        return s, tau, sat.astype(bool)
    return _tracked(demand, G, g, h, effort, speed)


def _tracking_loop():
    """The compiled ``saturated_tracking`` (the compile cache: built once)."""
    lib = compile_library(_TRACKING_C, "saturated_tracking", ("-O2", "-ffp-contract=off"))
    try:
        fn = ctypes.CDLL(str(lib)).saturated_tracking
    except (OSError, AttributeError) as exc:
        raise unloadable(lib, exc) from None
    arr = np.ctypeslib.ndpointer(dtype=float, flags="C_CONTIGUOUS")
    flags = np.ctypeslib.ndpointer(dtype=np.uint8, flags="C_CONTIGUOUS")
    fn.argtypes = [arr, arr, arr, ctypes.c_double, arr, arr, arr, arr, flags, ctypes.c_longlong, ctypes.c_longlong]
    fn.restype = None
    return fn


def _tracked(demand, G, g, h: float, effort, speed):
    """:func:`saturated_momenta`'s steps in numpy."""
    N = len(demand) - 1
    s = np.empty_like(demand)
    tau = np.empty((N, demand.shape[1]))
    sat = np.zeros(N, dtype=bool)
    s[0] = demand[0]
    for k in range(N):
        want = (demand[k + 1] - s[k]) / h
        step = np.clip(want, -effort, effort)
        nxt = s[k] + h * step
        rate = G[k + 1] @ nxt + g[k + 1]
        over = np.abs(rate) > speed
        if over.any():  # move the offending wheels' momenta onto the limit (G's diagonal is their gain)
            target = np.sign(rate) * speed
            nxt = nxt + np.where(over, (target - rate) / np.diag(G[k + 1]), 0.0)
            step = np.clip((nxt - s[k]) / h, -effort, effort)
            nxt = s[k] + h * step
        sat[k] = bool(np.any(np.abs(step - want) > 1e-12 * np.maximum(1.0, np.abs(want))))
        s[k + 1], tau[k] = nxt, step
    return s, tau, sat
