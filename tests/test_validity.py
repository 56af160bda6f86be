"""Physical validity (SPEC "Physical validity"): clearance, limits, torques, checked by hand.

Clearance is compared with box/cylinder formulas written here (not coal); torques with
Pinocchio's ABA run forward from a zero-momentum state (base twist from the centroidal
map, not from the mass matrix the checker uses); limits with records built by hand.
"""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import planner
from planner import cli, limits, solving
from planner.errors import PlannerError
from planner.model import validity
from planner.model.collision import CollisionModel
from planner.problems import load_problem

# a base box 2 x 2 x 2 m; joint 1 (yaw) on its top face at x = -0.8; link 1 a sphere;
# joint 2 (pitch about y) 0.3 m above the face; link 2 a cylinder along its x
PIVOT_Z, LENGTH, RADIUS, BOX_TOP = 1.3, 1.2, 0.05, 1.0
_LIMIT = 'lower="-1.0" upper="1.0" velocity="0.5" effort="50" acceleration="2.0"'
PROBE_URDF = f"""<?xml version="1.0"?>
<robot name="probe">
  <link name="base_link">
    <inertial><mass value="1000"/><inertia ixx="600" ixy="0" ixz="0" iyy="600" iyz="0" izz="600"/></inertial>
    <collision><geometry><box size="2 2 2"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="-0.8 0 {BOX_TOP}"/><axis xyz="0 0 1"/><limit {_LIMIT}/>
  </joint>
  <link name="link1">
    <inertial><mass value="5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 {PIVOT_Z - BOX_TOP}"/><axis xyz="0 1 0"/><limit {_LIMIT.replace('"-1.0"', '"-2.0"')}/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="{LENGTH / 2} 0 0"/><mass value="10"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="1.2" iyz="0" izz="1.2"/></inertial>
    <collision><origin xyz="{LENGTH / 2} 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="{RADIUS}" length="{LENGTH}"/></geometry></collision>
  </link>
</robot>
"""


def hand_clearance(theta: np.ndarray) -> np.ndarray:
    """Cylinder (pitched down by theta about y) to the box top: lowest rim point minus the face."""
    return PIVOT_Z - LENGTH * np.sin(theta) - RADIUS * np.cos(theta) - BOX_TOP


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    path = tmp_path_factory.mktemp("probe") / "probe.urdf"
    path.write_text(PROBE_URDF)
    return planner.load_robot(path)


def record_of(t, q, qdot, mode="free-floating"):
    return {"t": t.tolist(), "q": q.tolist(), "qdot": qdot.tolist(), "mode": mode}


def pitch_down(t_end=10.0, peak_deg=20.0, n=1001):
    """Joint 2 pitches down to ``peak_deg`` at t_end / 2 and back: the cylinder dips into the base."""
    t = np.linspace(0.0, t_end, n)
    w = math.pi / t_end
    amp = math.radians(peak_deg)
    q = np.zeros((n, 2))
    qdot = np.zeros((n, 2))
    q[:, 1] = amp * np.sin(w * t)
    qdot[:, 1] = amp * w * np.cos(w * t)
    return t, q, qdot


def test_link_through_base_is_flagged_with_pair_time_and_hand_distance(probe):
    t, q, qdot = pitch_down()
    lim = limits.resolve(probe, None)
    block = validity.check(record_of(t, q, qdot), probe, lim)
    assert block["valid"] is False
    assert set(block["clearance_pair"]) == {"base_link", "link2"}
    assert block["clearance_t"] == pytest.approx(5.0, abs=0.011)
    expected = hand_clearance(np.radians(20.0))
    assert expected < -0.1  # the cylinder is well inside the box
    assert block["min_clearance_m"] == pytest.approx(expected, abs=1e-3)
    assert any(line.startswith("clearance base_link-link2") and "t = 5.000 s" in line for line in block["violations"])
    # every sample the checker evaluated agrees with the hand formula
    _, _, _, d = validity.clearance(CollisionModel(probe), t, q)
    seen = ~np.isnan(d)
    assert seen.sum() > 10
    np.testing.assert_allclose(d[seen], hand_clearance(q[seen, 1]), atol=1e-3)


def test_clear_motion_is_valid_and_its_clearance_is_the_hand_value(probe):
    t, q, qdot = pitch_down(peak_deg=5.0)
    block = validity.check(record_of(t, q, qdot), probe, limits.resolve(probe, None))
    assert block["valid"] is True, block["violations"]
    assert block["min_clearance_m"] == pytest.approx(hand_clearance(np.radians(5.0)), abs=1e-3)


