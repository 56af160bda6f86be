"""deploy-partial's maneuver as a stage-ordered NLP in three phases, IPOPT against FATROP: the
iterations and time an iteration of the formulation the NLP planners would move to.

The problem (planner.planners.nlp.stages.StageProblem), ets7-7dof, all seven joints:
state x = (q, qdot (7 each), beta (3) [rad], the two durations T [s], the peak bound eps [rad]),
control u (7).

- conventional phase (``--conventional`` stages): qddot = u (within the URDF's acceleration
  limits), the base turning at omega_b = -M~_w^-1 M~_wm qdot, beta its integral (the small-angle
  attitude); ``--substeps`` RK4 steps a stage of the whole state;
- the switch (one stage): the arm at rest (qdot = 0, w = 0), then reactionless;
- reactionless phase (``--reactionless`` stages in all): qdot = P(q) w, wdot = u (w in the
  rate slot of the state: the rates continuous, the arm at rest at both ends), beta held;
- rows: joint angles (URDF) and rates (``[limits]``) at every node, |beta| <= eps at every
  conventional node, the clearance rows of the NLP planners (ClearanceModel, every pair the
  builder cannot certify) at every node; start at q_i at rest with beta = 0, end at q_f at rest;
  durations within deploy-partial's [nlp] duration_range of its nominal durations;
- with ``--inner``, the clearance and angle rows at the stages' inner RK4 states too;
- objective: eps + w_rate sum h |u|^2 (deploy-partial's [nlp] w_rate).

Left out against the planner's NLP: the torque rows, deviation between nodes, the jerk term,
the record (a 1 kHz integration and the validity block); this measures the solve only.
The start: rns-deploy-partial's plan sampled at the nodes (it passes link7 through link2: the
clearance rows must move it). The span timed is the solver call, median of ``--repeats``.

    python benchmarks/stage_deploy.py [--conventional 20] [--reactionless 12] [--substeps 2] [--repeats 1]
"""

import planner  # noqa: F401, I001 -- first: it pins numpy's kernels before casadi loads numpy

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from planner.model import codegen, validity
from planner.model.collision import CollisionModel
from planner.model.simulate import simulate
from planner.model.stepper import RK4_STAGES, rk4_step
from planner.model.trajectory import Trajectory
from planner.planners.nlp.clearance import ClearanceModel
from planner.planners.nlp.reactionless import embed, null_space_rate
from planner.planners.nlp.stages import SOLVERS, StageProblem, solve_stages
from planner.problems import load_problem
from planner.record import Phase, make_record
from planner.solving import solve

DT = 1e-3  # [s] the executed plan's step (the records')
FUNCTIONS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_g", "nlp_f")
PROBLEM = "deploy-partial"


def turning_rate(robot, q_hold: np.ndarray) -> ca.Function:
    """(q, qdot) -> omega_b = -M~_w^-1 M~_wm qdot [rad/s] (SX, to be compiled)."""
    m = robot.n
    q, qd = ca.SX.sym("q", m), ca.SX.sym("qd", m)
    Mw, Mwm = robot.f_momentum(embed(q_hold, np.arange(m), q))
    return ca.Function("turning_rate", [q, qd], [-ca.solve(Mw, Mwm[:, list(range(m))] @ qd)])


