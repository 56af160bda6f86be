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

import numpy as np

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


def saturated_momenta(demand, G, g, h: float, effort, speed):
    """Wheel momenta (N + 1, nr), torques (N, nr) and saturated steps (N,) of limited wheels.

    Each step's torque tracks the demanded momentum ``demand`` (N + 1, nr): (demand_{k+1}
    - s_k) / h, clipped at ``effort`` (nr,) [N m]; where the wheel rate G s + g would
    then pass ``speed`` (nr,) [rad/s], that wheel's momentum is set so that it lands on
    the limit (a torque that speeds it up further is not given).
    """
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
