"""Joint torque limits inside the NLP: the free-floating inverse dynamics at the evaluation points.

The torques are those of :func:`planner.model.momentum.free_floating_torque` (zero momentum,
wheels locked), one compiled function of (q, qdot, qddot) of the driven joints giving
every arm joint's torque (a held joint still carries the reaction of the others). Its
exact Jacobian is compiled; its curvature is left out of the NLP's Hessian (about 0.8
million operations per point, too large to compile): the rows are inequalities that are
active at few points, where IPOPT takes Newton steps with that part of the Hessian
missing.

The rows sit on the conventional phases, at the nodes and the interior points, where
the quintic gives the acceleration exactly, and with ``torque_eighths`` also half-way
between them: the acceleration of a quintic is a cubic in time, and with light jerk
weights the torque peaks between the quarter points up to 13 % above its values there
(ptp-random-04: 108.6 N m between rows held at 95 N m, measured 2026-12-18); halving the
spacing divides that excess by about four. With ``torque_reactionless`` the reactionless
phases get rows at every RK4 step start, with the step's mean acceleration
(K_4 - K_1) / h: starting from rest a short phase can ask more torque than the limit
(ptp-random-01: 112.9 N m at t = 0). Both are off by default: they cost a torque point
each (about 0.7 ms of Jacobian per iteration), and move the other problems' local optima.
Between the rows, the record's validity block checks the executed samples.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planner.model.momentum import free_floating_torque
from planner.planners.nlp.conventional import INTERIOR, ConvVariables
from planner.planners.nlp.problem import NLPProblem, PointFunctions, PointSpec, compile_points
from planner.planners.nlp.reactionless import RLVariables, embed

TORQUE_SCALE = 100.0  # [N m]: the point function returns tau / 100, entries O(1)
# the Jacobian is ~180k operations of straight-line code: gcc compiles it in ~10 s at -O0
# and not within 3 min at -O1 or -Og (2-core box); -O0 evaluates it in 0.7 ms a point
COMPILE_FLAGS = ("-O0",)
EIGHTHS = (0.125, 0.375, 0.625, 0.875)  # half-way between a conventional interval's points


def torque_value(robot, driven: np.ndarray, q_hold: np.ndarray) -> ca.Function:
    """u = (q, qdot, qddot) (3m,) of the driven joints -> tau / TORQUE_SCALE (n,) of all arm
    joints, the others held at ``q_hold`` at rest (SX, not compiled)."""
    s, n, m = robot.sym, robot.n, len(driven)
    qd, qdd = ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    full = ca.Function("tau", [s.q, qd, qdd], [free_floating_torque(s.A, s.q, qd, qdd, n, robot.nr)])
    u = ca.SX.sym("u", 3 * m)
    zero = np.zeros(n)
    tau = full(embed(q_hold, driven, u[:m]), embed(zero, driven, u[m : 2 * m]), embed(zero, driven, u[2 * m :]))
    return ca.Function("nlp_torque", [u], [ca.cse(tau / TORQUE_SCALE)])


def torque_spec(robot, driven: np.ndarray, q_hold: np.ndarray) -> PointSpec:
    """:func:`torque_value` to compile with its Jacobian (no curvature, see the module docstring)."""
    return PointSpec(torque_value(robot, driven, q_hold), COMPILE_FLAGS, curvature=False)


def torque_function(robot, driven: np.ndarray, q_hold: np.ndarray) -> PointFunctions:
    """:func:`torque_spec` compiled."""
    return compile_points({"torque": torque_spec(robot, driven, q_hold)})["torque"]


def needed(effort: np.ndarray) -> bool:
    """Whether any arm joint has a torque limit (else the NLP needs no torque rows)."""
    return bool(np.any(np.isfinite(effort)))


def add_rows(nlp: NLPProblem, Q, V, A, effort: np.ndarray, margin: float, label: str) -> None:
    """|tau| <= (1 - margin) effort at the points (Q, V, A) (SX (m, N) each); joints without a limit get none."""
    T = nlp.point_at(ca.vertcat(Q, V, A), "torque")
    limited = [int(i) for i in np.flatnonzero(np.isfinite(effort))]
    bound = (1.0 - margin) * np.asarray(effort, dtype=float)[limited, None] / TORQUE_SCALE
    nlp.con(T[limited, :], -bound, bound, label=f"{label}: torque limit")


def conventional_rows(nlp: NLPProblem, cv: ConvVariables, effort: np.ndarray, margin: float, eighths: bool, label: str):
    """Torque rows of a conventional phase: at its nodes and interior points, and with
    ``eighths`` at s = 1/8, 3/8, 5/8, 7/8 of every interval (the quintic's own values)."""
    tr = cv.tr
    add_rows(nlp, tr.Q, tr.V, tr.Acc, effort, margin, label)
    for s in INTERIOR:
        Qs, Vs = cv.samples[s]
        add_rows(nlp, Qs, Vs, tr.at(s, 2), effort, margin, label)
    for s in EIGHTHS if eighths else ():
        add_rows(nlp, tr.at(s), tr.at(s, 1), tr.at(s, 2), effort, margin, label)


def reactionless_rows(nlp: NLPProblem, rv: RLVariables, effort: np.ndarray, margin: float, label: str):
    """Torque rows of a reactionless phase at every RK4 step start: the step's start angles,
    its first stage slope as the rate and (K_4 - K_1) / h as the acceleration."""
    add_rows(nlp, rv.Q[:, :-1], rv.K[0], (rv.K[3] - rv.K[0]) / rv.h, effort, margin, label)