@pytest.mark.parametrize(
    ("problem", "planner_name"), [("ptp-3phase", "rns-3phase"), ("deploy-partial", "joint-interp")]
)
def test_windowed_clearance_equals_dense_evaluation(ets7, problem, planner_name):
    """The Lipschitz windows skip samples but never the minimum (real plans of ets7-7dof)."""

    rec = solving.solve(problem, planner_name)
    t, q = np.asarray(rec["t"]), np.asarray(rec["q"])
    cm = CollisionModel(ets7)
    dmin, pidx, imin, d = validity.clearance(cm, t, q)
    dense, pairs = cm.clearance(q)
    assert np.isnan(d).sum() > len(t) // 2  # the bound did save work
    assert dmin == pytest.approx(dense.min(), abs=1e-9)
    assert dense[imin] == pytest.approx(dmin, abs=1e-9) and pidx == int(pairs[imin])


def test_distances_do_not_depend_on_evaluation_order(ets7):
    """No GJK warm start: one configuration gives one distance, whatever was evaluated before."""
    rng = np.random.default_rng(5)
    cm = CollisionModel(ets7)
    q = rng.uniform(-2, 2, (20, ets7.n))
    alone = cm.pair_distances(q[7:8])[0]
    after = cm.pair_distances(q)[7]
    after_other = cm.pair_distances(np.vstack([q[::-1], q[7:8]]))[-1]
    np.testing.assert_allclose(after, alone, rtol=0, atol=1e-12)
    np.testing.assert_allclose(after_other, alone, rtol=0, atol=1e-12)


def test_repeated_time_stamps_give_finite_accelerations():
    t = np.array([0.0, 0.5, 1.0, 1.0, 1.5, 2.0])
    qdot = (2.0 * t)[:, None]
    acc = validity.accelerations(t, qdot)
    np.testing.assert_allclose(acc[:, 0], 2.0)


def test_upper_angle_limits_may_be_tightened_below_zero(ets7):
    upper = list(ets7.upper)
    upper[3] = -0.5
    lim = limits.resolve(ets7, limits.LimitsTable(upper=tuple(upper)))
    assert lim.upper[3] == -0.5
    with pytest.raises(PlannerError, match="finite"):
        limits.resolve(ets7, limits.LimitsTable(velocity=float("nan")))


def test_lipschitz_bound_holds(ets7):
    rng = np.random.default_rng(3)
    cm = CollisionModel(ets7)
    q0 = rng.uniform(ets7.lower, ets7.upper, (200, ets7.n))
    q1 = q0 + rng.normal(0.0, 0.05, q0.shape)
    d0, d1 = cm.pair_distances(q0), cm.pair_distances(q1)
    bound = np.abs(q1 - q0) @ cm.pair_lipschitz.T
    assert np.all(np.abs(d1 - d0) <= bound + 1e-12)
    # joint by joint (each entry is its own bound: the distance from that joint's axis)
    for k in range(ets7.n):
        qk = q0[:40].copy()
        qk[:, k] += rng.uniform(-0.3, 0.3, 40)
        change = np.abs(cm.pair_distances(qk) - d0[:40])
        assert np.all(change <= np.abs(qk[:, k] - q0[:40, k])[:, None] * cm.pair_lipschitz[:, k] + 1e-12), k
    # the bound is per pair: the folded hand (link5-link7) moves with joints 6 and 7 only
    k = next(i for i, p in enumerate(cm.pairs) if {p.a, p.b} == {"link5", "link7"})
    assert np.flatnonzero(cm.pair_lipschitz[k]).tolist() == [5, 6]


def test_always_clear_pairs_are_clear_everywhere_and_colliding_ones_are_not_certified(ets7):
    """always_clear: a certified pair keeps the clearance at random configurations within
    the limits (coal over all pairs at once, not the single-pair path); a pair that some
    configuration brings within the clearance is not certified."""
    cm = CollisionModel(ets7)
    clearance = 0.02
    certified = [k for k in range(len(cm.pairs)) if cm.always_clear(k, ets7.lower, ets7.upper, clearance)]
    names = [{cm.pairs[k].a, cm.pairs[k].b} for k in certified]
    assert {"link1", "link3"} in names
    Q = np.random.default_rng(8).uniform(ets7.lower, ets7.upper, (400, ets7.n))
    D = cm.pair_distances(Q)
    assert D[:, certified].min() >= clearance
    close = np.flatnonzero(D.min(axis=0) < clearance)
    assert len(close) and not set(close) & set(certified)
    # a clearance above the pair's constant distance (0.125 m) is refused
    k = certified[names.index({"link1", "link3"})]
    assert not cm.always_clear(k, ets7.lower, ets7.upper, 0.2)


