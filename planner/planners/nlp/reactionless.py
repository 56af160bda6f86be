"""Reactionless phases: the null-space dynamics qdot = P(q) u, in the NLP and in the record.

P(q) = I - M^T (M M^T)^-1 M is the projector onto the null space of M = M~_wm(q) over
the driven joints (eq. 4): whatever the control u, the rate P(q) u leaves the base
angular momentum at zero, so the base attitude does not move. The control is piecewise
linear in time over the mesh intervals (the rate is then continuous, and zero at a
phase end where u is zero).

In the NLP every interval is integrated by ``substeps`` RK4 steps whose stage slopes are
variables tied to the compiled point function (q, u) -> P(q) u: multiple shooting at
the RK4 step, so the Hessian has one small block per stage. The record does not take the
NLP's states: :func:`integrate` integrates the same dynamics with the same control at
the record's step, so its reactionless residual is round-off, and the phase ends where
that integration lands (the caller joins the neighbouring phase there).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.stepper import RK4_STAGES, RK4_WEIGHTS, RK4Stepper, rk4_step
from planner.model.trajectory import Trajectory, step_count
from planner.planners.nlp.problem import NLPProblem, PointFunctions, compile_point


def embed(q_hold, driven: np.ndarray, qa):
    """Full arm vector (n,) with the driven joints ``qa`` (m,) (SX or numpy) and the others
    held at ``q_hold`` (n,) (numpy, or SX with an SX ``qa``)."""
    if isinstance(qa, np.ndarray):
        out = np.tile(q_hold, (*qa.shape[:-1], 1)).astype(float)
        out[..., driven] = qa
        return out
    parts = ca.vertsplit(q_hold) if isinstance(q_hold, ca.SX) else [ca.SX(float(x)) for x in q_hold]
    for j, i in enumerate(driven):
        parts[int(i)] = qa[j]
    return ca.vertcat(*parts)


def project(mwm, u):
    """P u = u - M^T (M M^T)^-1 M u for M (3, m) and u (m,), CasADi SX."""
    return u - mwm.T @ ca.solve(mwm @ mwm.T, mwm @ u)


def project_batch(mwm: np.ndarray, u: np.ndarray) -> np.ndarray:
    """P u per row: M (N, 3, m), u (N, m) -> (N, m)."""
    mu = np.einsum("nij,nj->ni", mwm, u)
    lam = np.linalg.solve(mwm @ np.swapaxes(mwm, 1, 2), mu[..., None])[..., 0]
    return u - np.einsum("nij,ni->nj", mwm, lam)


MOMENTUM_SCALE = 100.0  # [kg m^2]: the momentum point function returns M / 100, entries O(1)


def momentum_value(robot, driven: np.ndarray, q_hold: np.ndarray) -> ca.Function:
    """q (m,) -> [vec(M~_w); vec(M~_wm[:, driven])] / MOMENTUM_SCALE (9 + 3 m,), column-major (SX).

    The one robot function of the attitude NLP: the reactionless stages and the base-rate
    balance of the conventional phases take these matrices as placeholders, and the rest
    (the projection, the balance) is polynomial SX.
    """
    qa = ca.SX.sym("q", len(driven))
    mw, mwm = robot.f_momentum(embed(q_hold, driven, qa))
    mwm = mwm[:, [int(i) for i in driven]]
    out = ca.vertcat(ca.vec(mw), ca.vec(mwm)) / MOMENTUM_SCALE
    return ca.Function("nlp_momentum", [qa], [out])


def momentum_function(robot, driven: np.ndarray, q_hold: np.ndarray) -> PointFunctions:
    """:func:`momentum_value` compiled with its exact derivatives."""
    return compile_point(momentum_value(robot, driven, q_hold))


def split_momentum(col, m: int):
    """(M~_w (3, 3), M~_wm (3, m)) / MOMENTUM_SCALE from one column of the momentum function's values."""
    return ca.reshape(col[:9], 3, 3), ca.reshape(col[9 : 9 + 3 * m], 3, m)


