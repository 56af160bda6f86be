"""The pieces of the NLP planners (planner.planners.nlp.fullarm); their plans on ptp-3phase
and deploy-partial are checked in tests/test_nlp_plan_ptp3phase.py and
tests/test_nlp_plan_deploy.py.

Each test checks its invariant with
code the planner does not use: Pinocchio's CRBA for the reactionless residual, coal (the
validity block) for the clearance, dense sampling for the capsule distances, finite
differences for derivatives.
"""

import casadi as ca
import numpy as np
import pytest
from conftest import crba_reduced, random_q
from test_nlp import _check_derivatives, _check_point_function

from planner import cli
from planner.errors import PlannerError
from planner.limits import default_clearance
from planner.model.collision import CollisionModel
from planner.model.momentum import free_floating_torque
from planner.model.rns import relative_residual
from planner.model.robot import load_robot
from planner.model.validity import inverse_dynamics
from planner.options import Options
from planner.planners.nlp import angle_limits, capsules, clearance, conventional, reactionless, torque
from planner.planners.nlp.failure import SWITCH_MISMATCH_RAD, advice, worst_violation
from planner.planners.nlp.fullarm import driven_joints, make_builder
from planner.planners.nlp.problem import NLPProblem
from planner.planners.nlp.readback import duration_index, read_solution
from planner.planners.nlp.settings import ArmSettings
from planner.planners.nlp.warm_start import WarmStart, rns_plan
from planner.problems import load_problem


def _collision_model(problem, robot) -> CollisionModel:
    """The problem's collision model (its [limits] exclude_pairs), as the planner builds it."""
    return CollisionModel(robot, problem.resolved_limits(robot).exclude_pairs)


def peak(rec) -> float:
    """Largest roll/pitch/yaw deviation over the maneuver [deg]."""
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


# ------------------------------------------------------------ building blocks
def test_momentum_point_function_matches_pinocchio(ets7):
    """The NLP's one robot function (M~_w, M~_wm over the driven joints) against Pinocchio's CRBA."""
    rng = np.random.default_rng(2)
    driven = np.arange(ets7.n)
    q_hold = random_q(ets7, rng)
    pf = reactionless.momentum_function(ets7, driven, q_hold)
    for _ in range(3):
        q = random_q(ets7, rng)
        _, A = crba_reduced(ets7, q)
        mw, mwm = A[:3, :3], A[:3, 3 : 3 + ets7.n]
        expect = np.r_[mw.ravel(order="F"), mwm.ravel(order="F")] / reactionless.MOMENTUM_SCALE
        _check_point_function(pf, q, expect, rng)


def test_energy_point_function_matches_robot_numerics(ets7):
    rng = np.random.default_rng(3)
    driven = np.array([0, 1, 2, 3])
    q_hold = random_q(ets7, rng)
    # the derivatives as compiled, evaluated uncompiled: compiling them costs about a
    # minute, and the compile step is the momentum function's (checked above)
    pf = conventional.energy_function(ets7, driven, q_hold, compiled=False)
    q = q_hold.copy()
    q[driven] += rng.uniform(-0.5, 0.5, 4)
    v = rng.uniform(-1, 1, 4)
    lam_m, lam_r = ets7.lambdas(q)
    expect = np.atleast_1d(0.5e-3 * v @ (lam_m + lam_r)[np.ix_(driven, driven)] @ v)
    _check_point_function(pf, np.r_[q[driven], v], expect, rng)


def _random_motion(robot, rng, count):
    return (
        np.stack([random_q(robot, rng) for _ in range(count)]),
        rng.uniform(-1.0, 1.0, (count, robot.n)),
        rng.uniform(-1.5, 1.5, (count, robot.n)),
    )