def _certified_by_every_grid(cm, k, lower, upper, clearance, budget):
    """always_clear's rule with every grid within the budget tried (no early stop)."""
    L = cm.pair_lipschitz[k]
    joints = np.flatnonzero((L > 0) & (upper > lower))
    nodes = 5
    while nodes ** len(joints) <= budget:
        Q = np.tile(lower, (nodes ** len(joints), 1))
        axes = [np.linspace(lower[j], upper[j], nodes) for j in joints]
        Q[:, joints] = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(joints))
        dmin = cm.single_pair_distances(k, Q).min()
        if dmin < clearance:
            return False
        if dmin - L[joints] @ ((upper - lower)[joints] / (nodes - 1)) / 2 >= clearance:
            return True
        nodes = 2 * nodes - 1
    return False


def test_always_clear_stops_early_only_where_no_grid_would_certify(ets7):
    """always_clear stops refining a pair when the finest grid within its budget cannot
    certify it: over ets7-7dof's URDF joint ranges it certifies the same pairs as trying
    every grid, at two clearances."""
    cm = CollisionModel(ets7)
    lower, upper = np.array(ets7.lower, dtype=float), np.array(ets7.upper, dtype=float)
    budget = 2000  # a smaller grid than the default: the same rule, quicker
    for clearance in (0.02, 0.05):
        fast = [cm.always_clear(k, lower, upper, clearance, budget) for k in range(len(cm.pairs))]
        slow = [_certified_by_every_grid(cm, k, lower, upper, clearance, budget) for k in range(len(cm.pairs))]
        assert fast == slow and any(fast) and not all(fast)


def test_position_and_rate_violations_name_joint_time_and_limit(probe):
    t = np.linspace(0.0, 10.0, 1001)
    q = np.zeros((len(t), 2))
    qdot = np.zeros_like(q)
    q[:, 0] = 1.2 * np.sin(math.pi * t / 10)  # joint 1 limit +-1.0 rad, peak 1.2 rad at t = 5
    qdot[:, 0] = 1.2 * math.pi / 10 * np.cos(math.pi * t / 10)
    block = validity.check(record_of(t, q, qdot), probe, limits.resolve(probe, None))
    assert block["joint_limit_margin_rad"] == pytest.approx(-0.2, abs=1e-9)
    line = next(v for v in block["violations"] if v.startswith("position joint1"))
    assert "t = 5.000 s" in line and "upper limit 1.0000" in line
    assert block["max_rate_ratio"] == pytest.approx(1.2 * math.pi / 10 / 0.5, rel=1e-9)
    assert not any(v.startswith("rate") for v in block["violations"])

    fast = 0.9 * math.pi / 2  # joint 1 at 0.9 sin(pi t / 2): 1.41 rad/s against 0.5 rad/s
    q[:, 0] = 0.9 * np.sin(math.pi * t / 2)
    qdot[:, 0] = 0.9 * math.pi / 2 * np.cos(math.pi * t / 2)
    block = validity.check(record_of(t, q, qdot), probe, limits.resolve(probe, None))
    assert block["valid"] is False
    assert block["max_rate_ratio"] == pytest.approx(fast / 0.5, rel=1e-9)
    line = next(v for v in block["violations"] if v.startswith("rate joint1"))
    assert f"{fast:.4g} rad/s" in line and "limit 0.5 rad/s" in line
    # the acceleration of a sine, differenced from the recorded rates
    assert block["max_accel_ratio"] == pytest.approx(0.9 * (math.pi / 2) ** 2 / 2.0, rel=1e-3)
    assert any(v.startswith("acceleration joint1") for v in block["violations"])


