"""nlp-3phase / nlp-deploy: IPOPT optimum, reactionless re-sampled phases, attitude, trade-off, mesh, errors.

Every solve is the real planner through the registry (warm start from the RNS planner,
IPOPT, re-sampling by the transcription's interpolant, re-simulation). The four optimal
plans are solved once per session; each test reads its invariant off them and checks it
with code independent of the planner's (momentum matrices, a separate attitude
integration, finite differences).
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from planner import cli, controllers
from planner.attitude import quat_conj, quat_exp, quat_mul
from planner.errors import PlannerError
from planner.nlp import curve as nlp
from planner.nlp.rns_curve import fit_curve
from planner.nlp.transcription import hermite5_weights
from planner.problems import load_problem
from planner.registry import Options, solve
from planner.rns import relative_residual
from planner.simulate import Trajectory

CASES = {"ptp-3phase": ("nlp-3phase", "rns-3phase"), "deploy-partial": ("nlp-deploy", "rns-deploy-partial")}


def peak(rec) -> float:
    """Largest roll/pitch/yaw deviation over the maneuver [deg]."""
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


@pytest.fixture(scope="module")
def plans():
    out = {}
    for prob, (planner, rns) in CASES.items():
        out[prob, rns] = solve(prob, rns)
        for objective in ("attitude", "energy"):
            out[prob, objective] = solve(prob, planner, Options(objective=objective))
    return out


def test_quintic_interpolant_reproduces_quintics():
    rng = np.random.default_rng(0)
    p = np.polynomial.Polynomial(rng.normal(size=6))
    data = [p(0), p.deriv()(0), p.deriv(2)(0), p(1), p.deriv()(1), p.deriv(2)(1)]
    s = rng.uniform(0, 1, 50)
    for d in range(4):
        assert np.allclose(hermite5_weights(s, d) @ data, p.deriv(d)(s), atol=1e-10)


# ------------------------------------------------------------ building blocks
def _fold_path(prob="ptp-3phase"):
    problem = load_problem(prob)
    robot = problem.load_robot()
    par, r = problem.params, problem.params.rns
    q0 = par.q_f if prob == "deploy-partial" else par.q_i
    path = controllers.fold_path(
        robot, q0, r.fold_joint, par.fold_angle, 5.0, r.k_p, r.min_singular_value, r.max_path_gain, r.trace_step, 1e-2
    )
    return robot, path


@pytest.mark.parametrize("prob", CASES)
def test_fitted_rns_curve_is_reactionless_between_the_trace_nodes(prob):
    robot, path = _fold_path(prob)
    curve = fit_curve(robot, path.fold, path.trace_q)
    rng = np.random.default_rng(1)
    theta = rng.uniform(curve.lower, curve.upper, 400)
    q, dq = curve.evaluate(theta), curve.evaluate(theta, 1)
    # independent of the fit's own check: the robot's momentum matrices, one configuration at a time
    mwm = np.stack([robot.momentum_matrices(qk)[1] for qk in q])
    res = relative_residual(mwm, dq)
    print(
        f"\n{prob}: degree {curve.series.degree}, residual {res.max():.2e}, position error {curve.position_error:.1e}"
    )
    assert res.max() < 1e-8
    # the fit passes through the trace (RK4 in the fold angle, independent of the fit)
    assert np.abs(curve.evaluate(path.trace_q[:, path.fold]) - path.trace_q).max() < 1e-9
    # the symbolic series (what the NLP uses) equals the numeric one, derivatives included
    th = ca.SX.sym("theta")
    fun = ca.Function("c", [th], [curve.symbolic(th, 0), ca.jacobian(curve.symbolic(th, 0), th)])
    for tk in theta[:5]:
        c0, c1 = (np.array(x).ravel() for x in fun(tk))
        assert np.allclose(c0, curve.evaluate(tk)[0], atol=1e-12) and np.allclose(c1, curve.evaluate(tk, 1)[0])
    # truncation bound (used for the path limits)
    short = curve.series.truncated(1e-5)
    assert short.degree < curve.series.degree
    assert np.abs(short.evaluate(theta) - curve.series.evaluate(theta)).max() <= 1e-5


def test_fit_rejects_a_trace_that_is_not_monotone():
    robot, path = _fold_path()
    with pytest.raises(PlannerError, match="monotone"):
        fit_curve(robot, path.fold, path.trace_q[::-1][np.r_[0:10, 5:20]])


def _fd_jacobian(f, u, h=1e-6):
    cols = []
    for i in range(len(u)):
        e = np.zeros_like(u)
        e[i] = h
        cols.append((f(u + e) - f(u - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def _check_point_function(pf, u, expect, rng):
    """A point function's value against ``expect``, its Jacobian and weighted Hessian against finite differences."""
    value = lambda x: np.array(pf.value(x)).ravel()  # noqa: E731
    assert np.allclose(value(u), expect, rtol=1e-10, atol=1e-12)
    jac = np.array(pf.jacobian(u))
    assert np.allclose(jac, _fd_jacobian(value, u), rtol=1e-5, atol=1e-7 * np.abs(jac).max())
    mu = rng.normal(size=pf.size)
    hess = np.array(ca.densify(pf.hessian(u, mu)))
    fd = _fd_jacobian(lambda x: np.array(pf.jacobian(x)).T @ mu, u)
    assert np.allclose(hess, fd, rtol=1e-4, atol=1e-6 * max(1.0, np.abs(hess).max()))