def test_free_floating_torque_matches_pinocchio_rnea_and_the_power_balance(ets7):
    """momentum.free_floating_torque (Routh reduction at zero momentum) against Pinocchio's
    RNEA with the base accelerated by the momentum balance (validity.inverse_dynamics), and
    tau . qdot against dT/dt by central differences of the kinetic energy."""
    rng = np.random.default_rng(5)
    s, n = ets7.sym, ets7.n
    qd, qdd = ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    f = ca.Function("tau", [s.q, qd, qdd], [free_floating_torque(s.A, s.q, qd, qdd, n, ets7.nr)])
    Q, V, A = _random_motion(ets7, rng, 6)
    ref = inverse_dynamics(ets7, Q, V, A)[:, :n]
    tau = np.stack([np.array(f(*x)).ravel() for x in zip(Q, V, A)])
    assert np.abs(tau - ref).max() <= 1e-9 * np.abs(ref).max()
    assert np.abs(ref).max() > 10.0

    def energy(q, v):
        mm = ets7.blocks(q)
        h = mm["Mm"] - mm["Mwm"].T @ np.linalg.solve(mm["Mw"], mm["Mwm"])
        return 0.5 * v @ h @ v

    eps = 1e-5
    for q, v, a, t in zip(Q, V, A, tau):
        ahead = energy(q + eps * v + eps**2 / 2 * a, v + eps * a)
        behind = energy(q - eps * v + eps**2 / 2 * a, v - eps * a)
        assert np.isclose(t @ v, (ahead - behind) / (2 * eps), rtol=1e-6, atol=1e-6)


def test_torque_point_function_matches_pinocchio(ets7):
    """The NLP's torque function (compiled value and Jacobian, all joints driven) and, with
    three joints held at rest, its value against validity.inverse_dynamics."""
    rng = np.random.default_rng(6)
    Q, V, A = _random_motion(ets7, rng, 3)
    ref = inverse_dynamics(ets7, Q, V, A)[:, : ets7.n] / torque.TORQUE_SCALE
    pf = torque.torque_function(ets7, np.arange(ets7.n), Q[0])
    assert pf.hessian is None
    for k in range(3):
        _check_point_function(pf, np.r_[Q[k], V[k], A[k]], ref[k], rng)
    driven = np.array([0, 1, 3, 5])
    held = np.zeros_like(V)
    held[:, driven] = V[:, driven]
    acc = np.zeros_like(A)
    acc[:, driven] = A[:, driven]
    q_hold = Q[0]
    Qh = np.tile(q_hold, (3, 1))
    Qh[:, driven] = Q[:, driven]
    ref = inverse_dynamics(ets7, Qh, held, acc)[:, : ets7.n] / torque.TORQUE_SCALE
    value = torque.torque_value(ets7, driven, q_hold)
    for k in range(3):
        u = np.r_[Q[k, driven], V[k, driven], A[k, driven]]
        assert np.allclose(np.array(value(u)).ravel(), ref[k], rtol=1e-10, atol=1e-12)


def test_exact_integration_is_reactionless_and_matches_rk4_convergence(ets7):
    """integrate(): every sample's rate lies in the null space (CRBA), and halving the step
    changes the end point at RK4's fourth order."""
    rng = np.random.default_rng(4)
    ns = reactionless.NullSpace(ets7, np.arange(ets7.n), random_q(ets7, rng))
    t_nodes = np.linspace(0.0, 2.0, 5)
    U = 0.3 * rng.normal(size=(5, ets7.n))
    q0 = random_q(ets7, rng)
    ends = []
    for dt in (0.02, 0.01, 0.005):
        t, q, v = reactionless.integrate(ns, t_nodes, U, q0, dt, backward=False)
        ends.append(q[-1])
    mwm = np.stack([crba_reduced(ets7, qk)[1][:3, 3:10] for qk in q[::40]])
    assert relative_residual(mwm, v[::40]).max() < 1e-12
    ratio = np.abs(ends[0] - ends[1]).max() / np.abs(ends[1] - ends[2]).max()
    assert 12 < ratio < 20, ratio
    # backward from the forward end comes back to the start
    _, qb, _ = reactionless.integrate(ns, t_nodes, U, q[-1], 0.005, backward=True)
    assert np.abs(qb[0] - q0).max() < 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_segment_distance_against_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", 12)
    for p1, p2 in ((False, False), (True, False), (False, True), (True, True)):
        f = ca.Function("d", [x], [capsules.segment_distance(x[:3], x[3:6], x[6:9], x[9:], p1, p2)])
        for _ in range(20):
            a, b, c, d = rng.normal(size=(4, 3))
            if rng.uniform() < 0.3:  # nearly parallel segments
                d = c + (b - a) * rng.uniform(0.5, 2) + 1e-7 * rng.normal(size=3)
            b = a if p1 else b
            d = c if p2 else d
            s = np.linspace(0, 1, 801)[:, None]
            A, B = a + s * (b - a), c + s * (d - c)
            brute = np.linalg.norm(A[:, None] - B[None], axis=-1).min()
            got = float(f(np.r_[a, b, c, d]))
            # exact up to the parallel-segment tolerance (1e-9 relative: sub-micrometre here)
            assert got <= brute + 1e-6 and got >= brute - 5e-3 * np.linalg.norm(b - a + d - c + 1e-3)


