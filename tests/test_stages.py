"""The NLP in stage order (planner.planners.nlp.stages) and the compiled functions CasADi
differentiates twice (planner.model.codegen.twice_differentiable): CasADi's own AD through
the compiled library gives the symbolic derivatives and runs the library's functions;
IPOPT and FATROP reach the same optimum of one stage-ordered reactionless problem on
ets7-7dof, whose states an independent integration (the CRBA's projector, numpy RK4)
reproduces, and FATROP reads the stages the problem declares."""

import casadi as ca
import numpy as np
import pytest
from conftest import crba_base_rates, crba_reduced

from planner.errors import PlannerError
from planner.model import codegen
from planner.model.stepper import RK4_STAGES, rk4_step
from planner.planners.nlp.reactionless import momentum_value, null_space_step, project, split_momentum
from planner.planners.nlp.stages import StageProblem, solve_stages
from planner.problems import load_problem

STAGES = 8
DURATION_S = 4.0


def _wavy() -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("stages_wavy", [x], [ca.vertcat(ca.sin(x[0]) * x[1] ** 2, ca.exp(x[0] * x[1]) + x[2] ** 3)])


def _called(fun: ca.Function) -> set:
    """Names of the functions an MX function calls, through MX functions it calls."""
    names = set()
    for k in range(fun.n_instructions()):
        node = fun.instruction_MX(k)
        if node.is_call():
            inner = node.which_function()
            names.add(inner.name())
            if inner.is_a("MXFunction"):
                names |= _called(inner)
    return names


def test_a_twice_differentiable_function_gives_casadis_symbolic_derivatives_from_its_library():
    base = _wavy()
    (loaded,) = codegen.twice_differentiable([base])
    if not codegen.find_compiler():
        pytest.skip("no C compiler: the functions stay CasADi's")
    assert loaded.class_name() == "External"
    for derivative in (loaded.jacobian(), loaded.forward(1), loaded.reverse(1), loaded.reverse(1).jacobian()):
        assert derivative.class_name() == "External", derivative.name()
    # the Hessian's second-order sweep is the library's Jacobian of the reverse sweep
    assert "jac_adj1_stages_wavy" in _called(loaded.reverse(1).forward(3))
    n = 6
    X, MU = ca.MX.sym("X", 3, n), ca.MX.sym("MU", 2, n)

    def derivatives(f):
        lag = ca.sum1(ca.sum2(MU * f.map(n)(X)))
        return ca.Function("d", [X, MU], [ca.jacobian(f.map(n)(X), ca.vec(X)), ca.hessian(lag, ca.vec(X))[0]])

    rng = np.random.default_rng(3)
    x, mu = rng.normal(size=(3, n)), rng.normal(size=(2, n))
    for got, want in zip(derivatives(loaded)(x, mu), derivatives(base)(x, mu)):
        want = np.array(want)
        assert np.abs(np.array(got) - want).max() <= 1e-12 * (1 + np.abs(want).max())
    # and the symbolic Hessian is the true one: central differences of the gradient
    grad = ca.Function("g", [X, MU], [ca.gradient(ca.sum1(ca.sum2(MU * base.map(n)(X))), ca.vec(X))])
    hess, step = np.array(derivatives(loaded)(x, mu)[1]), 1e-6
    for col in (0, 4, 3 * n - 1):
        e = np.zeros(3 * n)
        e[col] = step
        xp, xm = ((x.ravel(order="F") + s * e).reshape(3, n, order="F") for s in (1, -1))
        fd = (np.array(grad(xp, mu)) - np.array(grad(xm, mu))).ravel() / (2 * step)
        assert np.allclose(hess[:, col], fd, atol=1e-6)