@pytest.mark.parametrize("objective", ["attitude", "energy"])
def test_compiled_point_function_matches_robot_numerics(objective):
    """The compiled point function and its derivatives against the robot's numeric matrices and finite differences."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    driven = np.array([0, 1, 2, 3])
    q_hold = np.asarray(problem.params.q_i)
    pf = nlp.point_functions(robot, driven, q_hold, objective)
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = q_hold.copy()
        q[driven] += rng.uniform(-0.5, 0.5, 4)
        v = rng.uniform(-1, 1, 4)
        if objective == "attitude":
            w = rng.uniform(-0.01, 0.01, 3)
            u = np.r_[q[driven], v, w]
            mw, mwm = robot.momentum_matrices(q)
            expect = (mw @ w + mwm[:, driven] @ v) / 100.0
        else:
            u = np.r_[q[driven], v]
            lam_m, lam_r = robot.lambdas(q)
            expect = np.atleast_1d(0.5e-3 * v @ (lam_m + lam_r)[np.ix_(driven, driven)] @ v)
        _check_point_function(pf, u, expect, rng)


VARIANTS = {
    "attitude": {},
    "energy": {"objective": "energy"},
    "free-durations": {"free_durations": True},
    "minimax": {"peak_norm": 0},
    "moving-switches": {"rest_at_switches": False},
    "energy-free-durations": {"objective": "energy", "free_durations": True},
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_nlp_derivatives_match_finite_differences(variant):
    """grad_f, jac_g and hess_lag (planner.nlp.problem.NLPProblem.assemble) against finite differences."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    settings = dataclasses.replace(problem.nlp, intervals=(2, 4, 2), **VARIANTS[variant])
    ws = nlp.warm_start(problem, robot, Options(), "rns-3phase")
    built = nlp.build_nlp(robot, ws, settings, problem.resolved_limits(robot))
    _check_derivatives(built.functions, built.bounds, built.nlp["g"].numel())