def test_box_bound_is_below_the_true_distance():
    rng = np.random.default_rng(6)
    half = np.array([1.25, 1.25, 1.0])
    x = ca.SX.sym("x", 6)
    f = ca.Function("b", [x], [capsules.box_distance_bound(x[:3], x[3:], half)])
    tight = 0
    for _ in range(300):
        a = rng.uniform(-2.5, 2.5, 3)
        b = a + rng.normal(scale=0.4, size=3)
        s = np.linspace(0, 1, 401)[:, None]
        P = a + s * (b - a)
        out = np.maximum(np.abs(P) - half, 0.0)
        true = np.linalg.norm(out, axis=1).min()
        inside = np.all(np.abs(P) < half, axis=1).any()
        bound = float(f(np.r_[a, b]))
        if not inside:
            assert bound <= true + 1e-9
            tight += true - bound < 0.01
        else:
            assert bound < 0.0
    assert tight > 100  # near a face the bound is the distance


def test_cylinder_bound_is_below_the_true_distance():
    """The cylinder base's bound (orbiter-7dof's bus) against a brute-force distance: below it
    everywhere outside, negative inside, tight near the curved side and the flat ends."""
    rng = np.random.default_rng(16)
    radius, half_length = 0.8, 1.0
    f_seg, f_pt = (
        ca.Function("c", [x], [capsules.cylinder_distance_bound(x[:3], x[-3:], radius, half_length, n == 3)])
        for n in (6, 3)
        for x in [ca.SX.sym("x", n)]
    )
    tight = 0
    for k in range(400):
        a = rng.uniform(-1.8, 1.8, 3)
        # every fourth segment along the axis: its projection is a point
        b = a + (np.array([0.0, 0.0, rng.normal(scale=0.4)]) if k % 4 == 0 else rng.normal(scale=0.4, size=3))
        s = np.linspace(0, 1, 401)[:, None]
        P = a + s * (b - a)
        radial = np.maximum(np.hypot(P[:, 0], P[:, 1]) - radius, 0.0)
        axial = np.maximum(np.abs(P[:, 2]) - half_length, 0.0)
        true = np.hypot(radial, axial).min()
        inside = ((radial == 0) & (axial == 0)).any()
        bound = float(f_seg(np.r_[a, b]))
        point = float(f_pt(a))
        true_point = np.hypot(max(np.hypot(a[0], a[1]) - radius, 0.0), max(abs(a[2]) - half_length, 0.0))
        assert point <= true_point + 1e-9
        if not inside:
            assert bound <= true + 1e-9
            tight += true - bound < 0.01
        else:
            assert bound < 0.0
    assert tight > 150  # near the side or an end the bound is the distance


@pytest.mark.parametrize("name", ["ets7", "orbiter"])
def test_capsules_are_conservative_against_coal(name, request):
    """Per body pair, the NLP's clearance (a soft minimum over capsules) never exceeds coal's
    distance of the URDF geometry (ets7-7dof's base a box, orbiter-7dof's a cylinder)."""
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(7)
    cm = CollisionModel(robot)
    Q = random_q(robot, rng, 200)
    cl = clearance.ClearanceModel(robot, cm, np.arange(robot.n), Q[0], 0.0)
    slack = cl.clearance(Q.T)
    assert cl.pairs == list(range(len(cm.pairs))), "every checked pair has capsules"
    caps = slack.T + clearance.CONTACT_MARGIN_M
    true = cm.pair_distances(Q)
    separated = true > 0
    assert np.all(caps[separated] <= true[separated] + 1e-9)
    # and not uselessly loose (measured medians: 0.057 m on link pairs, where a capsule's
    # caps reach a radius beyond its cylinder's ends; 0.058 m against the base box)
    assert np.median(true[separated] - caps[separated]) < 0.08


