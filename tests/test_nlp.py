"""The NLP machinery (planner.planners.nlp.problem, planner.planners.nlp.transcription) and the NLP planners'
failure paths; the planners' plans are checked in tests/test_nlp_plan_ptp3phase.py and
tests/test_nlp_plan_deploy.py.

The derivative helpers here (finite differences of point functions and of an assembled
NLP's gradient, constraint Jacobian and Hessian of the Lagrangian) are shared with it.
"""

import casadi as ca
import numpy as np
import pytest
from conftest import small_nlp_problem

from planner.errors import PlannerError
from planner.options import Options
from planner.planners.nlp.pointmaps import Memo
from planner.planners.nlp.problem import NLPProblem, PointFunctions, casadi_jacobian, compile_point
from planner.planners.nlp.reactionless import tie_controls
from planner.planners.nlp.settings import ipopt_options
from planner.planners.nlp.transcription import (
    PhaseSpec,
    Transcription,
    attitude_defects,
    attitude_midpoints,
    hermite5_weights,
)
from planner.problems import list_problems, load_problem
from planner.solving import solve


def test_quintic_interpolant_reproduces_quintics():
    rng = np.random.default_rng(0)
    p = np.polynomial.Polynomial(rng.normal(size=6))
    data = [p(0), p.deriv()(0), p.deriv(2)(0), p(1), p.deriv()(1), p.deriv(2)(1)]
    s = rng.uniform(0, 1, 50)
    for d in range(6):
        assert np.allclose(hermite5_weights(s, d) @ data, p.deriv(d)(s), atol=1e-9)


def _tie_rows(pieces, T: float, intervals: int, ratio: int) -> np.ndarray:
    """tie_pieces(ratio) of a phase of ``intervals`` whose node data come from numpy
    polynomials: ``pieces`` [(t_start, [p_joint0, p_joint1])], each used from its start on."""
    tr = Transcription([PhaseSpec("II", T, intervals, False, (T / 2, 2 * T))], 2, ca.SX)
    t = np.linspace(0.0, T, intervals + 1)
    data = np.zeros((3, intervals + 1, 2))
    for k, tk in enumerate(t):
        polys = [ps for t0, ps in pieces if tk >= t0 - 1e-12][-1]
        data[:, k] = [[p.deriv(d)(tk) for p in polys] for d in range(3)]
    x = np.concatenate([data[0].ravel(), data[1].ravel(), data[2].ravel(), [T]])
    return np.array(ca.Function("rows", [tr.x], [tr.tie_pieces(ratio)])(x))


def test_control_grid_rows_hold_exactly_on_the_coarse_control_space():
    """The refined mesh's rows (``[nlp] refine``) vanish on quintics of the coarse mesh and only there."""
    rng = np.random.default_rng(3)
    T, P = 2.0, np.polynomial.Polynomial
    quintic = [P(rng.normal(size=6)) for _ in range(2)]
    assert np.abs(_tie_rows([(0.0, quintic)], T, 4, 4)).max() < 1e-9
    sextic = [q + P([0] * 6 + [1.0]) for q in quintic]
    assert np.abs(_tie_rows([(0.0, sextic)], T, 4, 2)).max() > 1e-2
    # two quintics joined C2 at t = 1 (a coarse node for ratio 2, inside a piece for ratio 4)
    bump = P.fromroots([1.0, 1.0, 1.0])  # zero with its first two derivatives at t = 1
    second = [q + 0.5 * bump * P([0, 0, 1]) for q in quintic]
    pieces = [(0.0, quintic), (1.0, second)]
    assert np.abs(_tie_rows(pieces, T, 4, 2)).max() < 1e-9
    assert np.abs(_tie_rows(pieces, T, 4, 4)).max() > 1e-2
    U = ca.SX.sym("u", 3, 7)
    f = ca.Function("rows", [U], [tie_controls(U, 3)])
    coarse = rng.normal(size=(3, 3))
    linear = np.column_stack([np.interp(np.arange(7) / 3, [0, 1, 2], c) for c in coarse]).T
    assert np.abs(np.array(f(linear))).max() < 1e-12
    kinked = linear.copy()
    kinked[1, 4] += 0.1
    assert np.abs(np.array(f(kinked))).max() > 0.05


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
    if pf.hessian is None:  # a function whose curvature the NLP leaves out
        return
    mu = rng.normal(size=pf.size)
    hess = np.array(ca.densify(pf.hessian(u, mu)))
    fd = _fd_jacobian(lambda x: np.array(pf.jacobian(x)).T @ mu, u)
    assert np.allclose(hess, fd, rtol=1e-4, atol=1e-6 * max(1.0, np.abs(hess).max()))


def test_surrogate_derivatives_with_points_nonlinear_in_x():
    """NLPProblem's derivatives when the point inputs are nonlinear in x (the branch the planners do not use)."""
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


def _check_derivatives(fns, bounds, ng, uncurved=None):
    """grad_f, jac_g (every row) and hess_lag against finite differences; ``uncurved``
    (bool per row) marks rows whose curvature the NLP leaves out by design (their
    multipliers are zero in the Hessian check)."""
    p = bounds["p"]
    rng = np.random.default_rng(3)
    x = bounds["x0"] * (1 + 1e-3 * rng.standard_normal(len(bounds["x0"]))) + 1e-3 * rng.standard_normal(
        len(bounds["x0"])
    )
    lam_f, lam_g = 0.7, rng.normal(size=ng)
    if uncurved is not None:
        lam_g[np.asarray(uncurved)] = 0.0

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