def null_space_rate(robot, driven: np.ndarray, q_hold: np.ndarray) -> ca.Function:
    """(q (m,), u (m,)) -> P(q) u (m,) [rad/s], the null-space rate over the driven joints
    (SX: the momentum matrices and the projection in one function, to be compiled whole)."""
    qa, u = ca.SX.sym("q", len(driven)), ca.SX.sym("u", len(driven))
    mwm = robot.f_momentum(embed(q_hold, driven, qa))[1][:, [int(i) for i in driven]]
    return ca.Function("projected_rate", [qa, u], [project(mwm, u)])


def null_space_step(rate: ca.Function, substeps: int = 1) -> ca.Function:
    """One stage of the null-space dynamics for a stage-ordered NLP
    (:class:`planner.planners.nlp.stages.StageProblem`): (q (m,), u (m,), p = (h,)) -> q
    after ``substeps`` RK4 steps of qdot = ``rate``(q, u) over h [s], u held.

    An MX graph of ``rate``'s calls (:func:`null_space_rate`, compiled by
    :func:`planner.model.codegen.twice_differentiable` or not), so that CasADi's
    derivatives of the step go through the rate's own.
    """
    m = rate.size1_in(0)
    q, u, p = ca.MX.sym("q", m), ca.MX.sym("u", m), ca.MX.sym("p", 1)
    h, x = p[0] / substeps, q
    for _ in range(substeps):
        x = rk4_step(rate, x, h, (u,) * len(RK4_STAGES))
    return ca.Function("null_space_step", [q, u, p], [x])


@dataclass(frozen=True)
class NullSpace:
    """The robot's reactionless dynamics over the driven joints, numerically (for the record)."""

    robot: object
    driven: np.ndarray
    q_hold: np.ndarray

    def mwm(self, qa: np.ndarray) -> np.ndarray:
        """M~_wm over the driven joints (N, 3, m) at driven angles qa (N, m)."""
        _, mwm = self.robot.momentum_batch(embed(self.q_hold, self.driven, np.atleast_2d(qa)))
        return mwm[:, :, self.driven]

    @cached_property
    def _point_velocity(self) -> ca.Function:
        """(q (m), u (m)) -> P(q) u, for one point at a time (the batch map's threads cost more there)."""
        qa, ua = ca.SX.sym("q", len(self.driven)), ca.SX.sym("u", len(self.driven))
        _, mwm = self.robot.f_momentum(embed(self.q_hold, self.driven, qa))
        return ca.Function("pu", [qa, ua], [project(mwm[:, [int(i) for i in self.driven]], ua)])

    @cached_property
    def stepper(self) -> RK4Stepper:
        """Compiled RK4 steps of qdot = P(q) u (:mod:`planner.model.stepper`), the held
        angles a parameter: one library per robot and driven set."""
        m, n = len(self.driven), self.robot.n
        qa, hold, ua = ca.SX.sym("q", m), ca.SX.sym("hold", n), ca.SX.sym("u", m)
        _, mwm = self.robot.f_momentum(embed(hold, self.driven, qa))
        rate = project(mwm[:, [int(i) for i in self.driven]], ua)
        return RK4Stepper(ca.Function("null_space_rate", [qa, hold, ua], [rate]))

    def velocity(self, qa: np.ndarray, u: np.ndarray) -> np.ndarray:
        """P(q) u (N, m) at driven angles qa (N, m)."""
        qa, u = np.atleast_2d(qa), np.atleast_2d(u)
        if len(qa) == 1:
            return np.array(self._point_velocity(qa[0], u[0])).T
        return project_batch(self.mwm(qa), u)

    def multipliers(self, qa: np.ndarray, u: np.ndarray) -> np.ndarray:
        """lambda (N, 3) with P u = u - M^T lambda, M = M~_wm / MOMENTUM_SCALE."""
        mwm = self.mwm(qa) / MOMENTUM_SCALE
        mu = np.einsum("nij,nj->ni", mwm, np.atleast_2d(u))
        return np.linalg.solve(mwm @ np.swapaxes(mwm, 1, 2), mu[..., None])[..., 0]


