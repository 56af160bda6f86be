"""A reactionless phase as a stage-ordered NLP, IPOPT against FATROP: where an iteration's time goes.

The problem (planner.planners.nlp.stages.StageProblem): ets7-7dof's seven joints from
ptp-3phase's q_i, state q, control u held over each stage, ``--substeps`` RK4 steps a stage of
the exact null-space dynamics qdot = P(q) u (planner.planners.nlp.reactionless.null_space_step),
joint rates within 1 rad/s and the URDF's angle limits at every stage, least control and a
soft end at q_i + (0.3, -0.2, 0.4, 0.1, -0.3, 0.2, 0.1) rad; with ``--clearance`` the 3-phase
NLP's clearance rows (ptp-3phase's ClearanceModel) at every stage node. The momentum and
clearance functions are compiled with the derivatives CasADi's own AD takes
(planner.model.codegen.twice_differentiable), unless ``--interpreted``.

The span timed is the solver call (nlpsol's solve, not its construction), median of
``--repeats``; printed per solver: iterations, cost, wall, and per iteration the time in
CasADi's derivative functions (Hessian of the Lagrangian, constraint Jacobian, the rest)
and in the solver itself (wall less those).

    python benchmarks/stage_ocp.py [--stages 16] [--substeps 4] [--clearance] [--repeats 3]
"""

import planner  # noqa: F401, I001 -- first: it pins numpy's kernels before casadi loads numpy

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from planner.model import codegen
from planner.model.collision import CollisionModel
from planner.model.stepper import RK4_STAGES, RK4_WEIGHTS
from planner.planners.nlp.clearance import ClearanceModel
from planner.planners.nlp.reactionless import momentum_value, null_space_rate, null_space_step, split_momentum
from planner.planners.nlp.stages import SOLVERS, StageProblem, solve_stages
from planner.problems import load_problem

DURATION_S = 5.0
END_OFFSET_RAD = (0.3, -0.2, 0.4, 0.1, -0.3, 0.2, 0.1)
RATE_LIMIT = 1.0  # [rad/s]
END_WEIGHT = 100.0
FUNCTIONS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_g", "nlp_f")


def lifted_stage(momentum: ca.Function, m: int, compiled: bool):
    """One RK4 step a stage with its four slopes k_s and projection multipliers l_s lifted into
    the control: (q, v = (u, k_1..k_4, l_1..l_4), p = (h,)) -> the step (linear in the slopes),
    and per RK4 stage the rows k_s - u + M_s^T l_s = 0, M_s k_s = 0 with M_s = M~_wm(q + c_s h k_{s-1})
    (so that k_s = P(q_s) u without the projection's own derivatives). Three calls: the
    configurations and the rows are small SX functions, the momentum the compiled one."""
    n_s, nv = len(RK4_STAGES), m + len(RK4_STAGES) * (m + 3)
    qs, vs, ps = ca.SX.sym("q", m), ca.SX.sym("v", nv), ca.SX.sym("p", 1)
    ks = [vs[m * (s + 1) : m * (s + 2)] for s in range(n_s)]
    ls = [vs[m * (n_s + 1) + 3 * s : m * (n_s + 1) + 3 * (s + 1)] for s in range(n_s)]
    cfg = ca.Function(
        "cfg", [qs, vs, ps], [ca.horzcat(qs, *[qs + c * ps[0] * k for c, k in zip(RK4_STAGES[1:], ks[:-1])])]
    )
    mats = ca.SX.sym("y", momentum.size1_out(0), n_s)
    rows = []
    for s, (k, lam) in enumerate(zip(ks, ls)):
        M = split_momentum(mats[:, s], m)[1]
        rows += [k - vs[:m] + M.T @ lam, M @ k]
    glue = ca.Function("slope_rows", [vs, mats], [ca.vertcat(*rows)])
    step = ca.Function("lifted_step", [qs, vs, ps], [qs + ps[0] / 6 * sum(w * k for w, k in zip(RK4_WEIGHTS, ks))])
    if compiled:
        cfg, glue, step = codegen.twice_differentiable([cfg, glue, step])
    q, v, p = ca.MX.sym("q", m), ca.MX.sym("v", nv), ca.MX.sym("p", 1)
    slopes = ca.Function("slopes", [q, v, p], [glue(v, momentum.map(n_s)(cfg(q, v, p)))])
    return step, slopes