def test_settings_are_refused_before_any_solve(tmp_path):
    problem = load_problem("ptp-3phase")
    bad = tmp_path / "ptp.toml"
    src = problem.path.read_text()
    assert "\nintervals = [8, 30, 8]" in src  # else the copy would solve the problem unchanged
    bad.write_text(src.replace("\nintervals = [8, 30, 8]", "\nintervals = [10, 10]"))
    with pytest.raises(PlannerError, match="one per phase"):
        solve(load_problem(bad), "nlp-3phase")
    with pytest.raises(PlannerError, match="objective"):
        solve(problem, "nlp-3phase", Options(objective="speed"))


def test_no_wall_time_limit_by_default_and_a_given_one_stops_with_its_ipopt_status(tmp_path):
    """No problem and no default caps the wall time (an answer must not depend on the load:
    IPOPT gets no max_wall_time, only max_iter); ``--ipopt max_wall_time`` stays a user
    option and ends a long solve with IPOPT's own status."""
    for name in list_problems():
        nlp = load_problem(name).nlp
        if nlp is not None:
            opts = ipopt_options(nlp, Options())
            assert "max_wall_time" not in opts and opts["max_iter"] >= 1, name
    problem = small_nlp_problem(tmp_path, "ptp-walltime", 1000)
    with pytest.raises(PlannerError, match="Maximum_WallTime_Exceeded") as info:
        solve(problem, "nlp-3phase", Options(ipopt=(("max_wall_time", 0.5),)))
    assert "most violated:" in str(info.value)


def test_attitude_midpoints_and_defects_follow_an_exact_rotation():
    """Body rates varying in time about a fixed axis: the quaternion is exp(theta(t) a / 2)
    in closed form. The Hermite midpoint the attitude objective samples matches it to
    O(h^4); the plain average of the ends (no slope term) or a flipped slope term does not."""
    axis = np.array([1.0, -2.0, 2.0]) / 3.0

    def theta(t):
        return 0.3 * t + 0.05 * t**2  # [rad], rate 0.3 + 0.1 t

    def quat(t):
        return np.r_[np.sin(theta(t) / 2) * axis, np.cos(theta(t) / 2)][:, None]

    def rate(t):
        return ((0.3 + 0.1 * t) * axis)[:, None]

    t0, h = 1.0, 0.4
    args = (ca.DM([[h]]), quat(t0), quat(t0 + h), rate(t0), rate(t0 + h))
    exact = quat(t0 + h / 2)
    mid = np.array(attitude_midpoints(*args))
    assert np.abs(mid - exact).max() < 1e-6
    assert np.abs(0.5 * (quat(t0) + quat(t0 + h)) - exact).max() > 1e-4  # the slope term matters
    flipped = np.array(attitude_midpoints(args[0], args[2], args[1], args[4], args[3]))  # ends swapped
    assert np.abs(flipped - exact).max() > 1e-3
    defect = np.array(attitude_defects(args[0], args[1], args[2], args[3], rate(t0 + h / 2), args[4]))
    assert np.abs(defect).max() < 1e-6
    wrong = np.array(attitude_defects(args[0], args[1], args[2], args[3], 2 * rate(t0 + h / 2), args[4]))
    assert np.abs(wrong).max() > 1e-3


def test_a_memo_evaluates_once_per_input():
    """pointmaps: a Memo evaluates its function again only for a new input, and then
    gives that input's values, also inside an MX graph."""
    u = ca.SX.sym("u", 2)
    f = ca.Function("f", [u], [ca.vertcat(ca.sin(u[0]) * u[1], u[0] ** 3)])
    rng = np.random.default_rng(1)
    z1, z2 = rng.normal(size=(2, 9)), rng.normal(size=(2, 9))
    memo = Memo("f_memo", f.map(9))
    first = np.array(memo(z1))
    kept = memo.last
    assert np.array_equal(np.array(memo(z1.copy())), first) and memo.last is kept
    assert np.allclose(np.array(memo(z2)), np.array(f.map(9)(z2)), rtol=0, atol=0) and memo.last is not kept
    x = ca.MX.sym("x", 2, 9)
    g = ca.Function("g", [x], [memo(x) * 2])  # inside an MX graph, as the NLP's derivative functions call it
    assert np.array_equal(np.array(g(z1)), 2 * first)


def test_a_compiled_point_function_differentiates_through_its_own_jacobian(tmp_path, monkeypatch):
    """The library's ``jac_<name>`` (what CasADi calls to differentiate the loaded function
    in an MX graph) is a call of the compiled ``<name>_jac``, not a second copy of its code,
    and it gives the same Jacobian as CasADi's own and as finite differences."""
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    u = ca.SX.sym("u", 3)
    value = ca.Function("pf_jac_test", [u], [ca.vertcat(ca.sin(u[0]) * u[1] ** 2, u[2] * ca.exp(u[0]))])
    pf = compile_point(value)
    own = value.jacobian()
    wrapper = casadi_jacobian(value, pf.jacobian)
    assert wrapper.is_a("MXFunction") and wrapper.n_instructions() < 10
    assert wrapper.name() == own.name() and wrapper.name_in() == own.name_in()
    x = np.array([0.4, -1.3, 0.7])
    assert np.array_equal(np.array(wrapper(x, 0)), np.array(pf.jacobian(x)))
    assert np.allclose(np.array(wrapper(x, 0)), np.array(own(x, 0)), rtol=1e-14, atol=0)
    um = ca.MX.sym("u", 3)  # CasADi's AD through the loaded library: its jac_ is found and right
    jac_mx = ca.Function("through", [um], [ca.jacobian(pf.value(um), um)])
    h = 1e-7
    fd = np.column_stack(
        [(np.array(value(x + h * e)) - np.array(value(x - h * e))).ravel() / (2 * h) for e in np.eye(3)]
    )
    assert np.allclose(np.array(jac_mx(x)), fd, atol=1e-7)