def test_torques_equal_forward_dynamics(ets7):
    """Inverse dynamics of the checker against Pinocchio's ABA from a zero-momentum state."""
    rng = np.random.default_rng(7)
    model = ets7.model.copy()
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    idx = ets7.velocity_index()[6:]
    n, nr = ets7.n, ets7.nr
    for _ in range(5):
        q = rng.uniform(-2, 2, n)
        rates = rng.normal(0, 0.5, n + nr)
        tau = rng.normal(0, 20, n + nr)
        qp = ets7.pin_configuration(q)
        ag = pin.computeCentroidalMap(model, data, qp)  # zero centroidal momentum fixes the base twist
        v = np.zeros(model.nv)
        v[idx] = rates
        v[:6] = -np.linalg.solve(ag[:, :6], ag[:, idx] @ rates)
        u = np.zeros(model.nv)
        u[idx] = tau
        acc = pin.aba(model, data, qp, v, u)
        got = validity.inverse_dynamics(
            ets7, q[None], rates[None, :n], acc[idx][None, :n], rates[None, n:], acc[idx][None, n:]
        )
        np.testing.assert_allclose(got[0], tau, rtol=1e-8, atol=1e-8)


def test_wheel_mode_ratios(ets7):
    """RW mode: wheel speed and torque ratios against the URDF's wheel limits (0.2 N m, 628.3 rad/s)."""
    from planner.model.simulate import simulate
    from planner.options import Options
    from planner.planners.maneuvers import make_plan
    from planner.problems import load_problem
    from planner.record import make_record

    # the URDF's wheels saturate: they ride the torque limit, which is valid
    rec = solving.solve("ptp-3phase", "joint-interp", Options(wheels=True))
    v = rec["validity"]
    speed = np.abs(np.asarray(rec["wheel_rate"])).max()
    assert v["max_rw_speed_ratio"] == pytest.approx(speed / 628.3, rel=1e-9)
    assert 1.0 - 1e-6 < v["max_rw_torque_ratio"] <= 1.0 + validity.LIMIT_TOLERANCE
    assert not any(line.startswith("wheel torque") for line in v["violations"])
    # ideal wheels on the same plan: eq. 26 asks far more than a 0.2 N m wheel gives, and the check says so
    problem = load_problem("ptp-3phase")
    plan = make_plan(problem, ets7, Options(), "joint-interp")
    sim = simulate(ets7, plan.traj, dt=1e-3, wheels=True, wheel_limits=(np.inf, np.inf))
    ideal = make_record("ptp-3phase", "joint-interp", ets7, sim, plan.phases, {"status": "success"})
    w = validity.check(ideal, ets7, problem.resolved_limits(ets7))
    assert w["max_rw_torque_ratio"] > 20.0
    assert any(line.startswith("wheel torque") for line in w["violations"]) and not w["valid"]


def test_every_planner_record_carries_validity():

    rec = solving.solve("inspection", "rns-inspection")
    v = rec["validity"]
    for key in ("valid", "min_clearance_m", "clearance_pair", "clearance_t", "joint_limit_margin_rad"):
        assert key in v
    for key in ("max_rate_ratio", "max_accel_ratio", "max_torque_ratio", "violations"):
        assert key in v
    assert v["valid"] is True and 0 < v["max_torque_ratio"] < 1


def test_limits_table_tightens_and_refuses_loosening(ets7):
    lim = limits.resolve(ets7, limits.LimitsTable(velocity=0.5, clearance_m=0.05))
    assert np.all(lim.velocity == 0.5) and lim.clearance_m == 0.05
    with pytest.raises(PlannerError, match="looser than the URDF"):
        limits.resolve(ets7, limits.LimitsTable(velocity=2.0), "p.toml.limits")
    with pytest.raises(PlannerError, match="p.toml.limits.effort: expected one number or 7"):
        limits.resolve(ets7, limits.LimitsTable(effort=(1.0, 2.0)), "p.toml.limits")


def _urdf_arm_length(robot) -> float:
    """The arm's stretched-out length from the URDF's text: the joint origins' offsets from the
    first arm joint's child link out to the end effector's link, summed."""
    root = ET.parse(robot.urdf).getroot()
    by_child = {j.find("child").get("link"): j for j in root.iter("joint")}
    first = next(j for j in root.iter("joint") if j.get("name") == robot.arm_joints[0]).find("child").get("link")
    link, total = robot.end_effector, 0.0
    while link != first:
        joint = by_child[link]
        origin = joint.find("origin")
        total += float(np.linalg.norm([float(x) for x in origin.get("xyz", "0 0 0").split()]))
        link = joint.find("parent").get("link")
    return total