@pytest.mark.parametrize("name", ["ets7-7dof", "orbiter-7dof", "spart-7dof", "panda-sat"])
def test_flat_ends_stay_conservative_and_only_tighten_the_bound(name):
    """``flat_ends`` (each cylinder's end planes bound its distances too) and ``tight_base``
    (a base box's 26 normals over 4 pieces of each segment): the NLP's
    clearance still never exceeds coal's distance, is never below the capsules' alone,
    and on SPART's URDF clears Link_2 and Link_4, whose capsules' caps overlap at every
    configuration although the cylinders keep 4.2 cm apart (their rows could not be met)."""
    robot = load_robot(name)
    cm = CollisionModel(robot)
    Q = random_q(robot, np.random.default_rng(11), 300)
    plain, flat = (
        clearance.ClearanceModel(robot, cm, np.arange(robot.n), Q[0], 0.0, flat_ends=f, tight_base=f)
        for f in (False, True)
    )
    assert plain.pairs == flat.pairs
    true = cm.pair_distances(Q)[:, flat.pairs]
    caps_plain, caps_flat = (c.clearance(Q.T).T + clearance.CONTACT_MARGIN_M for c in (plain, flat))
    separated = true > 0
    assert np.all(caps_flat[separated] <= true[separated] + 1e-9)
    assert np.all(caps_flat >= caps_plain - 1e-9)
    if name == "spart-7dof":
        row = next(r for r, k in enumerate(flat.pairs) if {cm.pairs[k].a, cm.pairs[k].b} == {"Link_2", "Link_4"})
        needed = default_clearance(robot)  # 3.1 cm
        assert caps_plain[:, row].max() < needed < caps_flat[:, row].min()
    # a base box's bound within 8 cm of coal's distance where they are near (0.44 m without, spart-7dof)
    base = np.array([cm.body_name[1] in (cm.pairs[k].a, cm.pairs[k].b) for k in flat.pairs])
    near = separated & (true < 0.1) & base
    if near.any() and name != "orbiter-7dof":  # orbiter's base is a cylinder
        assert (true - caps_flat)[near].max() < 0.08


@pytest.mark.parametrize("name", ["ets7", "orbiter"])
def test_clearance_rows_see_an_arm_inside_the_base(name, request):
    """Wherever coal finds an arm body inside the base, the NLP's rows of that pair are negative."""
    robot = request.getfixturevalue(name)
    cm = CollisionModel(robot)
    Q = random_q(robot, np.random.default_rng(8), 400)
    true = cm.pair_distances(Q)
    base = [k for k, p in enumerate(cm.pairs) if p.a == cm.body_name[1]]
    inside = np.flatnonzero((true[:, base] < 0).any(axis=1))
    assert inside.size > 5
    cl = clearance.ClearanceModel(robot, cm, np.arange(robot.n), Q[0], 0.02)
    slack = cl.clearance(Q[inside].T)
    for i, k in enumerate(inside):
        for pair in base:
            if true[k, pair] < 0:
                assert slack[cl.pairs.index(pair), i] < 0.0