def _steps(omega, rate, m: int, nx: int, durations, substeps: int):
    """The three phases' stage functions (x, u, p) -> x_next."""
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", m), ca.MX.sym("p", 0)
    zeros = ca.DM.zeros(nx - 2 * m - 3)

    def conventional(xx, uu):
        return ca.vertcat(xx[m : 2 * m], uu, omega(xx[:m], xx[m : 2 * m]), zeros)

    def reactionless(xx, uu):  # the rate slot carries w: qdot = P(q) w, wdot = u
        return ca.vertcat(rate(xx[:m], xx[m : 2 * m]), uu, ca.DM.zeros(3), zeros)

    out = []
    for name, f, phase, stages in (
        ("conventional", conventional, 0, durations[0]),
        ("switch", reactionless, 1, durations[1]),
        ("reactionless", reactionless, 1, durations[1]),
    ):
        h, xk, inner = x[2 * m + 3 + phase] / stages / substeps, x, []
        for j in range(substeps):
            xk = rk4_step(f, xk, h, (u,) * len(RK4_STAGES))
            tau = (j + 1) * h
            # the conventional phase's angles are polynomial in (x, u): exact and cheap there
            qj = x[:m] + tau * x[m : 2 * m] + tau**2 / 2 * u if phase == 0 else xk[:m]
            inner.append(ca.vertcat(qj, xk[2 * m : 2 * m + 3]))
        out.append(ca.Function(name, [x, u, p], [xk]))
        out.append(ca.Function(f"{name}_inner", [x, u, p], [ca.horzcat(*inner[:-1])]))
    return out, (x, u, p)


def build(conventional: int, reactionless: int, substeps: int, inner: bool = False):
    """The stage problem, its guess and bounds, and the compiled functions' build time."""
    problem = load_problem(PROBLEM)
    robot = problem.load_robot()
    limits, settings = problem.resolved_limits(robot), problem.nlp
    m, nx = robot.n, 2 * robot.n + 6
    q_i, q_f = np.array(problem.params.q_i), np.array(problem.params.q_f)
    cl = ClearanceModel(
        robot,
        CollisionModel(robot, limits.exclude_pairs),
        np.arange(m),
        q_i,
        limits.clearance_m,
        (limits.lower, limits.upper),
    )
    t0 = time.perf_counter()
    omega, rate, clear = codegen.twice_differentiable(
        [turning_rate(robot, q_i), null_space_rate(robot, np.arange(m), q_i), cl.function]
    )
    build_s = time.perf_counter() - t0
    funs, (x, u, p) = _steps(omega, rate, m, nx, (conventional, reactionless), substeps)
    ocp = StageProblem(nx, m, conventional, funs[0])
    ocp.add_phase(1, funs[2])
    ocp.add_phase(reactionless - 1, funs[4])
    T, eps, beta = x[2 * m + 3 : 2 * m + 5], x[nx - 1], x[2 * m : 2 * m + 3]
    if inner and substeps > 1:  # clearance and angle rows at the stages' inner RK4 states
        for phase, fun in enumerate(funs[1::2]):
            inner_x = fun(x, u, p)
            Q, B = inner_x[:m, :], inner_x[m:, :]
            if phase == 0:
                peak = ca.vec(ca.vertcat(eps - B, eps + B))
                ocp.add_path(ca.Function("inner_peak", [x, u, p], [peak]), 0.0, np.inf, "peak between nodes", 0)
            rows = ca.Function("inner_clear", [x, u, p], [ca.vec(clear.map(substeps - 1)(Q))])
            ocp.add_path(rows, 0.0, np.inf, "clearance between nodes", phase)
            angles = ca.Function("inner_angles", [x, u, p], [ca.vec(Q)])
            lo_q, hi_q = (np.tile(v, substeps - 1) for v in (limits.lower, limits.upper))
            ocp.add_path(angles, lo_q, hi_q, "angles between nodes", phase)
    ocp.add_path(ca.Function("clear", [x, u, p], [clear(x[:m])]), 0.0, np.inf, "clearance")
    ocp.add_path(ca.Function("peak", [x, u, p], [ca.vertcat(eps - beta, eps + beta)]), 0.0, np.inf, "peak", 0)
    ocp.add_path(ca.Function("rest", [x, u, p], [x[m : 2 * m]]), 0.0, 0.0, "rest at the switch", 1)
    for phase in (1, 2):
        rates = ca.Function("rl_rates", [x, u, p], [rate(x[:m], x[m : 2 * m])])
        ocp.add_path(rates, -limits.velocity, limits.velocity, "reactionless rates", phase)
    for phase, stages in ((0, conventional), (1, reactionless), (2, reactionless)):
        h = T[min(phase, 1)] / stages
        ocp.add_stage_cost(ca.Function("effort", [x, u, p], [settings.w_rate * h * ca.sumsqr(u)]), phase)
    xi = ca.MX.sym("xi", nx)
    start = np.r_[q_i, np.zeros(m + 3)]
    ocp.add_initial(ca.Function("start", [xi, p], [xi[: 2 * m + 3]]), start, start, "start")
    end = np.r_[q_f, np.zeros(m)]
    ocp.add_terminal(ca.Function("end", [xi, p], [xi[: 2 * m]]), end, end, "end at rest")
    ocp.add_terminal_cost(ca.Function("eps", [xi, p], [xi[nx - 1]]))
    X0, U0 = _guess(problem, robot, ocp, conventional, reactionless)
    nominal = np.array(problem.params.durations)
    lo, hi = settings.duration_range[0] * nominal, settings.duration_range[1] * nominal
    big = np.inf
    x_lo = np.r_[limits.lower, -limits.velocity, -big * np.ones(3), lo, 0.0]
    x_hi = np.r_[limits.upper, limits.velocity, big * np.ones(3), hi, big]
    u_lo, u_hi = np.full((m, ocp.stages), -big), np.full((m, ocp.stages), big)
    u_lo[:], u_hi[:] = -limits.acceleration[:, None], limits.acceleration[:, None]
    return ocp, X0, U0, {"x_lo": x_lo, "x_hi": x_hi, "u_lo": u_lo, "u_hi": u_hi}, build_s, rate