@pytest.mark.parametrize("robot_name", ["ets7", "orbiter"])
def test_default_collision_margin_scales_with_the_arm(request, robot_name):
    """Without ``[limits] clearance_m`` the margin is 0.7 % of the arm's length (checked against
    the URDF's joint offsets); a given margin wins; the table shows the margin beside the clearance."""
    robot = request.getfixturevalue(robot_name)
    assert robot.arm_length == pytest.approx(_urdf_arm_length(robot), rel=1e-9)
    assert limits.resolve(robot, None).clearance_m == pytest.approx(0.007 * _urdf_arm_length(robot), rel=1e-9)
    assert limits.resolve(robot, limits.LimitsTable(clearance_m=0.05)).clearance_m == 0.05
    block = {"min_clearance_m": 0.0251, "clearance_pair": ["link5", "link7"], "clearance_margin_m": 0.02}
    assert validity.clearance_text(block) == "0.025 m link5-link7 (margin 0.02)"


def _ptp_variant(tmp_path, q_i_deg, extra=""):
    src = load_problem("ptp-3phase").path.read_text()
    old = "q_i_deg = [-20, -40, 0, -60, 180, 180, 0]"
    assert old in src
    path = tmp_path / "ptp-variant.toml"
    path.write_text(src.replace(old, f"q_i_deg = {q_i_deg}") + extra)
    return path


@pytest.mark.parametrize("planner_name", ["rns-3phase", "joint-interp"])
def test_configuration_outside_limits_is_refused(tmp_path, capsys, planner_name):
    path = _ptp_variant(tmp_path, "[-20, -400, 0, -60, 180, 180, 0]")
    out = tmp_path / "rec.json"
    code = cli.main(["solve", str(path), "--planner", planner_name, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not out.exists()
    assert len(err) == 1
    assert str(path) in err[0] and "params.q_i" in err[0] and "joint2 = -400.00 deg" in err[0]
    assert "[-90.00, 90.00] deg" in err[0]


def test_colliding_configuration_is_refused(tmp_path, capsys, ets7):
    # shoulder pitched flat, elbow bent 90 deg down: the forearm and hand enter the base box
    q = [0, 90, 0, -90, 180, 180, 0]
    cm = CollisionModel(ets7)
    d, _ = cm.clearance(np.radians([q]))
    assert d[0] < 0
    path = _ptp_variant(tmp_path, str(q))
    code = cli.main(["solve", str(path), "--planner", "joint-interp", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "params.q_i_deg: the configuration is in collision: base_link and link6 overlap by 0.530 m" in err[0]


def test_strict_exits_3_on_an_invalid_plan(tmp_path, capsys):
    out = tmp_path / "rec.json"
    code = cli.main(["solve", "ptp-3phase", "--planner", "inverse-jacobian", "--out", str(out), "--quiet", "--strict"])
    captured = capsys.readouterr()
    assert code == 3 and out.exists()  # the plan is written; the exit status says it is not valid
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "not physically valid" in err[0] and "position joint2" in err[0]
    assert "NO (1)" in captured.out
    code = cli.main(["solve", "ptp-3phase", "--planner", "inverse-jacobian", "--quiet"])
    assert code == 0  # without --strict an invalid baseline is reported, not an error


def test_compare_shows_validity_for_every_planner(capsys, tmp_path):
    """ptp-3phase's trajectory planners (its NLP plan, minutes of IPOPT, has its validity
    checked in tests/test_nlp_plan_ptp3phase.py: here it would be a second solve of the same plan)."""
    text = load_problem("ptp-3phase").path.read_text()
    path = tmp_path / "ptp-3phase.toml"
    path.write_text(text.replace(', "nlp-3phase"]', "]"))
    planners = load_problem(path).planners
    assert "nlp-3phase" not in planners and len(planners) == 4
    code = cli.main(["compare", str(path), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    rows = [line for line in out.splitlines() if line.split() and line.split()[0] in planners]
    assert len(rows) == len(planners)
    for row in rows:
        assert " yes " in row or " NO (" in row


def test_a_failed_distance_query_is_an_error_not_a_clearance(ets7):
    """EPA pushed past what it can do returns -DBL_MAX; that must not pass as a (huge) penetration."""
    cm = CollisionModel(ets7)
    for req in cm.gdata.distanceRequests:
        req.epa_tolerance = 1e-12
    deep = np.radians([[0, 90, 0, -90, 180, 180, 0], [180, -90, 0, 90, 180, 180, 0]])
    try:
        d, _ = cm.clearance(deep)
    except PlannerError as exc:
        assert "coal returned a distance" in str(exc)
    else:
        assert np.all(np.abs(d) < 10.0)  # EPA coped: then the values are real depths
