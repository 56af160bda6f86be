"""Landing a reactionless phase on its end configuration: multiple-shooting Newton on the control.

A reactionless phase of the record is the NLP's control integrated again at the record's
step (:func:`planner.planners.nlp.reactionless.integrate`), so it ends where that integration
lands, not where the NLP's RK4 steps put it. When both ends of the phase are fixed (a
fully reactionless plan) the difference is an end error, and the path of such a plan is
sensitive to its control (it reaches q_f through loops): on ptp-3phase's 120 s plan a
3e-3 rad RK4 error on one interval grows to 0.5 rad at the end.

So the landing shoots in segments of :data:`SEGMENT_INTERVALS` mesh intervals: each
segment is integrated exactly from its own start state (the NLP's node state at first),
and Gauss-Newton steps on the interior control nodes and the segment start states drive
every join's defect and the end's error to zero, the least-squares step of the
linearisation by CasADi's AD on the NLP's own RK4 steps (close to the exact integration's
over a segment). First at a coarse step, then at the record's. The control changes by
little (1e-4 rad/s on that plan); the record then integrates it once from q_i.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.stepper import RK4_STAGES, rk4_step
from planner.planners.nlp.reactionless import NullSpace, _control_weights, integrate

SEGMENT_INTERVALS = 10  # mesh intervals per shooting segment
MAX_NEWTON_STEPS = 10  # per integration step size
COARSE_DT = 0.01  # [s] integration step of the first Newton steps (then the record's)
LANDING_TOL_RAD = 1e-9  # [rad] the shooting defects the landing's Newton steps aim for


@dataclass(frozen=True)
class Landing:
    """The corrected control U (K, m); the end error [rad] of one integration from the start
    before and after; the Newton steps taken and the largest join defect left [rad]."""

    U: np.ndarray
    error_before_rad: float
    error_rad: float
    steps: int
    defect_rad: float


def _segment_function(ns: NullSpace, intervals: int, substeps: int, h: float) -> ca.Function:
    """(s0 (m,), U (m, intervals + 1)) -> (end (m,), d end / d s0, d end / d vec U) of the
    NLP's RK4 steps (``substeps`` of length h per interval) over one segment."""
    m = len(ns.driven)
    s0, U = ca.MX.sym("s0", m), ca.MX.sym("U", m, intervals + 1)
    uc = [U @ ca.DM(_control_weights(intervals, substeps, c)) for c in RK4_STAGES]
    q = s0
    for j in range(intervals * substeps):
        q = rk4_step(ns._point_velocity, q, h, [u[:, j] for u in uc])
    return ca.Function("segment", [s0, U], [q, ca.jacobian(q, s0), ca.jacobian(q, ca.vec(U))])


class _Shooting:
    """The segments of one phase: bounds (node indices), their RK4 functions, defects and Jacobian."""

    def __init__(self, ns: NullSpace, t_nodes: np.ndarray, substeps: int):
        self.ns, self.t = ns, t_nodes
        n = len(t_nodes) - 1
        self.bounds = list(range(0, n, SEGMENT_INTERVALS)) + [n]
        h = (t_nodes[-1] - t_nodes[0]) / (n * substeps)
        sizes = {b - a for a, b in zip(self.bounds, self.bounds[1:])}
        self.functions = {k: _segment_function(ns, k, substeps, h) for k in sizes}

    def residual(self, S: list, U: np.ndarray, q_end: np.ndarray, dt: float) -> np.ndarray:
        """Join defects and end error (stacked (segments m,)) of exact integrations at dt."""
        out = []
        for k, (a, b) in enumerate(zip(self.bounds, self.bounds[1:])):
            end = integrate(self.ns, self.t[a : b + 1], U[a : b + 1], S[k], dt, False)[1][-1]
            out.append(end - (S[k + 1] if k + 1 < len(S) else q_end))
        return np.concatenate(out)

    def jacobian(self, S: list, U: np.ndarray) -> np.ndarray:
        """d residual / d (S[1:], interior U nodes), rows as :meth:`residual`."""
        m, n = U.shape[1], len(U) - 1
        nS = (len(S) - 1) * m
        J = np.zeros((len(S) * m, nS + (n - 1) * m))
        for k, (a, b) in enumerate(zip(self.bounds, self.bounds[1:])):
            _, Js, Ju = (np.array(x) for x in self.functions[b - a](S[k], U[a : b + 1].T))
            rows = slice(k * m, (k + 1) * m)
            if k:
                J[rows, (k - 1) * m : k * m] += Js
            if k + 1 < len(S):
                J[rows, k * m : (k + 1) * m] -= np.eye(m)
            for j, node in enumerate(range(a, b + 1)):
                if 0 < node < n:  # the end nodes stay zero: the arm rests there
                    J[rows, nS + (node - 1) * m : nS + node * m] += Ju[:, j * m : (j + 1) * m]
        return J


def _newton(shoot: _Shooting, S: list, U: np.ndarray, q_end, dt: float, tol: float):
    """Gauss-Newton steps at integration step dt; returns (S, U, residual, steps)."""
    m = U.shape[1]
    r = shoot.residual(S, U, q_end, dt)
    steps = 0
    while steps < MAX_NEWTON_STEPS and np.abs(r).max() > tol:
        step = -np.linalg.lstsq(shoot.jacobian(S, U), r, rcond=None)[0]
        nS = (len(S) - 1) * m
        S_new = [S[0]] + [s + step[k * m : (k + 1) * m] for k, s in enumerate(S[1:])]
        U_new = U.copy()
        U_new[1:-1] += step[nS:].reshape(-1, m)
        try:
            r_new = shoot.residual(S_new, U_new, q_end, dt)
        except PlannerError:  # the trial control's integration diverges: the step is not taken
            break
        steps += 1
        if np.abs(r_new).max() >= np.abs(r).max():
            break
        S, U, r = S_new, U_new, r_new
    return S, U, r, steps


def land(ns: NullSpace, t_nodes: np.ndarray, U: np.ndarray, Q_nodes: np.ndarray, dt: float, substeps: int, tol: float):
    """Land the phase (module docstring): its control U (K, m) at node times t_nodes (K,),
    the NLP's node states Q_nodes (K, m) (the first and last are the fixed ends), the
    record's step dt [s], the NLP's RK4 steps per interval, the defect tolerance [rad].

    Returns a :class:`Landing`; a Newton step that does not reduce the defects (or whose
    integration diverges) is not taken (the caller reports the error that remains). With
    node times off the dt grid, an RK4 step straddles a kink of the piecewise-linear
    control, and the one integration from the start (``error_rad``) can differ from the
    joined segments' by more than ``tol``.
    """
    q0, q_end = Q_nodes[0], Q_nodes[-1]
    before = float(np.abs(integrate(ns, t_nodes, U, q0, dt, False)[1][-1] - q_end).max())
    shoot = _Shooting(ns, t_nodes, substeps)
    S, total, r = [Q_nodes[a] for a in shoot.bounds[:-1]], 0, None
    for step_dt in dict.fromkeys((max(dt, COARSE_DT), dt)):
        S, U, r, steps = _newton(shoot, S, U, q_end, step_dt, tol)
        total += steps
    after = float(np.abs(integrate(ns, t_nodes, U, q0, dt, False)[1][-1] - q_end).max())
    return Landing(U, before, after, total, float(np.abs(r).max()))