def _reactionless_problem():
    """q (7) driven by u (7) through one RK4 step a stage of qdot = P(q) u (P the projector
    onto the null space of M~_wm), least control and a soft end at q_f, rates within 1 rad/s."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    m = robot.n
    momentum = momentum_value(robot, np.arange(m), np.zeros(m))
    q, u, p = ca.MX.sym("q", m), ca.MX.sym("u", m), ca.MX.sym("p", 1)
    h = p[0]
    rates = project(split_momentum(momentum(q), m)[1], u)
    q_i = np.array(problem.params.q_i)
    q_f = q_i + np.array([0.3, -0.2, 0.4, 0.1, -0.3, 0.2, 0.1])
    ocp = StageProblem(m, m, STAGES, null_space_step(ca.Function("rate", [q, u], [rates])), np_=1)
    ocp.add_path(ca.Function("rates", [q, u, p], [rates]), -1.0, 1.0, "joint rates")
    ocp.add_initial(ca.Function("start", [q, p], [q]), q_i, q_i, "start")
    ocp.add_stage_cost(ca.Function("effort", [q, u, p], [h * ca.sumsqr(u)]))
    ocp.add_terminal_cost(ca.Function("end", [q, p], [100 * ca.sumsqr(q - q_f)]))
    X0 = q_i[:, None] + np.outer(q_f - q_i, np.linspace(0, 1, STAGES + 1))
    U0 = np.repeat(((q_f - q_i) / DURATION_S)[:, None], STAGES, axis=1)
    return robot, ocp, X0, U0


@pytest.fixture(scope="module")
def solved():
    robot, ocp, X0, U0 = _reactionless_problem()
    bounds = {"u_lo": -2.0, "u_hi": 2.0}
    p = [DURATION_S / STAGES]
    return robot, ocp, {s: solve_stages(ocp, X0, U0, bounds, p, s, {"tol": 1e-10}) for s in ("ipopt", "fatrop")}


def test_ipopt_and_fatrop_reach_the_same_optimum_of_the_same_stage_ordered_nlp(solved):
    _, ocp, res = solved
    ipopt, fatrop = res["ipopt"], res["fatrop"]
    assert ipopt.status == "Solve_Succeeded" and ipopt.success, ipopt.status
    assert fatrop.status == "fatrop status 0" and fatrop.success, fatrop.status
    assert fatrop.cost == pytest.approx(ipopt.cost, rel=1e-9)
    assert np.abs(fatrop.X - ipopt.X).max() < 1e-6 and np.abs(fatrop.U - ipopt.U).max() < 1e-6
    assert fatrop.structure == {"nx": [ocp.nx] * (ocp.stages + 1), "nu": [ocp.nu] * ocp.stages + [0]}


def _numpy_rk4(rate, x, u, h: float, sub: int) -> np.ndarray:
    """x after ``sub`` classic RK4 steps of xdot = rate(x, u) over h [s] (numpy, u held)."""
    x, dt = np.array(x, dtype=float), h / sub
    for _ in range(sub):
        k1 = rate(x, u)
        k2 = rate(x + dt / 2 * k1, u)
        k3 = rate(x + dt / 2 * k2, u)
        k4 = rate(x + dt * k3, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_the_stage_states_are_what_an_independent_integration_of_the_control_reaches(solved):
    """Each stage's control, integrated with the CRBA's null-space projector (Pinocchio, numpy
    RK4 at 16 steps a stage), lands on the NLP's next state: the NLP's steps are the
    reactionless dynamics, not another motion."""
    robot, ocp, res = solved
    X, U = res["ipopt"].X, res["ipopt"].U
    h = DURATION_S / STAGES

    def coupling(q):
        Mr = crba_reduced(robot, q)[1]
        return Mr[:3, 3 : 3 + robot.n]

    def rate(q, u):
        M = coupling(q)
        return u - np.linalg.pinv(M) @ (M @ u)

    sub = 16
    for k in range(ocp.stages):
        q = _numpy_rk4(rate, X[:, k], U[:, k], h, sub)
        assert np.abs(q - X[:, k + 1]).max() < 1e-4, k
    assert np.abs(X[:, -1] - X[:, 0]).max() > 0.1, "the plan should move"


def test_a_stage_function_of_the_wrong_shape_is_refused():
    x = ca.MX.sym("x", 2)
    step = ca.Function("step", [x, ca.MX.sym("u", 1), ca.MX.sym("p", 0)], [x])
    ocp = StageProblem(2, 1, 3, step)
    with pytest.raises(PlannerError, match="path rows 'bad': expected inputs of sizes"):
        ocp.add_path(ca.Function("bad", [x, ca.MX.sym("p", 0)], [x]), 0, 1, "bad")
    with pytest.raises(PlannerError, match="unknown NLP solver 'snopt'"):
        solve_stages(ocp, np.zeros((2, 4)), np.zeros((1, 3)), solver="snopt")


PHASE_STAGES = (6, 6)
DURATION_RANGE_S = (2.0, 8.0)  # each phase's free duration
DRIFT_WEIGHT = 1e4  # [1/rad^2] the base's drift against the control effort
# [1/s] each second of either phase, against the effort: the reactionless phase's duration
# interior (at 0.5 it reaches its lower bound, and FATROP 1.1.8 then spins without end at its
# 21st iteration, bounds or rows, where IPOPT converges in 23)
TIME_WEIGHT = 0.2
SUBSTEPS = 2  # RK4 steps a stage


def _two_phase_problem():
    """A deployment in miniature: a conventional phase (qdot = u, the base turning at
    omega_b = -M~_w^-1 M~_wm u, integrated into beta) to a free switch configuration, then a
    reactionless phase (qdot = P(q) u, beta held) to q_f; both durations free, held as states.
    x = (q (7), beta (3) [rad], T (2) [s]); least drift |beta_N|^2, control effort and time."""
    problem = load_problem("deploy-partial")
    robot = problem.load_robot()
    m = robot.n
    momentum = momentum_value(robot, np.arange(m), np.zeros(m))
    x, u, p = ca.MX.sym("x", m + 5), ca.MX.sym("u", m), ca.MX.sym("p", 0)
    q, T = x[:m], x[m + 3 :]
    Mw, Mwm = split_momentum(momentum(q), m)
    turning = ca.Function("turning", [x, u], [ca.vertcat(u, -ca.solve(Mw, Mwm @ u), ca.DM.zeros(2))])
    still = ca.Function("still", [x, u], [ca.vertcat(project(Mwm, u), ca.DM.zeros(5))])

    def step(name, rate, phase):
        h, xk = T[phase] / PHASE_STAGES[phase] / SUBSTEPS, x
        for _ in range(SUBSTEPS):
            xk = rk4_step(rate, xk, h, (u,) * len(RK4_STAGES))
        return ca.Function(name, [x, u, p], [xk])

    ocp = StageProblem(m + 5, m, PHASE_STAGES[0], step("conventional", turning, 0))
    ocp.add_phase(PHASE_STAGES[1], step("reactionless", still, 1))
    rates = [ca.Function("rates", [x, u, p], [f(x, u)[:m]]) for f in (turning, still)]
    for phase, fun in enumerate(rates):
        ocp.add_path(fun, -1.0, 1.0, "joint rates", phase)
        h = T[phase] / PHASE_STAGES[phase]
        ocp.add_stage_cost(ca.Function("effort", [x, u, p], [h * (ca.sumsqr(u) + TIME_WEIGHT)]), phase)
    q_i, q_f = np.array(problem.params.q_i), np.array(problem.params.q_f)
    xi = ca.MX.sym("xi", m + 5)
    ocp.add_initial(ca.Function("start", [xi, p], [xi[: m + 3]]), np.r_[q_i, 0, 0, 0], np.r_[q_i, 0, 0, 0], "start")
    ocp.add_terminal(ca.Function("end", [xi, p], [xi[:m]]), q_f, q_f, "end")
    ocp.add_terminal_cost(ca.Function("drift", [xi, p], [DRIFT_WEIGHT * ca.sumsqr(xi[m : m + 3])]))
    n = ocp.stages
    X0 = np.vstack(
        [q_i[:, None] + np.outer(q_f - q_i, np.linspace(0, 1, n + 1)), np.zeros((3, n + 1)), np.full((2, n + 1), 5.0)]
    )
    U0 = np.repeat(((q_f - q_i) / 10.0)[:, None], n, axis=1)
    lo, hi = DURATION_RANGE_S
    bounds = {"x_lo": np.r_[np.full(m + 3, -np.inf), lo, lo], "x_hi": np.r_[np.full(m + 3, np.inf), hi, hi]}
    return robot, ocp, X0, U0, bounds


@pytest.fixture(scope="module")
def two_phase():
    robot, ocp, X0, U0, bounds = _two_phase_problem()
    return robot, ocp, {s: solve_stages(ocp, X0, U0, bounds, None, s, {"tol": 1e-9}) for s in ("ipopt", "fatrop")}


def test_a_two_phase_problem_in_stage_order_reaches_the_same_optimum_with_ipopt_and_fatrop(two_phase):
    _, ocp, res = two_phase
    ipopt, fatrop = res["ipopt"], res["fatrop"]
    assert ipopt.success and fatrop.success, (ipopt.status, fatrop.status)
    assert fatrop.cost == pytest.approx(ipopt.cost, rel=1e-7)
    assert np.abs(fatrop.X - ipopt.X).max() < 1e-5
    n0 = PHASE_STAGES[0]
    # FATROP found the stages though the two phases carry different rows
    assert fatrop.structure == {"nx": [ocp.nx] * (ocp.stages + 1), "nu": [ocp.nu] * ocp.stages + [0]}
    lo, hi = DURATION_RANGE_S
    T = ipopt.X[-2:, 0]
    assert (
        np.all((T >= lo - 1e-6) & (T <= hi + 1e-6))
        and lo + 0.1 < T[1] < hi - 0.1
        and np.allclose(ipopt.X[-2:], T[:, None])
    )
    # the conventional phase turns the base, the reactionless one does not
    beta = ipopt.X[-5:-2]
    assert np.abs(beta[:, n0]).max() > 1e-6 and np.allclose(beta[:, n0:], beta[:, [n0]], atol=1e-12)


def test_each_phases_stages_are_its_own_dynamics_by_an_independent_integration(two_phase):
    """Each stage's control integrated with Pinocchio's CRBA (numpy RK4, 32 steps a stage):
    the base rate from zero momentum in the first phase, the null-space projector in the
    second, lands on the NLP's next state."""
    robot, ocp, res = two_phase
    X, U = res["ipopt"].X, res["ipopt"].U
    m, n0 = robot.n, PHASE_STAGES[0]

    def turning(x, u):
        omega = crba_base_rates(robot, x[None, :m], u[None], np.zeros((1, len(robot.wheel_joints))))[0]
        return np.r_[u, omega, 0, 0]

    def still(x, u):
        M = crba_reduced(robot, x[:m])[1][:3, 3 : 3 + m]
        return np.r_[u - np.linalg.pinv(M) @ (M @ u), np.zeros(5)]

    sub = 32
    for k in range(ocp.stages):
        phase = 0 if k < n0 else 1
        rate = (turning, still)[phase]
        x = _numpy_rk4(rate, X[:, k], U[:, k], X[m + 3 + phase, k] / PHASE_STAGES[phase], sub)
        assert np.abs(x - X[:, k + 1]).max() < 1e-3, (k, np.abs(x - X[:, k + 1]).max())


