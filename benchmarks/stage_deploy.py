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
- between the nodes (``--between``): ``nodes`` none; ``points`` the clearance, angle, attitude and
  reactionless rate rows at the end of every RK4 step inside a stage too (read from the step's own
  outputs); ``intervals`` those and a clearance row on every interval between two such points,
  the NLP planners' bound (the mean less the Lipschitz bound times the travel);
- objective: eps + w_rate sum h |u|^2 (deploy-partial's [nlp] w_rate).

Left out against the planner's NLP: the torque rows, deviation between nodes, the jerk term,
the record (a 1 kHz integration and the validity block); this measures the solve only.
The start: rns-deploy-partial's plan sampled at the nodes (it passes link7 through link2: the
clearance rows must move it); with ``--relax`` the clearance rows are first relaxed to their
values there (:func:`relaxed_solve`). The span timed is the solver call, median of ``--repeats``.
``--add-violated R``: up to R rounds of flying the plan, adding rows where it fails
(:func:`add_violated`) and solving again; ``--check`` flies the last plan and checks it.

    python benchmarks/stage_deploy.py [--conventional 20] [--reactionless 12] [--substeps 2] [--repeats 1]
        [--between nodes|points|intervals] [--relax] [--add-violated R] [--check] [--ipopt KEY=VALUE]