def build(stages: int, substeps: int, clearance: bool, interpreted: bool, lifted: bool = False):
    """The stage problem, its guess and bounds."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    limits = problem.resolved_limits(robot)
    m = robot.n
    q_i = np.array(problem.params.q_i)
    bases = [null_space_rate(robot, np.arange(m), q_i), momentum_value(robot, np.arange(m), q_i)]
    cl = None
    if clearance:
        cmodel = CollisionModel(robot, limits.exclude_pairs)
        cl = ClearanceModel(robot, cmodel, np.arange(m), q_i, limits.clearance_m, (limits.lower, limits.upper))
        bases.append(cl.function)
    t0 = time.perf_counter()
    funs = bases if interpreted else codegen.twice_differentiable(bases)
    print(f"compiled functions ready in {time.perf_counter() - t0:.1f} s (a cold cache compiles them)")
    rate = funs[0]
    q, u, p = ca.MX.sym("q", m), ca.MX.sym("u", m), ca.MX.sym("p", 1)
    nu = m + len(RK4_STAGES) * (m + 3) if lifted else m
    u = ca.MX.sym("u", nu)
    if lifted:
        step, slopes = lifted_stage(funs[1], m, not interpreted)
        ocp = StageProblem(m, nu, stages, step, np_=1)
        ocp.add_path(slopes, 0.0, 0.0, "RK4 slopes")
    else:
        ocp = StageProblem(m, m, stages, null_space_step(rate, substeps), np_=1)
    rates = rate(q, u[:m])
    ocp.add_path(ca.Function("rates", [q, u, p], [rates]), -RATE_LIMIT, RATE_LIMIT, "joint rates")
    if cl is not None:
        ocp.add_path(ca.Function("clear", [q, u, p], [funs[2](q)]), 0.0, np.inf, "clearance")
    ocp.add_initial(ca.Function("start", [q, p], [q]), q_i, q_i, "start")
    q_f = q_i + np.array(END_OFFSET_RAD)
    ocp.add_stage_cost(ca.Function("effort", [q, u, p], [p[0] * ca.sumsqr(u[:m])]))
    ocp.add_terminal_cost(ca.Function("end", [q, p], [END_WEIGHT * ca.sumsqr(q - q_f)]))
    X0 = q_i[:, None] + np.outer(q_f - q_i, np.linspace(0, 1, stages + 1))
    U0 = np.repeat(((q_f - q_i) / DURATION_S)[:, None], stages, axis=1)
    if lifted:  # the slopes of the guess: P(q) u at the stage nodes
        U0 = np.vstack([U0, *[U0] * len(RK4_STAGES), np.zeros((3 * len(RK4_STAGES), stages))])
    bounds = {"x_lo": limits.lower, "x_hi": limits.upper, "u_lo": -2 * RATE_LIMIT, "u_hi": 2 * RATE_LIMIT}
    return ocp, X0, U0, bounds, [DURATION_S / stages]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stages", type=int, default=16)
    ap.add_argument("--substeps", type=int, default=4)
    ap.add_argument("--clearance", action="store_true")
    ap.add_argument("--interpreted", action="store_true", help="CasADi's VM instead of compiled functions")
    ap.add_argument("--lifted", action="store_true", help="one RK4 step a stage, its slopes in the control")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    ocp, X0, U0, bounds, p = build(args.stages, args.substeps, args.clearance, args.interpreted, args.lifted)
    nlp, rows = ocp.nlp()
    print(f"{args.stages} stages x {args.substeps} RK4 steps: {ocp.size} variables, {len(rows['lbg'])} rows")
    for solver in SOLVERS:
        runs = [solve_stages(ocp, X0, U0, bounds, p, solver, {"tol": 1e-8}) for _ in range(args.repeats)]
        res = sorted(runs, key=lambda r: r.wall_s)[len(runs) // 2]
        per = 1e3 / max(res.iterations, 1)
        parts = {k: res.function_times.get(k, 0.0) for k in FUNCTIONS}
        own = res.wall_s - sum(parts.values())
        print(
            f"{solver:7s} {res.status:18s} {res.iterations:4d} iterations  cost {res.cost:.10g}  "
            f"wall {statistics.median(r.wall_s for r in runs):.3f} s (runs "
            + ", ".join(f"{r.wall_s:.3f}" for r in runs)
            + f"); per iteration {res.wall_s * per:.1f} ms: Hessian {parts['nlp_hess_l'] * per:.1f}, "
            f"Jacobian {parts['nlp_jac_g'] * per:.1f}, other functions "
            f"{(parts['nlp_grad_f'] + parts['nlp_g'] + parts['nlp_f']) * per:.1f}, solver {own * per:.1f}"
        )


if __name__ == "__main__":
    main()
