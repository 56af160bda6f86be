"""Landing a reactionless phase on its end configuration: Newton steps on the endpoint map.

A reactionless phase of the record is the NLP's control integrated again at the record's
step (:func:`planner.nlp.reactionless.integrate`), so it ends where that integration
lands, not where the NLP's RK4 steps put it. When both ends of the phase are fixed (a
fully reactionless plan), the difference is the end error. The path of such a plan is
sensitive to its control (it reaches q_f through loops), so the NLP's few-millimetre RK4
error can grow to a visible end error; these steps remove it: Gauss-Newton on the
endpoint map E(U) (the exact integration's last configuration), each step the
least-norm change of the interior control nodes that moves the NLP's own RK4 endpoint
by the current error (its Jacobian by CasADi's AD on the RK4 steps, close to E's).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .reactionless import RK4_STAGES, RK4_WEIGHTS, NullSpace, _control_weights, integrate

MAX_NEWTON_STEPS = 8
STEP_SCALES = (1.0, 0.5, 0.25)


@dataclass(frozen=True)
class Landing:
    """The corrected control U (K, m), the end error before and after [rad] and the steps taken."""

    U: np.ndarray
    error_before_rad: float
    error_rad: float
    steps: int


def rk4_endpoint(ns: NullSpace, intervals: int, substeps: int, T: float, q0: np.ndarray) -> ca.Function:
    """U interior nodes (m (K - 2),) -> (endpoint (m,), its Jacobian) of the NLP's RK4 steps
    from q0 (the end control nodes are zero: the arm rests there)."""
    m = len(ns.driven)
    S = intervals * substeps
    h = T / S
    inner = ca.MX.sym("u", m * (intervals - 1))
    U = ca.horzcat(ca.MX.zeros(m, 1), ca.reshape(inner, m, intervals - 1), ca.MX.zeros(m, 1))
    uc = [U @ ca.DM(_control_weights(intervals, substeps, c)) for c in RK4_STAGES]
    pu = ns._point_velocity
    q = ca.MX(q0)
    for j in range(S):
        k, ks = None, []
        for i, c in enumerate(RK4_STAGES):
            x = q if k is None else q + c * h * k
            k = pu(x, uc[i][:, j])
            ks.append(k)
        q = q + h / 6.0 * sum(w * k for w, k in zip(RK4_WEIGHTS, ks))
    return ca.Function("rk4_endpoint", [inner], [q, ca.jacobian(q, inner)])


def land(
    ns: NullSpace,
    t_nodes: np.ndarray,
    U: np.ndarray,
    q0: np.ndarray,
    q_end: np.ndarray,
    dt: float,
    substeps: int,
    tol: float,
):
    """Newton steps (module docstring) until the integration at ``dt`` ends within ``tol`` [rad] of q_end.

    t_nodes (K,), U (K, m) the phase's control (zero at both ends); q0, q_end (m,) its
    fixed ends. Stops after :data:`MAX_NEWTON_STEPS` steps or when no step of
    :data:`STEP_SCALES` reduces the error (the caller reports the error that remains).
    Returns a :class:`Landing`.
    """
    intervals = len(t_nodes) - 1
    endpoint = rk4_endpoint(ns, intervals, substeps, float(t_nodes[-1] - t_nodes[0]), q0)
    best = U.copy()
    err = q_end - integrate(ns, t_nodes, best, q0, dt, False)[1][-1]
    before = float(np.abs(err).max())
    steps = 0
    while steps < MAX_NEWTON_STEPS and np.abs(err).max() > tol:
        _, J = endpoint(best[1:-1].ravel())
        J = np.array(J)
        step = (J.T @ np.linalg.solve(J @ J.T, err)).reshape(intervals - 1, -1)
        steps += 1
        for scale in STEP_SCALES:  # the full step, else shorter ones (a backtracking line search)
            trial = best.copy()
            trial[1:-1] += scale * step
            trial_err = q_end - integrate(ns, t_nodes, trial, q0, dt, False)[1][-1]
            if np.abs(trial_err).max() < np.abs(err).max():
                break
        else:
            break
        best, err = trial, trial_err
    return Landing(best, before, float(np.abs(err).max()), steps)