def test_rows_of_a_phase_that_does_not_exist_are_refused():
    x = ca.MX.sym("x", 2)
    step = ca.Function("step", [x, ca.MX.sym("u", 1), ca.MX.sym("p", 0)], [x])
    ocp = StageProblem(2, 1, 3, step)
    assert ocp.add_phase(2, step) == 1 and ocp.stages == 5
    rows = ca.Function("rows", [x, ca.MX.sym("u", 1), ca.MX.sym("p", 0)], [x])
    with pytest.raises(PlannerError, match="path rows 'r': no phase 2"):
        ocp.add_path(rows, 0, 1, "r", phase=2)


def test_rows_line_up_with_their_labels_and_bounds_across_phases_of_different_rows():
    """g at a random point against the rows rebuilt by hand, stage by stage: per stage its
    dynamics, then its phase's path rows in the order added (rows for every phase included,
    also in a phase added after them), stage 0 then the initial rows, the terminal rows last."""
    nx, nu = 3, 2
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("p", 1)

    def dyn(a):
        return ca.Function(f"f{int(10 * a)}", [x, u, p], [a * x + ca.vertcat(u, 0) * p[0] + a])

    def rows(n, c):
        return ca.Function(
            f"c{n}_{int(10 * c)}",
            [x, u, p],
            [ca.vertcat(*[c * (i + 1) * ca.sin(x[i % nx]) + u[i % nu] for i in range(n)])],
        )

    xi = ca.MX.sym("xi", nx)
    ini, ter = ca.Function("ini", [xi, p], [xi[:2] * p[0]]), ca.Function("ter", [xi, p], [xi * 7])
    steps, own = [dyn(1.1), dyn(2.1), dyn(3.1)], [[rows(2, 1.0)], [rows(1, 2.0), rows(3, 3.0)], []]
    shared = rows(2, 0.5)
    ocp = StageProblem(nx, nu, 2, steps[0], np_=1)
    ocp.add_path(shared, -9, 9, "shared")  # before the later phases exist: still theirs
    ocp.add_phase(1, steps[1])
    ocp.add_phase(3, steps[2])
    for j, funs in enumerate(own):
        for q, fun in enumerate(funs):
            ocp.add_path(fun, -10.0 * (j + 1) - q, 50, f"phase {j} rows {q}", phase=j)
    ocp.add_initial(ini, -1, 1, "init")
    ocp.add_terminal(ter, -5, 5, "term")
    nlp, bounds = ocp.nlp()
    rng = np.random.default_rng(1)
    w, pv = rng.standard_normal(ocp.size), rng.standard_normal(1)
    got = np.array(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(w, pv)).ravel()
    X, U = ocp.split(w)
    want, labels, lbg = [], [], []

    def put(label, values, lo):
        values = np.array(values).ravel()
        want.extend(values), labels.extend([label] * len(values)), lbg.extend(np.broadcast_to(lo, values.shape))

    k = 0
    for j, n in enumerate((2, 1, 3)):
        for _ in range(n):
            put("dynamics", X[:, k + 1] - np.array(steps[j](X[:, k], U[:, k], pv)).ravel(), 0.0)
            put("shared", shared(X[:, k], U[:, k], pv), -9.0)
            for q, fun in enumerate(own[j]):
                put(f"phase {j} rows {q}", fun(X[:, k], U[:, k], pv), -10.0 * (j + 1) - q)
            if k == 0:
                put("init", ini(X[:, 0], pv), -1.0)
            k += 1
    put("term", ter(X[:, -1], pv), -5.0)
    assert bounds["labels"] == labels
    assert np.allclose(got, want, atol=1e-12) and np.array_equal(bounds["lbg"], lbg)
    assert len(bounds["ubg"]) == len(got)