def test_clearance_point_function_derivatives():
    """The compiled clearance (an MX graph of SX calls) and its exact Jacobian and Hessian
    against finite differences at configurations near contact (where the soft minimum
    bends): ptp-3phase's, as its plan builds it (the same compiled library)."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    ws = rns_plan(problem, robot, Options(), "rns-3phase")
    cl = make_builder(problem, robot, problem.nlp, ws, _collision_model(problem, robot)).cl
    rng = np.random.default_rng(9)
    Q = random_q(robot, rng, 60)
    near = Q[np.argsort(cl.clearance(Q.T).min(axis=0))[:3]]
    assert cl.clearance(near.T).min() < 0.05, "near contact, where the soft minimum bends"
    pf = cl.point_functions()["cl_clearance"]
    for q in near:
        _check_point_function(pf, q, cl.clearance(q[:, None]).ravel(), rng)


def test_interval_margin_holds_between_points(ets7):
    """On paths of constant joint acceleration (|qdot| <= 1 rad/s, |qddot| <= 1.5 rad/s^2,
    intervals of 0.25-1 s) near contact, every row's clearance sampled densely inside an
    interval stays above the mean of its ends less the row's travel margin; and the
    margin is not vacuous: somewhere the clearance comes within a third of it."""
    rng = np.random.default_rng(10)
    cm = CollisionModel(ets7)
    Q = random_q(ets7, rng, 600)
    Q = Q[cm.pair_distances(Q).min(axis=1) < 0.12][:40]
    assert len(Q) >= 20
    cl = clearance.ClearanceModel(ets7, cm, np.arange(ets7.n), Q[0], 0.02)
    s = np.linspace(0.0, 1.0, 41)
    worst, used = np.inf, 0.0
    for q0 in Q:
        h = rng.uniform(0.25, 1.0)
        v0 = rng.uniform(-1.0, 1.0, ets7.n)
        v1 = np.clip(v0 + rng.uniform(-1.5, 1.5, ets7.n) * h, -1.0, 1.0)
        t = s * h
        path = q0[:, None] + v0[:, None] * t + (v1 - v0)[:, None] / (2 * h) * t**2
        D = cl.clearance(path)
        margin = cl.travel_margins(np.column_stack([v0, v1]), np.array([[h, 0.0]]))[:, 0]
        mean = (D[:, 0] + D[:, -1]) / 2
        worst = min(worst, float((D.min(axis=1) - (mean - margin)).min()))
        used = max(used, float(((mean - D.min(axis=1)) / margin).max()))
    assert worst >= -1e-9, f"a clearance fell {-worst:.3g} m below its interval bound"
    assert used > 1 / 3


# the energy objective's robot function is the costliest to compile (about a minute cold):
# its derivatives are checked on the point function alone (test_energy_point_function_*)
VARIANTS = {
    "attitude": {},
    "fixed-durations": {"free_durations": False},
    "torque-rows-everywhere": {"torque_eighths": True, "torque_reactionless": True},
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_nlp_derivatives_match_finite_differences(variant):
    """grad_f, jac_g and hess_lag of the assembled NLP (clearance rows included) against finite differences."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    settings = ArmSettings(intervals=(2, 3, 2), substeps=1, **VARIANTS[variant])
    ws = rns_plan(problem, robot, Options(), "rns-3phase")
    built = make_builder(problem, robot, settings, ws, _collision_model(problem, robot)).build(settings.intervals)
    assert built.clearance_rows > 0
    uncurved = np.array(["torque limit" in lab for lab in built.labels])
    assert uncurved.any()
    _check_derivatives(built.functions, built.bounds, built.nlp["g"].numel(), uncurved)