"""

import planner  # noqa: F401, I001 -- first: it pins numpy's kernels before casadi loads numpy

import argparse
import dataclasses
import statistics
import time

import casadi as ca
import numpy as np

from planner.model import codegen, validity
from planner.model.collision import CollisionModel
from planner.model.simulate import simulate
from planner.model.stepper import RK4_STAGES, rk4_step
from planner.model.trajectory import Trajectory
from planner.planners.nlp.clearance import RELAX_EXTRA_M, ClearanceModel
from planner.planners.nlp.reactionless import embed, null_space_rate
from planner.planners.nlp.stages import SOLVERS, StageProblem, solve_stages
from planner.problems import load_problem
from planner.record import Phase, make_record
from planner.solving import solve

DT = 1e-3  # [s] the executed plan's step (the records')
FUNCTIONS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_g", "nlp_f")
PROBLEM = "deploy-partial"
BETWEEN = ("nodes", "points", "intervals")  # where the clearance rows are (see the module docstring)


def turning_rate(robot, q_hold: np.ndarray) -> ca.Function:
    """(q, qdot) -> omega_b = -M~_w^-1 M~_wm qdot [rad/s] (SX, to be compiled)."""
    m = robot.n
    q, qd = ca.SX.sym("q", m), ca.SX.sym("qd", m)
    Mw, Mwm = robot.f_momentum(embed(q_hold, np.arange(m), q))
    return ca.Function("turning_rate", [q, qd], [-ca.solve(Mw, Mwm[:, list(range(m))] @ qd)])


def _steps(omega, rate, m: int, nx: int, durations, substeps: int):
    """The three phases' stage functions (x, u, p) -> (x_next, Q, V, beta, h): besides the next
    state, the angles, rates and attitude at the stage's node and at the end of each RK4 step
    (the last one x_next's), (m | 3, substeps + 1), and the step h [s], for the path rows."""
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
        h, xk = x[2 * m + 3 + phase] / stages / substeps, x
        Q, V, B = [], [], []
        for j in range(substeps + 1):
            tau = j * h
            if phase == 0:  # the angles and rates are polynomial in (x, u): exact and cheap there
                Q.append(x[:m] + tau * x[m : 2 * m] + tau**2 / 2 * u)
                V.append(x[m : 2 * m] + tau * u)
                k1 = None
            else:  # the step's first slope is the rate there
                Q.append(xk[:m])
                V.append(rate(xk[:m], xk[m : 2 * m]))
                k1 = ca.vertcat(V[-1], u, ca.DM.zeros(3), zeros)
            B.append(xk[2 * m : 2 * m + 3])
            if j < substeps:
                xk = rk4_step(f, xk, h, (u,) * len(RK4_STAGES), k1=k1)
        out.append(ca.Function(name, [x, u, p], [xk, ca.horzcat(*Q), ca.horzcat(*V), ca.horzcat(*B), h]))
    return out, (x, u, p)


def _point_rows(ocp, cl, clear, phase: int, substeps: int, limits, between: str):
    """Phase ``phase``'s rows on its stages' points (:func:`_steps`): clearance at the node and,
    ``between`` the nodes, at the inner RK4 points ('points') and on every interval between two
    points by the NLP planners' bound ('intervals': the mean less the Lipschitz bound times the
    travel, :meth:`ClearanceModel.travel_margins`), and the joint angles at the inner points."""
    m, n = ocp.nu, substeps + 1
    x, u, p = ca.MX.sym("x", ocp.nx), ca.MX.sym("u", m), ca.MX.sym("p", 0)
    if between == "nodes" or substeps < 2:
        ocp.add_path(ca.Function("clear", [x, u, p], [clear(x[:m])]), 0.0, np.inf, "clearance", phase)
        return
    Q, V, h = ca.MX.sym("Q", m, n), ca.MX.sym("V", m, n), ca.MX.sym("h")
    if between == "intervals":  # the last point's clearance (x_next's) for the last interval
        D = clear.map(n)(Q)
        margin = cl.travel_margins(V, ca.repmat(h, 1, n))
        rows = ca.vertcat(ca.vec(D[:, :-1]), ca.vec((D[:, :-1] + D[:, 1:]) / 2 - margin))
    else:
        rows = ca.vec(clear.map(n - 1)(Q[:, :-1]))
    fun = ca.Function("clear_points", [x, u, p, Q, V, ca.MX.sym("B", 3, n), h], [rows])
    ocp.add_path(fun, 0.0, np.inf, f"clearance ({between})", phase)
    angles = ca.Function("inner_angles", [x, u, p, Q], [ca.vec(Q[:, 1:-1])])
    lo_q, hi_q = (np.tile(v, substeps - 1) for v in (limits.lower, limits.upper))
    ocp.add_path(angles, lo_q, hi_q, "angles between nodes", phase)


def build(conventional: int, reactionless: int, substeps: int, between: str = "nodes"):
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
    ocp.add_phase(1, funs[1])
    ocp.add_phase(reactionless - 1, funs[2])
    T, eps, beta = x[2 * m + 3 : 2 * m + 5], x[nx - 1], x[2 * m : 2 * m + 3]
    for phase in range(3):
        _point_rows(ocp, cl, clear, phase, substeps, limits, between)
    if between != "nodes" and substeps > 1:  # the attitude bound at the conventional stages' inner points
        Q, V, B = (ca.MX.sym(n, k, substeps + 1) for n, k in (("Q", m), ("V", m), ("B", 3)))
        inner_b = B[:, 1:-1]
        peak = ca.Function("inner_peak", [x, u, p, Q, V, B], [ca.vec(ca.vertcat(eps - inner_b, eps + inner_b))])
        ocp.add_path(peak, 0.0, np.inf, "peak between nodes", 0)
    ocp.add_path(ca.Function("peak", [x, u, p], [ca.vertcat(eps - beta, eps + beta)]), 0.0, np.inf, "peak", 0)
    ocp.add_path(ca.Function("rest", [x, u, p], [x[m : 2 * m]]), 0.0, 0.0, "rest at the switch", 1)
    Qs, Vs = ca.MX.sym("Q", m, substeps + 1), ca.MX.sym("V", m, substeps + 1)
    rates = ca.Function("rl_rates", [x, u, p, Qs, Vs], [ca.vec(Vs[:, :-1])])  # the node's, the inner points'
    for phase in (1, 2):
        lo_v, hi_v = np.tile(-limits.velocity, substeps), np.tile(limits.velocity, substeps)
        ocp.add_path(rates, lo_v, hi_v, "reactionless rates", phase)
    for phase, stages in ((0, conventional), (1, reactionless), (2, reactionless)):
        h = T[min(phase, 1)] / stages
        ocp.add_stage_cost(ca.Function("effort", [x, u, p], [settings.w_rate * h * ca.sumsqr(u)]), phase)
    xi = ca.MX.sym("xi", nx)
    ocp.add_terminal(ca.Function("clear_end", [xi, p], [clear(xi[:m])]), 0.0, np.inf, "clearance")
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
    return ocp, X0, U0, {"x_lo": x_lo, "x_hi": x_hi, "u_lo": u_lo, "u_hi": u_hi}, build_s, rate, clear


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


def relaxed_solve(ocp, X0, U0, bounds, p, solver, opts):
    """A solve with the clearance rows relaxed to the guess (each lowered to its value there
    less RELAX_EXTRA_M where it is violated; to a loose tolerance), then the NLP itself from its
    solution, warm (the NLP planners' clearance continuation). The result's wall time and
    iterations, and its function times, cover both solves."""
    nlp, rows = ocp.nlp()
    g0 = np.array(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(ocp.pack(X0, U0), [])).ravel()
    lbg = rows["lbg"].copy()
    clear = np.array([label.startswith("clearance") for label in rows["labels"]])
    lbg[clear] = np.minimum(lbg[clear], g0[clear] - RELAX_EXTRA_M)
    loose = {**opts, "tol": 1e-3, "acceptable_tol": 1e-2}
    first = solve_stages(ocp, X0, U0, {**bounds, "lbg": lbg}, p, solver, loose)
    warm = {"warm_start_init_point": "yes", "mu_init": 1e-5} if solver == "ipopt" else {}
    res = solve_stages(ocp, first.X, first.U, bounds, p, solver, {**opts, **warm}, warm=first)
    times = {k: v + first.function_times.get(k, 0.0) for k, v in res.function_times.items()}
    print(f"        relaxed: {first.status} in {first.iterations} iterations, {first.wall_s:.2f} s")
    return dataclasses.replace(
        res, iterations=res.iterations + first.iterations, wall_s=res.wall_s + first.wall_s, function_times=times
    )


def _row_at(clear, m: int, substeps: int, phase: int, frac: float) -> ca.Function:
    """(x, u, p, Q, V, B, h) -> (clearance, angles) at the fraction ``frac`` of a stage of
    ``phase``: the conventional phase's exact polynomial there, a reactionless stage's cubic
    Hermite interpolation of its RK4 points (angles and rates at both ends of a step)."""
    n = substeps + 1
    x, u, p = ca.MX.sym("x", 2 * m + 6), ca.MX.sym("u", m), ca.MX.sym("p", 0)
    Q, V, B, h = ca.MX.sym("Q", m, n), ca.MX.sym("V", m, n), ca.MX.sym("B", 3, n), ca.MX.sym("h")
    if phase == 0:
        t = frac * substeps * h
        q = x[:m] + t * x[m : 2 * m] + t**2 / 2 * u
    else:
        j = min(int(frac * substeps), substeps - 1)
        th = frac * substeps - j
        h00, h10, h01, h11 = 2 * th**3 - 3 * th**2 + 1, th**3 - 2 * th**2 + th, -2 * th**3 + 3 * th**2, th**3 - th**2
        q = h00 * Q[:, j] + h10 * h * V[:, j] + h01 * Q[:, j + 1] + h11 * h * V[:, j + 1]
    return ca.Function(f"at_{phase}_{int(1e6 * frac)}", [x, u, p, Q, V, B, h], [ca.vertcat(clear(q), q)])


def add_violated(ocp, clear, limits, cmodel, rec, res, conventional: int, substeps: int, every: int = 5) -> int:
    """Rows at the flown plan's worst sample of each stage where it comes closer than the
    validity margin or leaves a joint's range (every ``every``-th 1 kHz sample, coal): the
    clearance and the angles there (:func:`_row_at`), in that stage only. Returns how many
    stages got rows."""
    m = ocp.nu
    t, q = np.asarray(rec["t"])[::every], np.asarray(rec["q"])[::every]
    d, _ = cmodel.clearance(q)
    beyond = np.maximum(limits.lower - q, q - limits.upper).max(axis=1)
    bad = np.maximum(limits.clearance_m - d, beyond / 10.0)  # [m], a joint's excess as 0.1 m / rad
    T0, T1 = res.X[2 * m + 3, 0], res.X[2 * m + 4, 0]
    h0, h1 = T0 / conventional, T1 / (ocp.stages - conventional)
    worst: dict = {}
    for tk, b in zip(t, bad):
        if b <= 0:
            continue
        if tk < T0:
            k, frac, phase = int(tk / h0), tk / h0 % 1.0, 0
        else:
            s = min((tk - T0) / h1, ocp.stages - conventional - 1e-9)
            k, frac = int(s), s % 1.0
            phase, k = (1, 0) if k == 0 else (2, k - 1)
        if b > worst.get((phase, k), (0.0, 0.0))[0]:
            worst[(phase, k)] = (b, frac)
    lo, hi = (
        np.r_[0.0 * np.ones(clear.size1_out(0)), limits.lower],
        np.r_[np.inf * np.ones(clear.size1_out(0)), limits.upper],
    )
    for (phase, k), (_, frac) in worst.items():
        ocp.add_path(_row_at(clear, m, substeps, phase, frac), lo, hi, "flown violation", phase, stages=(k,))
    return len(worst)


def _option(text: str) -> tuple[str, object]:
    """An IPOPT option KEY=VALUE, its value a number where it reads as one."""
    key, _, value = text.partition("=")
    for kind in (int, float):
        try:
            return key, kind(value)
        except ValueError:
            pass
    return key, value


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conventional", type=int, default=20)
    ap.add_argument("--reactionless", type=int, default=12)
    ap.add_argument("--substeps", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--solver", choices=SOLVERS, action="append")
    ap.add_argument("--max-iter", type=int, default=500)
    ap.add_argument(
        "--between",
        choices=BETWEEN,
        default="nodes",
        help="rows between the nodes: none, at the inner RK4 points, or also on the intervals between points",
    )
    ap.add_argument(
        "--add-violated", type=int, default=0, metavar="ROUNDS", help="re-solve with rows where the flown plan fails"
    )
    ap.add_argument("--relax", action="store_true", help="first solve with the clearance rows relaxed to the guess")
    ap.add_argument("--ipopt", action="append", default=[], metavar="KEY=VALUE", help="an IPOPT option (repeatable)")
    ap.add_argument("--check", action="store_true", help="fly the plan (1 kHz) and check its validity")
    args = ap.parse_args()
    problem = load_problem(PROBLEM)
    robot = problem.load_robot()
    limits = problem.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    for solver in args.solver or SOLVERS:
        # a problem of its own for each solver: --add-violated adds rows to it
        ocp, X0, U0, bounds, build_s, rate, clear = build(
            args.conventional, args.reactionless, args.substeps, args.between
        )
        _, rows = ocp.nlp()
        print(
            f"{args.conventional} + {args.reactionless} stages x {args.substeps} RK4 steps: {ocp.size} variables, "
            f"{len(rows['lbg'])} rows; compiled functions ready in {build_s:.1f} s"
        )
        opts = {"tol": 1e-6, "max_iter": args.max_iter, **dict(_option(o) for o in args.ipopt)}
        solve_ = relaxed_solve if args.relax else solve_stages
        runs = [solve_(ocp, X0, U0, bounds, None, solver, opts) for _ in range(args.repeats)]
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
        warm = {"mu_init": 1e-4}  # from the last plan: its rows' multipliers do not fit the new NLP
        for round_ in range(args.add_violated):
            rec, _ = executed(problem, robot, res, args.conventional, rate)
            added = add_violated(ocp, clear, limits, cmodel, rec, res, args.conventional, args.substeps)
            if not added:
                break
            res = solve_stages(ocp, res.X, res.U, bounds, None, solver, {**opts, **warm})
            print(
                f"        round {round_ + 1}: rows at {added} more stages; {res.status} in {res.iterations} "
                f"iterations, {res.wall_s:.2f} s"
            )
        if args.check:
            rec, miss = executed(problem, robot, res, args.conventional, rate)
            dev = rec["metrics"]["max_dev_deg"]
            print(
                f"        flown at 1 kHz: max dev r/p/y {dev[0]:.3f}/{dev[1]:.3f}/{dev[2]:.3f} deg, end {miss:.2e} rad "
                f"from q_f; {validity.verdict(rec['validity'])}: {rec['validity']}"
            )


if __name__ == "__main__":
    main()