def test_surrogate_derivatives_with_points_nonlinear_in_x():
    """NLPProblem's derivatives when the point inputs are nonlinear in x (the branch the planners do not use)."""
    from planner.nlp.problem import NLPProblem, PointFunctions

    u, mu = ca.SX.sym("u", 2), ca.SX.sym("mu", 2)
    y = ca.vertcat(ca.sin(u[0]) * u[1] ** 2, ca.exp(0.3 * u[0] * u[1]))
    pf = PointFunctions(
        ca.Function("v", [u], [y]),
        ca.Function("j", [u], [ca.jacobian(y, u)]),
        ca.Function("h", [u, mu], [ca.hessian(ca.dot(mu, y), u)[0]]),
    )
    prob = NLPProblem(pf)
    x = ca.SX.sym("x", 3, 2)
    prob.var(x, 0.5, -2.0, 2.0)
    k = prob.param("k", 1.5)
    vals = prob.point_at(ca.vertcat(ca.cos(x[0, :]) * x[1, :], x[2, :] ** 2 + k * x[0, :]))
    prob.con(vals[0, :] * x[2, :] - 0.1)
    prob.con(ca.sum2(vals[1, :]) + x[1, 0] ** 3)
    nlp_dict, bounds, functions = prob.assemble(ca.sumsqr(vals) + ca.sum1(ca.vec(x) ** 4))
    _check_derivatives(functions, bounds, nlp_dict["g"].numel())


def _check_derivatives(fns, bounds, ng):
    p = bounds["p"]
    rng = np.random.default_rng(3)
    x = bounds["x0"] * (1 + 1e-3 * rng.standard_normal(len(bounds["x0"]))) + 1e-3 * rng.standard_normal(
        len(bounds["x0"])
    )
    lam_f, lam_g = 0.7, rng.normal(size=ng)

    def grad_lag(xx):
        grad = np.array(fns["grad_f"](xx, p)[1]).ravel()
        jac = np.array(ca.densify(fns["jac_g"](xx, p)[1]))
        return lam_f * grad + jac.T @ lam_g

    f = lambda xx: float(fns["grad_f"](xx, p)[0])  # noqa: E731
    g = lambda xx: np.array(fns["jac_g"](xx, p)[0]).ravel()  # noqa: E731
    d = rng.normal(size=len(x))
    h = 1e-6
    grad = np.array(fns["grad_f"](x, p)[1]).ravel()
    assert np.isclose(grad @ d, (f(x + h * d) - f(x - h * d)) / (2 * h), rtol=1e-5)
    jd = np.array(ca.densify(fns["jac_g"](x, p)[1])) @ d
    fd = (g(x + h * d) - g(x - h * d)) / (2 * h)
    assert np.allclose(jd, fd, rtol=1e-5, atol=1e-6 * np.abs(jd).max())
    upper = np.array(ca.densify(fns["hess_lag"](x, p, lam_f, lam_g)))
    hess = upper + np.triu(upper, 1).T
    hd, fd = hess @ d, (grad_lag(x + h * d) - grad_lag(x - h * d)) / (2 * h)
    assert np.allclose(hd, fd, rtol=1e-4, atol=1e-5 * np.abs(hd).max())


def test_continuation_finds_the_same_optimum_after_round_off():
    """A 1e-10 change of the initial guess leaves the optimum of nlp-deploy where it was."""
    problem = load_problem("deploy-partial")
    robot = problem.load_robot()
    built = nlp.build_nlp(
        robot,
        nlp.warm_start(problem, robot, Options(), "rns-deploy-partial"),
        problem.nlp,
        problem.resolved_limits(robot),
    )
    opts = {**problem.nlp.ipopt.options(), "sb": "yes"}
    costs = []
    for seed in (None, 4, 5):
        bounds = dict(built.bounds)
        if seed is not None:
            noise = 1e-10 * np.random.default_rng(seed).standard_normal(len(bounds["x0"]))
            bounds["x0"] = np.clip(bounds["x0"] * (1 + noise), bounds["lbx"], bounds["ubx"])
        res = nlp.solve_nlp(dataclasses.replace(built, bounds=bounds), opts, problem.nlp.jerk_homotopy)
        assert res.success
        costs.append(res.cost)
    print(f"\ncosts {costs}")
    assert np.ptp(costs) <= 1e-6 * costs[0]