def control_at(U: np.ndarray, t_nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The piecewise-linear control (len(t), m) at times t from node values U (K, m)."""
    return np.stack([np.interp(t, t_nodes, U[:, j]) for j in range(U.shape[1])], axis=1)


def integrate(ns: NullSpace, t_nodes: np.ndarray, U: np.ndarray, q_known: np.ndarray, dt: float, backward: bool):
    """Integrate qdot = P(q) u(t) by RK4 at step <= dt over the phase [t_nodes[0], t_nodes[-1]].

    Parameters
    ----------
    ns : the null space of the driven joints
    t_nodes : (K,) control node times [s]; U : (K, m) control nodes [rad/s]
    q_known : (m,) driven angles [rad] at the start (or, ``backward``, at the end)
    dt : largest step [s]; PlannerError beyond :data:`planner.model.trajectory.MAX_SIM_STEPS` steps

    Returns
    -------
    (t (S,), q (S, m), qdot (S, m)) on a uniform grid over the phase.
    """
    t0, t1 = float(t_nodes[0]), float(t_nodes[-1])
    steps = step_count(t1 - t0, dt)
    t = np.linspace(t0, t1, steps + 1)
    order = t[::-1] if backward else t
    h = np.diff(order)
    stage_t = order[:-1, None] + np.asarray(RK4_STAGES)[None, :] * h[:, None]
    u = control_at(U, t_nodes, stage_t.ravel()).reshape(steps, len(RK4_STAGES), len(q_known))
    q = ns.stepper(np.asarray(q_known, dtype=float), ns.q_hold, u, h)
    if q is None:
        raise PlannerError("the reactionless integration diverged (M~_wm singular along the plan)")
    if backward:
        q = q[::-1]
    return t, q, ns.velocity(q, control_at(U, t_nodes, t))


def trajectory(ns: NullSpace, t_nodes: np.ndarray, U: np.ndarray, table) -> Trajectory:
    """The integrated phase as a Trajectory of the full arm.

    Between the grid points q is the cubic Hermite interpolant of the table, and the rate
    is P(q) u(t) at that q: reactionless at every sample, on the grid or off it.
    """
    t, q, v = table

    def sampler(ts):
        ts = np.clip(np.asarray(ts, dtype=float), t[0], t[-1])
        i = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(t) - 2)
        h = (t[i + 1] - t[i])[:, None]
        s = ((ts - t[i]) / h[:, 0])[:, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        qs = h00 * q[i] + h10 * h * v[i] + h01 * q[i + 1] + h11 * h * v[i + 1]
        vs = ns.velocity(qs, control_at(U, t_nodes, ts))
        return embed(ns.q_hold, ns.driven, qs), embed(np.zeros_like(ns.q_hold), ns.driven, vs)

    return Trajectory(float(t[0]), float(t[-1]), sampler)


@dataclass(frozen=True)
class RLVariables:
    """The NLP variables of one reactionless phase.

    Q : (m, S + 1) angles at the RK4 step ends; K : four (m, S) stage slopes [rad/s];
    U : (m, N + 1) control nodes [rad/s]; T : the duration (symbol or float);
    h : the RK4 step (SX scalar) [s]; slices : of x, for the read-back (Q, U, T);
    C : four (3, S) momentum slacks of the coupling continuation, or () without it
    """

    Q: ca.SX
    K: tuple
    U: ca.SX
    T: object
    h: object
    intervals: int
    substeps: int
    slices: dict
    C: tuple = ()

    def rates(self) -> ca.SX:
        """qdot (m, S + 1) at the step ends: the first stage slope, zero at the phase end."""
        return ca.horzcat(self.K[0], ca.SX.zeros(self.Q.shape[0], 1))

    def stage_integral(self, stages) -> ca.SX:
        """int |x|^2 dt over the phase by the RK4 weights, x given at the four stages ((rows, S) each)."""
        return self.h / 6.0 * sum(w * ca.sumsqr(x) for w, x in zip(RK4_WEIGHTS, stages))


def _control_weights(intervals: int, substeps: int, c: float) -> np.ndarray:
    """W (N + 1, S): u at stage time c of every step = U @ W (piecewise-linear control)."""
    W = np.zeros((intervals + 1, intervals * substeps))
    for k in range(intervals):
        for j in range(substeps):
            tau = (j + c) / substeps
            W[k, k * substeps + j] = 1.0 - tau
            W[k + 1, k * substeps + j] += tau
    return W


def tie_controls(U, ratio: int):
    """Rows (m, J) that are zero where the piecewise-linear control with node values ``U``
    (m, N + 1) is linear over every ``ratio`` consecutive intervals: each of the J nodes
    inside such a piece lies on the line between the piece's end nodes."""
    N = U.shape[1] - 1
    if N % ratio:
        raise ValueError(f"{N} intervals are not a multiple of {ratio}")
    rows = []
    for j in range(1, N):
        if j % ratio:
            a, f = j - j % ratio, (j % ratio) / ratio
            rows.append(U[:, j] - (1.0 - f) * U[:, a] - f * U[:, a + ratio])
    return ca.horzcat(*rows)


def add_phase(
    nlp: NLPProblem,
    name: str,
    guess: dict,
    T,
    intervals: int,
    substeps: int,
    limits: dict,
    guard: float,
    coupling=None,
) -> RLVariables:
    """Variables and dynamics rows of one reactionless phase (point function 'momentum').

    At every RK4 stage point the slope is K = u - M^T lambda with M M^T lambda = M u
    (M = M~_wm / 100 at the stage's configuration, lambda a variable): the projection
    stays polynomial in the placeholders of M.

    guess : 'q' (m, S + 1), 'u' (m, N + 1), 'k' and 'lam' four (m, S) and (3, S) arrays
    T : the duration (SX symbol already added to the NLP, or a float)
    limits : 'lower', 'upper', 'velocity', 'acceleration' (m, 1) columns (velocity and
        acceleration already tightened by the margins)
    guard : the singularity guard s [kg m^2]: det(G - s^2 I) / det(G) >= 0 at every step
        start, G = M~_wm M~_wm^T; it stays >= 0 along a path from a configuration with every
        singular value above s only while none falls below s
    coupling : an NLP parameter a, or None: with it every stage gets a slack c (3,) and
        the projection rows become M M^T lambda = M u - a c, so that M K = a c: the stage
        keeps the momentum a c (exactly reactionless at a = 0); the guess is then ``guess['coupled']``
    """
    if coupling is not None:  # the start that holds every projection row at a = 1
        guess = {**guess, **guess["coupled"]}
    m = guess["q"].shape[0]
    S = intervals * substeps
    Q = ca.SX.sym(f"rq_{name}", m, S + 1)
    U = ca.SX.sym(f"ru_{name}", m, intervals + 1)
    K = tuple(ca.SX.sym(f"rk{i}_{name}", m, S) for i in range(4))
    lam = tuple(ca.SX.sym(f"rl{i}_{name}", 3, S) for i in range(4))
    vlim, alim = limits["velocity"], limits["acceleration"]
    slices = {"Q": nlp.var(Q, guess["q"], limits["lower"], limits["upper"])}
    ulo, uhi = np.full((m, intervals + 1), -np.inf), np.full((m, intervals + 1), np.inf)
    ulo[:, [0, -1]] = uhi[:, [0, -1]] = 0.0  # rest at both ends
    slices["U"] = nlp.var(U, np.clip(guess["u"], ulo, uhi), ulo, uhi)
    for Ki, kg, Li, lg in zip(K, guess["k"], lam, guess["lam"]):
        nlp.var(Ki, np.clip(kg, -vlim, vlim), -vlim, vlim)
        nlp.var(Li, lg, -np.inf, np.inf)
    C = ()
    if coupling is not None:
        C = tuple(ca.SX.sym(f"rc{i}_{name}", 3, S) for i in range(4))
        for Ci, cg in zip(C, guess["c"]):
            nlp.var(Ci, cg, -np.inf, np.inf)
    h = T / S
    s2 = (guard / MOMENTUM_SCALE) ** 2
    for i, (Ki, Li, prev, c) in enumerate(zip(K, lam, (None, *K[:3]), RK4_STAGES)):
        u_c = U @ ca.DM(_control_weights(intervals, substeps, c))
        if prev is None:
            x_c = Q[:, :-1]
        else:  # the stage's configuration as a variable: the point inputs stay linear in x
            x_c = ca.SX.sym(f"rx{i}_{name}", m, S)
            nlp.var(x_c, guess["x"][i], limits["lower"], limits["upper"])
            nlp.con(x_c - Q[:, :-1] - c * h * prev, label=f"{name}: RK4 stage configuration")
        E = nlp.point_at(x_c, "momentum")
        balance, slope, det = [], [], []
        for j in range(S):
            M = split_momentum(E[:, j], m)[1]
            G = M @ M.T
            balance.append(G @ Li[:, j] - M @ u_c[:, j] + (coupling * C[i][:, j] if C else 0))
            slope.append(Ki[:, j] - u_c[:, j] + M.T @ Li[:, j])
            if prev is None and guard > 0:  # prod_i (1 - s^2 / lambda_i(G)): O(1) near the guard
                det.append(ca.det(G - s2 * ca.SX.eye(3)) / ca.det(G))
        nlp.con(ca.horzcat(*balance), label=f"{name}: null-space projection")
        nlp.con(ca.horzcat(*slope), label=f"{name}: null-space projection")
        if det:
            nlp.con(ca.horzcat(*det), 0.0, np.inf, label=f"{name}: singularity guard")
    step = sum(w * Ki for w, Ki in zip(RK4_WEIGHTS, K))
    nlp.con(Q[:, 1:] - Q[:, :-1] - h / 6.0 * step, label=f"{name}: RK4 step")
    # acceleration over each step (the executed samples are checked exactly afterwards)
    dv = K[3] - K[0]
    nlp.con(dv - alim * h, -np.inf, 0.0, linear=True, label=f"{name}: acceleration limit")
    nlp.con(dv + alim * h, 0.0, np.inf, linear=True, label=f"{name}: acceleration limit")
    return RLVariables(Q, K, U, T, h, intervals, substeps, slices, C)


def guess_phase(
    ns: NullSpace, ws_traj, t0: float, T: float, intervals: int, substeps: int, controls: int | None = None
) -> dict:
    """Warm-start values of a reactionless phase on [t0, t0 + T] from a trajectory.

    The control nodes are the trajectory's rates at the nodes; with ``controls`` (a divisor
    of ``intervals``: a coarser optimum's grid) at that grid's nodes, linear between them,
    and the multipliers those of that control at the stages (a rate is in the null space:
    its multipliers are zero).
    """
    driven = ns.driven
    S = intervals * substeps
    ts = t0 + T * np.arange(S + 1) / S
    q, _ = ws_traj.sample(ts)
    coarse = intervals if controls is None else controls
    _, u = ws_traj.sample(t0 + T * np.arange(coarse + 1) / coarse)
    if coarse != intervals:
        u = control_at(u, np.linspace(0.0, 1.0, coarse + 1), np.linspace(0.0, 1.0, intervals + 1))
    ks, lams, xs, us, cs = [], [], [], [], []
    for c in RK4_STAGES:
        qc, v = ws_traj.sample(ts[:-1] + c * T / S)
        ks.append(v[:, driven].T)
        xs.append(qc[:, driven].T)
        # the coupling continuation's start: K = u at the stages, lambda = 0 and c the
        # momentum that keeps (M~_wm / 100 times u), so every projection row holds at a = 1
        us.append(u[:, driven].T @ _control_weights(intervals, substeps, c))
        control = v[:, driven] if coarse == intervals else us[-1].T
        lams.append(ns.multipliers(qc[:, driven], control).T)
        cs.append(np.einsum("nij,jn->in", ns.mwm(qc[:, driven]) / MOMENTUM_SCALE, us[-1]))
    out = {"q": q[:, driven].T, "u": u[:, driven].T, "k": ks, "x": xs, "lam": lams, "T": T}
    return {**out, "coupled": {"k": us, "lam": [np.zeros_like(x) for x in lams], "c": cs}}