def test_a_finer_mesh_starts_in_the_coarser_control_space():
    """``refine``: the doubled mesh starts from the coarser plan at that plan's durations; with
    its controls tied to the coarser grid, that start holds the tie rows (where no limit
    clipped it) and the RK4 rows to the integration error. Sampled at the warm start's
    durations instead, the same start misses both."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    settings = ArmSettings(intervals=(2, 3, 2), substeps=2, duration_range=(0.8, 1.3))
    ws = rns_plan(problem, robot, Options(), "rns-3phase")
    b = make_builder(problem, robot, settings, ws, _collision_model(problem, robot))
    coarse = b.build(settings.intervals)
    x = np.asarray(coarse.bounds["x0"], dtype=float).ravel().copy()
    durations = (5.5, 19.0, 5.5)  # not the warm start's 5/20/5 s
    for ph, T in zip(coarse.phases, durations):
        x[duration_index(ph)] = T
    sol = read_solution(coarse, b.ns, x, 0.01)
    at_durations = WarmStart("coarse", tuple(sol.phases), sol.traj)
    at_nominal = WarmStart("coarse", ws.phases, sol.traj)
    (T0, tied, rk4), (_, tied_nominal, _) = (_start_rows(b, settings, w) for w in (at_durations, at_nominal))
    assert T0 == pytest.approx(durations, abs=1e-12)
    assert np.abs(tied).max() < 1e-6  # the differences for qddot: O(1e-8)
    assert np.abs(rk4).max() < 1e-3  # 0.69 s RK4 steps on the exact integration: 2.6e-4
    assert np.abs(tied_nominal).max() > 1.0  # 185: the quintic's breaks fall inside the pieces


def _start_rows(b, settings, start):
    """The durations, the tie rows of the conventional phase (joints no bound clips at the
    start) and the RK4 rows of the doubled mesh at its start from ``start``."""
    fine = b.build(tuple(2 * n for n in settings.intervals), settings.intervals, start)
    x0 = np.asarray(fine.bounds["x0"], dtype=float).ravel()
    g = np.array(ca.Function("g", [fine.nlp["x"], fine.nlp["p"]], [fine.nlp["g"]])(x0, fine.bounds["p"])).ravel()
    labels = np.array(fine.labels).astype(str)
    conv = fine.phases[1].vars
    m, K = conv.tr.m, conv.tr.K
    nodes = np.arange(x0.size)[conv.slice][: 3 * m * K]  # Q, V, Acc of the phase
    lo, hi, xn = (np.asarray(fine.bounds[k], dtype=float).ravel()[nodes] for k in ("lbx", "ubx", "x0"))
    clipped = ((xn - lo <= 1e-12) | (hi - xn <= 1e-12)) & (lo < hi)
    free = ~clipped.reshape(3 * K, m).any(axis=0)
    assert free.sum() >= 4, "the start should leave most joints unclipped"
    tied = g[labels == f"{fine.phases[1].name}: control grid"].reshape(-1, m)
    assert tied.shape == (3 * 3, m)  # three inner nodes, jerk to its second derivative
    assert (labels == f"{fine.phases[0].name}: control grid").sum() == 2 * m  # two inner control nodes
    T0 = [x0[duration_index(ph)] for ph in fine.phases]
    return T0, tied[:, free], g[np.char.endswith(labels, "RK4 step")]


def test_settings_validation(ets7):
    with pytest.raises(PlannerError, match="intervals"):
        ArmSettings(intervals=(1, 4))
    with pytest.raises(PlannerError, match="twice"):
        ArmSettings(joints=("joint1", "joint1"))
    with pytest.raises(PlannerError, match="not an arm joint"):
        driven_joints(ets7, ArmSettings(joints=("joint1", "joint2", "joint3", "rw_x")), "p.toml")
    with pytest.raises(PlannerError, match="at least 4"):
        driven_joints(ets7, ArmSettings(joints=("joint1", "joint2")), "p.toml")


def test_worst_violation_names_the_group():
    """A failed solve's report names the most violated constraint group and row."""
    nlp = NLPProblem({})
    x = ca.SX.sym("x", 3)
    nlp.var(x, 0.0, -10.0, 10.0)
    nlp.con(x[0] + x[1], 0.5, 0.5, label="sum")
    nlp.con(x - ca.DM([0.3, 0.2, 3.0]), -np.inf, 0.0, label="upper")
    problem, bounds, _ = nlp.assemble(ca.sumsqr(x))
    # x = (0, 1, 2): "sum" is off by 0.5, "upper" row 1 by 0.8, rows 0 and 2 hold
    assert worst_violation(problem, bounds, nlp.labels, np.array([0.0, 1.0, 2.0])) == (
        "upper",
        "most violated: upper by 0.8 (row 1 of 3)",
    )
    assert worst_violation(problem, bounds, nlp.labels, np.array([0.3, 0.2, 0.0])) == ("", "no constraint violated")