# ---------------------------------------------------------------- the plans
@pytest.mark.parametrize("prob", CASES)
@pytest.mark.parametrize("objective", ["attitude", "energy"])
def test_ipopt_succeeds_and_reports(plans, prob, objective):
    rec = plans[prob, objective]
    sol = rec["solver"]
    assert sol["return_status"] == "Solve_Succeeded"
    assert sol["iterations"] > 0 and np.isfinite(sol["cost"])
    assert sol["primal_infeasibility"] < 1e-6 and sol["dual_infeasibility"] < 1e-4
    assert 0 < sol["ipopt_time_s"] <= sol["solve_time_s"]
    assert np.max(np.diff(rec["t"])) <= 0.01 + 1e-9
    q = np.asarray(rec["q"])
    problem = load_problem(prob)
    assert np.allclose(q[0], problem.params.q_i, atol=1e-6) and np.allclose(q[-1], problem.params.q_f, atol=1e-6)
    assert np.allclose(rec["qdot"][0], 0.0, atol=1e-9) and np.allclose(rec["qdot"][-1], 0.0, atol=1e-9)
    # the rate limit holds at the nodes and midpoints; between them the quartic rate of the
    # quintic may bulge slightly beyond it
    vlim = problem.resolved_limits(problem.load_robot()).velocity
    assert np.all(np.abs(rec["qdot"]).max(axis=0) <= vlim * 1.02)


@pytest.mark.parametrize("prob", CASES)
@pytest.mark.parametrize("objective", ["attitude", "energy"])
def test_reactionless_on_every_resampled_sample(plans, prob, objective):
    rec = plans[prob, objective]
    robot = load_problem(prob).load_robot()
    t, q, qd = np.asarray(rec["t"]), np.asarray(rec["q"]), np.asarray(rec["qdot"])
    phases = [p for p in rec["phases"] if p["reactionless"]]
    assert phases
    mask = np.zeros(len(t), bool)
    for p in phases:
        mask |= (t >= p["t0"]) & (t <= p["t1"])
    _, mwm = robot.momentum_batch(q[mask])
    res = relative_residual(mwm, qd[mask])
    print(f"\n{prob}/{objective}: {mask.sum()} samples, relative residual {res.max():.2e}")
    assert res.max() < 1e-5
    assert rec["metrics"]["max_reactionless_residual"] < 1e-5


def _integrate_attitude(robot, rec, substeps=4):
    """Independent attitude: omega_b from the record's q/qdot, midpoint quaternion steps on a finer grid."""
    t = np.asarray(rec["t"])
    q, qd = np.asarray(rec["q"]), np.asarray(rec["qdot"])
    traj = Trajectory.from_samples(t, q, qd)
    tf = np.linspace(t[0], t[-1], substeps * (len(t) - 1) + 1)
    tm = 0.5 * (tf[:-1] + tf[1:])
    qm, vm = traj.sample(tm)
    mw, mwm = robot.momentum_batch(qm)
    omega = -np.linalg.solve(mw, np.einsum("kij,kj->ki", mwm, vm)[..., None])[..., 0]
    quat = np.empty((len(tf), 4))
    quat[0] = (0, 0, 0, 1)
    steps = quat_exp(omega * np.diff(tf)[:, None])
    for k in range(len(tm)):
        quat[k + 1] = quat_mul(quat[k], steps[k])
    return tf, quat


def _angle_deg(a, b):
    rel = quat_mul(quat_conj(a), b)
    return np.rad2deg(2 * np.arcsin(np.clip(np.linalg.norm(rel[..., :3], axis=-1), 0, 1)))