def test_path_rows_read_what_their_phases_step_computes_and_a_row_of_other_shapes_is_refused():
    """A step's outputs after x_next reach the path rows that ask for them (here the state
    halfway through the stage): g is the row evaluated on the step's own output, stage by
    stage; a row whose extra input the step does not have is refused when the NLP is built."""
    nx, nu = 2, 1
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("p", 0)
    half = ca.sin(x) + 0.5 * u
    step = ca.Function("halves", [x, u, p], [half + 0.5 * u * x, ca.horzcat(x, half)])
    ocp = StageProblem(nx, nu, 3, step)
    points = ca.MX.sym("points", nx, 2)
    ocp.add_path(ca.Function("mid", [x, u, p, points], [ca.sumsqr(points[:, 1]) + u]), 0, 4, "halfway")
    nlp, rows = ocp.nlp()
    w = np.random.default_rng(2).standard_normal(ocp.size)
    got = np.array(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(w, [])).ravel()
    X, U = ocp.split(w)
    for k in range(ocp.stages):
        mid = np.array(step(X[:, k], U[:, k], [])[1])[:, 1]
        assert np.isclose(got[3 * k + nx], mid @ mid + U[0, k], atol=1e-12), k
    assert rows["labels"][nx : nx + 1] == ["halfway"]
    wide = ca.MX.sym("wide", nx, 3)
    ocp.add_path(ca.Function("bad", [x, u, p, wide], [wide[:, 0]]), 0, 1, "wide")
    with pytest.raises(PlannerError, match=r"path rows 'wide': expected the shared inputs of phase 0's step"):
        ocp.nlp()