def test_failure_advice_follows_the_status_then_the_row_group():
    """What to change: the iteration limit for an iteration stop whatever is violated; else
    by the most violated group (clearance, torque, ...); the dynamics rows by default."""
    assert "max_iter" in advice("Maximum_Iterations_Exceeded", "clearance link2-link4 (phase II)")
    assert "clearance_m" in advice("Infeasible_Problem_Detected", "clearance link2-link4 (phase II)")
    assert "effort" in advice("Restoration_Failed", "phase II: torque limit")
    assert "min_singular_value" in advice("Infeasible_Problem_Detected", "phase I: singularity guard")
    assert "intervals" in advice("Restoration_Failed", "phase I: RK4 step")


def test_an_invalid_plan_whose_phases_landed_off_the_rk4_states_says_so(capsys):
    """The warning of an invalid NLP plan names a switch mismatch beyond round-off (its
    reactionless phase integrated exactly landed off the NLP's RK4 state, and the blend
    carried the difference) and what to raise; not below the threshold, not for a plan
    without reactionless phases' mismatch (a conventional planner's)."""
    violation = "position joint4: -5.5744 rad at t = 7.450 s beyond the lower limit -5.4978 rad"

    def record(metrics):
        validity = {"valid": False, "violations": [violation]}
        return {"planner": "nlp-deploy", "problem": "deploy-partial", "metrics": metrics, "validity": validity}

    for mismatch, says in ((0.2146, True), (2 * SWITCH_MISMATCH_RAD, True), (SWITCH_MISMATCH_RAD / 2, False)):
        assert cli._validity_status([record({"switch_mismatch_rad": mismatch})], strict=True) == 3
        err = capsys.readouterr().err
        assert violation in err and ("substeps" in err) == says, err
        assert (f"land {mismatch:.3g} rad" in err) == says
    cli._validity_status([record({"max_dev_deg": [1.0, 2.0, 3.0]})], strict=False)
    assert "substeps" not in capsys.readouterr().err


def test_angle_bounds_leave_the_between_point_overshoot():
    """At the evaluation points the angle bounds sit a_max delta^2 / 8 inside the URDF's
    limits (the most a joint within a_max can overshoot between points delta apart), except
    where the start or end configuration is closer: deploy-partial starts with joint 2 on
    its lower limit."""
    problem = load_problem("deploy-partial")
    robot = problem.load_robot()
    ws = rns_plan(problem, robot, Options(), "rns-deploy-partial")
    limits = problem.resolved_limits(robot)
    b = make_builder(problem, robot, ArmSettings(), ws, _collision_model(problem, robot))
    delta = 0.4
    got = b.phase_limits(delta)
    margin = np.asarray(limits.acceleration) * delta**2 / 8
    lower, upper = np.asarray(limits.lower), np.asarray(limits.upper)
    assert np.isclose(problem.params.q_i[1], lower[1]), "joint 2 starts on its limit"
    assert np.isclose(got["lower"][1, 0], lower[1])
    free = [j for j in range(robot.n) if j != 1]
    assert np.allclose(got["lower"][free, 0], lower[free] + margin[free])
    assert np.allclose(got["upper"][:, 0], upper - margin)


def test_a_joint_starting_on_its_limit_keeps_the_margin_between_points():
    """Where phase_limits cannot tighten a bound (deploy-partial's joint 2 starts on its
    lower limit), rows keep both points of every interval but the plan's first and last
    a_max delta^2 / 8 inside it, delta the interval's length: evaluated at the warm start,
    each row is that point's angle less the limit less the margin."""
    problem = load_problem("deploy-partial")
    robot = problem.load_robot()
    ws = rns_plan(problem, robot, Options(), "rns-deploy-partial")
    settings = problem.nlp
    b = make_builder(problem, robot, settings, ws, _collision_model(problem, robot))
    built = b.build(settings.intervals)
    rows = [i for i, lab in enumerate(built.labels) if lab == angle_limits.ROW_LABEL]
    (conv, rl), steps = settings.intervals, settings.substeps
    points = 4 * conv + 1 + rl * steps + 1  # conventional: nodes and interior points; reactionless: step ends
    assert len(rows) == 2 * (points - 3)  # one joint, one side, both points of points - 3 intervals
    g = np.array(
        ca.Function("g", [built.nlp["x"], built.nlp["p"]], [built.nlp["g"]])(built.bounds["x0"], built.bounds["p"])
    )
    Q, _, H, _, _ = b._clearance_points(built.phases)
    x = ca.vertcat(*b.nlp.x)
    qg = np.array(ca.Function("q", [x], [Q])(built.bounds["x0"]))
    hg = np.array(ca.Function("h", [x], [H])(built.bounds["x0"])).ravel()
    lower, alim = problem.resolved_limits(robot).lower[1], robot.acceleration_limit[1]
    k = np.arange(1, points - 2)
    expect = np.r_[qg[1, k] - lower, qg[1, k + 1] - lower] - alim * np.r_[hg[k], hg[k]] ** 2 / 8
    assert np.allclose(g[rows].ravel(), expect, atol=1e-9)