def _nlerp(t, quat, ts):
    out = np.stack([np.interp(ts, t, quat[:, c]) for c in range(4)], axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@pytest.mark.parametrize("prob", CASES)
def test_nlp_attitude_matches_resimulation(plans, prob):
    """The NLP's own quaternion state (attitude objective) equals the re-simulated base attitude."""
    rec = plans[prob, "attitude"]
    t_nodes = np.asarray(rec["metrics"]["nlp_node_t"])
    xi = np.asarray(rec["metrics"]["nlp_base_quat"])
    sim = _nlerp(np.asarray(rec["t"]), np.asarray(rec["base_quat"]), t_nodes)
    err = _angle_deg(xi, sim).max()
    print(f"\n{prob}: NLP vs re-simulated attitude {err:.2e} deg at {len(t_nodes)} nodes")
    assert err < 1e-3


@pytest.mark.parametrize("prob", CASES)
def test_record_attitude_matches_independent_integration(plans, prob):
    """Energy plans carry no NLP attitude: integrate omega_b independently from the record."""
    robot = load_problem(prob).load_robot()
    rec = plans[prob, "energy"]
    tf, quat = _integrate_attitude(robot, rec)
    ref = np.asarray(rec["base_quat"])
    assert _angle_deg(quat[::4], ref).max() < 1e-3


def test_deviation_against_rns_and_tradeoff(plans):
    rows = []
    for prob, (_, rns) in CASES.items():
        base, att, en = plans[prob, rns], plans[prob, "attitude"], plans[prob, "energy"]
        rows.append((prob, peak(base), peak(att), peak(en), att["metrics"]["T_sum"], en["metrics"]["T_sum"]))
        # trade-off: each objective wins on its own measure
        assert en["metrics"]["T_sum"] < att["metrics"]["T_sum"]
        assert peak(att) < peak(en)
    print("\nproblem          rns peak  nlp(att) peak  ratio  nlp(energy) peak  T_sum att  T_sum energy")
    for r in rows:
        print("{:16s} {:8.4f} {:13.4f} {:6.3f} {:17.4f} {:10.1f} {:13.1f}".format(*r[:3], r[2] / r[1], *r[3:]))
    ptp, dep = rows
    assert ptp[2] <= 0.5 * ptp[1], f"nlp-3phase {ptp[2]:.3f} deg vs rns-3phase {ptp[1]:.3f} deg"
    assert dep[2] < dep[1], f"nlp-deploy {dep[2]:.3f} deg vs rns-deploy-partial {dep[1]:.3f} deg"


@pytest.mark.parametrize("prob", CASES)
def test_mesh_doubling_changes_cost_below_one_percent(prob):
    """refine = 1: the default mesh, then every phase's mesh doubled, each solved from the warm start."""
    planner, _ = CASES[prob]
    problem = load_problem(prob)
    refined = dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, refine=1))
    rec = solve(refined, planner, Options(objective="attitude"))
    (coarse, fine) = rec["metrics"]["mesh_history"]
    change = rec["metrics"]["mesh_change"]
    print(
        f"\n{prob} mesh {coarse['intervals']} -> {fine['intervals']}: cost {coarse['cost']:.6g} -> {fine['cost']:.6g}"
    )
    assert fine["intervals"] == [2 * n for n in coarse["intervals"]]
    assert change == pytest.approx(abs(fine["cost"] - coarse["cost"]) / abs(fine["cost"]))
    assert change < 0.01
    assert rec["metrics"]["max_reactionless_residual"] < 1e-5


def test_infeasible_limit_fails_with_ipopt_status(tmp_path, capsys):
    """A rate limit too low to reach q_f in time: SolverError with IPOPT's status, exit 2, no record."""
    src = load_problem("ptp-3phase").path.read_text()
    head = src.split("\n[nlp]")[0]
    problem_file = tmp_path / "ptp-infeasible.toml"
    problem_file.write_text(
        head + "\n[nlp]\nintervals = [4, 8, 4]\n[nlp.ipopt]\nmax_iter = 200\n[limits]\nvelocity = 0.02\n"
    )
    out = tmp_path / "rec.json"
    code = cli.main(["solve", str(problem_file), "--planner", "nlp-3phase", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code != 0
    assert not out.exists()
    assert "solver status:" in err and "Solve_Succeeded" not in err
    assert len(err.strip().splitlines()) == 1


def test_settings_validation():
    with pytest.raises(PlannerError, match="intervals"):
        nlp.NLPSettings(intervals=(1, 4))
    problem = load_problem("ptp-3phase")
    bad = dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, intervals=(10, 10)))
    with pytest.raises(PlannerError, match="one per phase"):
        solve(bad, "nlp-3phase")
    with pytest.raises(PlannerError, match="objective"):
        solve(problem, "nlp-3phase", Options(objective="speed"))
