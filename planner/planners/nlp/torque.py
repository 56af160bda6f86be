"""Joint torque limits inside the NLP: the free-floating inverse dynamics at the evaluation points.

The torques are those of :func:`planner.model.momentum.free_floating_torque` (zero momentum,
wheels locked), one compiled function of (q, qdot, qddot) of the driven joints giving
every arm joint's torque (a held joint still carries the reaction of the others). Its
exact Jacobian is compiled; its curvature is left out of the NLP's Hessian (about 0.8
million operations per point, too large to compile): the rows are inequalities that are
active at few points, where IPOPT takes Newton steps with that part of the Hessian
missing.

The rows sit on the conventional phases, at the nodes and the interior points, where
the quintic gives the acceleration exactly; the reactionless phases move slowly (their
torques are a few per cent of the limits on the project's problems) and, like everything
between points, are checked on the executed samples by the record's validity block.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planner.model.momentum import free_floating_torque
from planner.planners.nlp.problem import NLPProblem, PointFunctions, compile_point
from planner.planners.nlp.reactionless import embed

TORQUE_SCALE = 100.0  # [N m]: the point function returns tau / 100, entries O(1)
# the Jacobian is ~180k operations of straight-line code: gcc compiles it in ~10 s at -O0
# and not within 3 min at -O1 or -Og (2-core box); -O0 evaluates it in 0.7 ms a point
COMPILE_FLAGS = ("-O0",)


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


def torque_function(robot, driven: np.ndarray, q_hold: np.ndarray) -> PointFunctions:
    """:func:`torque_value` compiled with its Jacobian (no curvature, see the module docstring)."""
    return compile_point(torque_value(robot, driven, q_hold), COMPILE_FLAGS, curvature=False)


def needed(effort: np.ndarray) -> bool:
    """Whether any arm joint has a torque limit (else the NLP needs no torque rows)."""
    return bool(np.any(np.isfinite(effort)))


def add_rows(nlp: NLPProblem, Q, V, A, effort: np.ndarray, margin: float, label: str) -> None:
    """|tau| <= (1 - margin) effort at the points (Q, V, A) (SX (m, N) each); joints without a limit get none."""
    T = nlp.point_at(ca.vertcat(Q, V, A), "torque")
    limited = [int(i) for i in np.flatnonzero(np.isfinite(effort))]
    bound = (1.0 - margin) * np.asarray(effort, dtype=float)[limited, None] / TORQUE_SCALE
    nlp.con(T[limited, :], -bound, bound, label=f"{label}: torque limit")