def _torque_rows(built, phase: str, x0: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The values (points, n) at x0 of a phase's torque rows [N m] (rows column-major, joint fastest)."""
    g = np.array(ca.Function("g", [built.nlp["x"], built.nlp["p"]], [built.nlp["g"]])(x0, p)).ravel()
    rows = [i for i, lab in enumerate(built.labels) if lab == f"{phase}: torque limit"]
    return g[rows].reshape(-1, 7) * torque.TORQUE_SCALE


def test_torque_rows_sit_between_the_points_and_on_the_reactionless_steps(ets7):
    """[nlp] torque_eighths and torque_reactionless: the rows they add are, at the warm
    start, Pinocchio's inverse dynamics of the motion the NLP executes there: phase II's
    quintic at s = 1/8, 3/8, 5/8, 7/8 (its acceleration by differencing its rates), and
    phase I's warm-start path at its RK4 step starts (its acceleration mid-step)."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    ws = rns_plan(problem, robot, Options(), "rns-3phase")
    cm, steps = _collision_model(problem, robot), 8
    counts = []
    for on in (False, True):
        settings = ArmSettings(intervals=(2, 3, 2), substeps=steps, torque_eighths=on, torque_reactionless=on)
        built = make_builder(problem, robot, settings, ws, cm).build(settings.intervals)
        x0, p = built.bounds["x0"], built.bounds["p"]
        names = [ph.name for ph in built.phases]
        counts.append([len(_torque_rows(built, n, x0, p)) for n in names])
    assert counts == [[0, 4 + 3 * 3, 0], [2 * steps, 4 + 3 * 7, 2 * steps]]
    # phase II: the last 4 x 3 rows are the eighths, interval by interval within each s
    ph = built.phases[1]
    tr, nominal = ph.vars.tr, ph.nominal
    traj = tr.trajectory(x0[ph.vars.slice], lambda qa, va: (qa, va))
    t_nodes = tr.node_times([nominal])
    s = np.repeat(torque.EIGHTHS, 3)
    t = t_nodes[:-1][np.tile(np.arange(3), 4)] + s * np.diff(t_nodes)[np.tile(np.arange(3), 4)]
    dt = 1e-5
    q, v = traj.sample(t)
    a = (traj.sample(t + dt)[1] - traj.sample(t - dt)[1]) / (2 * dt)
    ref = inverse_dynamics(robot, q, v, a)[:, : robot.n]
    got = _torque_rows(built, ph.name, x0, p)[-12:]
    assert np.allclose(got, ref, rtol=1e-4, atol=1e-6 * np.abs(ref).max())
    # phase I from the warm start: q, qdot at the step starts, qddot mid-step
    ph = built.phases[0]
    h = ph.nominal / (2 * steps)
    t = ph.t0 + h * np.arange(2 * steps)
    q, v = ws.traj.sample(t)
    a = (ws.traj.sample(t + h / 2 + dt)[1] - ws.traj.sample(t + h / 2 - dt)[1]) / (2 * dt)
    ref = inverse_dynamics(robot, q, v, a)[:, : robot.n]
    got = _torque_rows(built, ph.name, x0, p)
    assert np.abs(ref).max() > 0.1, "the warm start should move in phase I"
    assert np.allclose(got, ref, rtol=0.05, atol=0.05 * np.abs(ref).max())