def _guess(problem, robot, ocp, conventional: int, reactionless: int):
    """rns-deploy-partial's plan at the stage nodes: states, and the controls (accelerations by
    differences in the conventional phase, the recorded rates in the reactionless one)."""
    rec = solve(problem, "rns-deploy-partial")
    t, q, qd = np.asarray(rec["t"]), np.asarray(rec["q"]), np.asarray(rec["qdot"])
    t_switch = rec["phases"][0]["t1"]
    nodes = np.r_[np.linspace(0, t_switch, conventional + 1), np.linspace(t_switch, t[-1], reactionless + 1)[1:]]
    Q = np.array([np.interp(nodes, t, q[:, j]) for j in range(robot.n)])
    Qd = np.array([np.interp(nodes, t, qd[:, j]) for j in range(robot.n)])
    Qd[:, [conventional, -1]] = 0.0  # at rest at the switch and at the end
    n = ocp.stages
    durations = (t_switch, t[-1] - t_switch)
    X0 = np.vstack(
        [Q, Qd, np.zeros((3, n + 1)), np.repeat(np.array(durations)[:, None], n + 1, 1), np.full((1, n + 1), 1e-2)]
    )
    U0 = np.diff(Qd, axis=1) / np.diff(nodes)
    return X0, U0


def executed(problem, robot, res, conventional: int, rate: ca.Function):
    """The plan as flown: the conventional phase's piecewise-constant accelerations sampled
    exactly, the reactionless phase integrated at 1 ms (RK4 of qdot = P(q) w(t), w linear
    over each stage as the NLP's state and control say); simulated at 1 kHz (planner.model.simulate) into a record with its
    validity block (planner.model.validity). Returns the record and |q(T) - q_f| [rad]."""
    m, X, U = robot.n, res.X, res.U
    T0, T1 = X[2 * m + 3, 0], X[2 * m + 4, 0]
    h0, n1 = T0 / conventional, U.shape[1] - conventional
    h1 = T1 / n1
    t_conv = np.arange(0.0, T0, DT)
    k = np.minimum((t_conv / h0).astype(int), conventional - 1)
    tau = (t_conv - k * h0)[:, None]
    q_c = X[:m, k].T + X[m : 2 * m, k].T * tau + 0.5 * U[:, k].T * tau**2
    qd_c = X[m : 2 * m, k].T + U[:, k].T * tau

    def f(qq, ww):
        return np.array(rate(qq, ww)).ravel()

    q, ts, qs, qds = X[:m, conventional].copy(), [T0], [], []
    for j in range(n1):
        w0, v = X[m : 2 * m, conventional + j], U[:, conventional + j]
        steps = max(1, int(round(h1 / DT)))
        dt = h1 / steps
        for i in range(steps):
            qs.append(q.copy())
            qds.append(f(q, w0 + v * dt * i))
            q = rk4_step(f, q, dt, [w0 + v * dt * (i + c) for c in RK4_STAGES], k1=qds[-1])
            ts.append(ts[-1] + dt)
    qs.append(q.copy())
    qds.append(f(q, X[m : 2 * m, -1]))
    t = np.r_[t_conv, np.array(ts)]
    Q, Qd = np.vstack([q_c, np.array(qs)]), np.vstack([qd_c, np.array(qds)])
    keep = np.r_[np.diff(t) > 1e-9, True]
    traj = Trajectory.from_samples(t[keep], Q[keep], Qd[keep])
    sim = simulate(robot, traj, dt=DT)
    phases = [Phase("conventional", 0.0, T0, False), Phase("reactionless", T0, T0 + T1, True)]
    rec = make_record(PROBLEM, "stage-deploy", robot, sim, phases, {"status": res.status})
    rec["validity"] = validity.check(rec, robot, problem.resolved_limits(robot))
    return rec, float(np.abs(q - np.array(problem.params.q_f)).max())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conventional", type=int, default=20)
    ap.add_argument("--reactionless", type=int, default=12)
    ap.add_argument("--substeps", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--solver", choices=SOLVERS, action="append")
    ap.add_argument("--max-iter", type=int, default=500)
    ap.add_argument("--inner", action="store_true", help="clearance and angle rows at the inner RK4 states too")
    ap.add_argument("--check", action="store_true", help="fly the plan (1 kHz) and check its validity")
    args = ap.parse_args()
    ocp, X0, U0, bounds, build_s, rate = build(args.conventional, args.reactionless, args.substeps, args.inner)
    _, rows = ocp.nlp()
    print(
        f"{args.conventional} + {args.reactionless} stages x {args.substeps} RK4 steps: {ocp.size} variables, "
        f"{len(rows['lbg'])} rows; compiled functions ready in {build_s:.1f} s"
    )
    for solver in args.solver or SOLVERS:
        opts = {"tol": 1e-6, "max_iter": args.max_iter}
        runs = [solve_stages(ocp, X0, U0, bounds, None, solver, opts) for _ in range(args.repeats)]
        res = sorted(runs, key=lambda r: r.wall_s)[len(runs) // 2]
        per = 1e3 / max(res.iterations, 1)
        parts = {k: res.function_times.get(k, 0.0) for k in FUNCTIONS}
        own = res.wall_s - sum(parts.values())
        m = U0.shape[0]
        print(
            f"{solver:7s} {res.status:28s} {res.iterations:4d} iterations  peak at the nodes "
            f"{np.rad2deg(res.X[-1, 0]):.4f} deg  durations {res.X[2 * m + 3, 0]:.2f}/{res.X[2 * m + 4, 0]:.2f} s  "
            f"wall {statistics.median(r.wall_s for r in runs):.2f} s (runs {', '.join(f'{r.wall_s:.2f}' for r in runs)}); per iteration {res.wall_s * per:.1f} ms: "
            f"Hessian {parts['nlp_hess_l'] * per:.1f}, Jacobian {parts['nlp_jac_g'] * per:.1f}, solver {own * per:.1f}"
        )
        if args.check:
            problem = load_problem(PROBLEM)
            rec, miss = executed(problem, problem.load_robot(), res, args.conventional, rate)
            dev = rec["metrics"]["max_dev_deg"]
            print(
                f"        flown at 1 kHz: max dev r/p/y {dev[0]:.3f}/{dev[1]:.3f}/{dev[2]:.3f} deg, end {miss:.2e} rad "
                f"from q_f; {validity.verdict(rec['validity'])}: {rec['validity']}"
            )


if __name__ == "__main__":
    main()