def test_a_warm_solve_from_an_optimum_stays_there_and_overridden_row_bounds_bind(two_phase):
    """From IPOPT's optimum with its multipliers the same NLP ends where it started in a few
    iterations; the joint rates' rows with tighter bounds given in their place hold those."""
    _, ocp, res = two_phase
    _, _, X0, U0, bounds = _two_phase_problem()
    first = res["ipopt"]
    warm = {"tol": 1e-9, "warm_start_init_point": "yes", "mu_init": 1e-9}
    again = solve_stages(ocp, first.X, first.U, bounds, None, "ipopt", warm, warm=first)
    assert again.success and again.iterations <= 5, (again.status, again.iterations)
    assert again.cost == pytest.approx(first.cost, rel=1e-9)
    nlp, rows = ocp.nlp()
    g_of = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
    rates = np.array([label == "joint rates" for label in rows["labels"]])
    g = np.array(g_of(ocp.pack(first.X, first.U), [])).ravel()
    limit = 0.8 * np.abs(g[rates]).max()  # binding: the optimum's fastest rate is beyond it
    lbg, ubg = rows["lbg"].copy(), rows["ubg"].copy()
    lbg[rates], ubg[rates] = -limit, limit
    tight = solve_stages(ocp, X0, U0, {**bounds, "lbg": lbg, "ubg": ubg}, None, "ipopt", {"tol": 1e-9})
    g = np.array(g_of(ocp.pack(tight.X, tight.U), [])).ravel()
    assert tight.success and np.abs(g[rates]).max() <= limit + 1e-7
    assert tight.cost > first.cost


def test_rows_at_some_stages_of_a_phase_sit_in_those_stages_rows_only():
    """Rows given ``stages`` come after their stage's other rows at those stages alone, with
    their values and bounds there (and the step's shared outputs of those stages); stages
    outside the phase, repeated, or without a phase are refused."""
    nx, nu = 2, 1
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("p", 0)
    step = ca.Function("twice", [x, u, p], [0.9 * x + u, ca.cos(x) * u])
    ocp = StageProblem(nx, nu, 2, step)
    ocp.add_phase(4, step)
    ocp.add_path(ca.Function("all", [x, u, p], [x[0] - u]), -1, 1, "every stage")
    shared = ca.MX.sym("s", nx)
    some = ca.Function("some", [x, u, p, shared], [ca.vertcat(shared[1] * x[1], u**2)])
    ocp.add_path(some, -3, 3, "at two stages", phase=1, stages=(3, 1))
    nlp, rows = ocp.nlp()
    w = np.random.default_rng(4).standard_normal(ocp.size)
    got = np.array(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(w, [])).ravel()
    X, U = ocp.split(w)
    want, labels = [], []
    for k in range(ocp.stages):
        want += list(X[:, k + 1] - np.array(step(X[:, k], U[:, k], [])[0]).ravel()) + [X[0, k] - U[0, k]]
        labels += ["dynamics"] * nx + ["every stage"]
        if k - 2 in (1, 3):
            s = np.array(step(X[:, k], U[:, k], [])[1]).ravel()
            want += [s[1] * X[1, k], U[0, k] ** 2]
            labels += ["at two stages"] * 2
    assert rows["labels"] == labels and np.allclose(got, want, atol=1e-12)
    assert list(rows["lbg"][np.array(labels) == "at two stages"]) == [-3.0] * 4
    for stages, phase in (((4,), 1), ((1, 1), 1), ((0,), None)):
        with pytest.raises(PlannerError, match="path rows 'bad': expected distinct stages of one phase"):
            ocp.add_path(some, 0, 1, "bad", phase=phase, stages=stages)
