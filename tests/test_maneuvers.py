"""The paper's maneuvers (issue 3): problem files, planners, acceptance figures on real runs."""

import dataclasses
import math

import numpy as np
import pytest

from planner import registry
from planner.errors import PlannerError
from planner.model.attitude import deviation_deg
from planner.model.rns import relative_residual
from planner.model.simulate import simulate
from planner.options import Options
from planner.planners import maneuvers
from planner.planners.frames import frame_positions
from planner.planners.kinds import RNSPathSettings
from planner.planners.maneuvers import make_plan
from planner.planners.rns_path import fold_path
from planner.problems import PROBLEMS_DIR, load_problem
from planner.record import reactionless_mask
from planner.registry import get_planner
from planner.solving import solve

PROBLEMS = ("inspection", "ptp-3phase", "deploy-full", "deploy-partial")


@pytest.fixture(scope="module")
def problems():
    return {name: load_problem(name) for name in PROBLEMS}


@pytest.fixture(scope="module")
def robot(problems):
    return problems["ptp-3phase"].load_robot()


@pytest.fixture(scope="module")
def run(problems):
    """Solve (problem, planner[, wheels]) once per module."""
    cache = {}

    def get(problem, planner, wheels=False):
        key = (problem, planner, wheels)
        if key not in cache:
            cache[key] = solve(problems[problem], planner, Options(wheels=wheels))
        return cache[key]

    return get


def _arrays(rec):
    return np.asarray(rec["t"]), np.asarray(rec["q"]), np.asarray(rec["qdot"])


def _residual_in_reactionless_phases(robot, rec):
    """|M~_wm qdot| / (|M~_wm| |qdot|) on the record samples of the reactionless phases, recomputed."""
    t, q, qd = _arrays(rec)
    from planner.record import Phase

    mask = reactionless_mask(t, [Phase(**p) for p in rec["phases"]])
    _, mwm = robot.momentum_batch(q[mask])
    return relative_residual(mwm, qd[mask]), mask


# ---------------------------------------------------------------- problem files


@pytest.mark.parametrize("name", PROBLEMS)
def test_problem_files_load_into_frozen_dataclasses(problems, name):
    prob = problems[name]
    assert prob.robot == "ets7-7dof"
    assert prob.default_planner in prob.planners
    assert all(p in registry.planners() for p in prob.planners)
    assert type(prob.params) is maneuvers.KINDS[prob.kind]
    with pytest.raises(dataclasses.FrozenInstanceError):
        prob.params.k_p = 2.0


def test_degree_keys_are_converted(problems):
    p = problems["ptp-3phase"].params
    assert p.q_f[0] == pytest.approx(math.radians(-120))
    assert p.fold_angle == pytest.approx(-math.pi)
    assert p.rns.trace_step == pytest.approx(math.radians(0.05))


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("k_g = 100.0", "k_g = 100.0\nfoo = 1", "foo"),
        ("k_g = 100.0", 'k_g = "fast"', "k_g"),
        ("k_g = 100.0", "k_g = -1.0", "k_g"),
        ("duration = 20.0", "duration = 0.0", "duration"),
        ("damping = 0.05", "damping = 0.05\nbar = 2", "bar"),
    ],
)
def test_bad_values_name_file_and_key(tmp_path, old, new, key):
    src = (PROBLEMS_DIR / "inspection.toml").read_text()
    assert old in src
    path = tmp_path / "inspection.toml"
    path.write_text(src.replace(old, new, 1))
    with pytest.raises(PlannerError) as err:
        load_problem(path)
    msg = str(err.value)
    assert str(path) in msg and key in msg and "\n" not in msg


def test_joint_interp_is_one_planner_for_two_kinds(problems):
    assert "joint-interp" in problems["ptp-3phase"].planners
    assert "joint-interp" in problems["deploy-partial"].planners
    assert set(maneuvers.PLANNERS) == {
        "rns-inspection",
        "wrist-inverse-jacobian",
        "rns-3phase",
        "joint-interp",
        "inverse-jacobian",
        "transpose-jacobian",
        "rns-deploy",
        "rns-deploy-partial",
    }
    with pytest.raises(PlannerError, match="valid planners"):
        get_planner("no-such-planner")


# ------------------------------------------------------------------- inspection


def test_inspection_reactionless_camera_turn(run, robot, problems):
    rns = run("inspection", "rns-inspection")
    conv = run("inspection", "wrist-inverse-jacobian")
    m_rns, m_conv = rns["metrics"], conv["metrics"]
    assert max(m_rns["max_dev_deg"]) < 0.01
    assert m_rns["max_reactionless_residual"] < 1e-6
    for m in (m_rns, m_conv):
        assert m["camera_orientation_error_rad"] < 1e-3
    # the conventional wrist-only controller disturbs the base clearly more
    assert max(m_conv["max_dev_deg"]) > 0.05
    assert max(m_conv["max_dev_deg"]) > 100 * max(m_rns["max_dev_deg"])
    # the camera really turned by pi about the base x axis: recompute from the record
    q = np.asarray(rns["q"])
    _, rot = frame_positions(robot, "camera", q[[0, -1]])
    rel = rot[1] @ rot[0].T
    assert rel[0, 0] == pytest.approx(1.0, abs=1e-6)
    assert np.trace(rel) == pytest.approx(-1.0, abs=1e-5)  # a half turn
    # wrist deflection is reported in mm and matches the record
    pos, _ = frame_positions(robot, problems["inspection"].params.wrist_frame, q)
    defl = 1e3 * np.linalg.norm(pos - pos[0], axis=1).max()
    assert m_rns["wrist_deflection_max_mm"] == pytest.approx(defl, rel=0.02)


def test_inspection_gradient_term_reduces_wrist_deflection(run, problems):
    prob = problems["inspection"]
    free = dataclasses.replace(prob, params=dataclasses.replace(prob.params, k_g=0.0))
    no_grad = solve(free, "rns-inspection")["metrics"]["wrist_deflection_max_mm"]
    with_grad = run("inspection", "rns-inspection")["metrics"]["wrist_deflection_max_mm"]
    assert with_grad < 0.5 * no_grad


# ------------------------------------------------------------------------- PTP


def test_rns_3phase_reaches_qf_with_reactionless_phases(run, robot, problems):
    rec = run("ptp-3phase", "rns-3phase")
    params = problems["ptp-3phase"].params
    _, q, _ = _arrays(rec)
    assert np.abs(q[-1] - np.asarray(params.q_f)).max() < 1e-3
    assert np.abs(q[0] - np.asarray(params.q_i)).max() < 1e-12
    assert rec["metrics"]["max_reactionless_residual"] < 1e-6
    resid, mask = _residual_in_reactionless_phases(robot, rec)
    assert mask.sum() > 0.3 * len(mask) and resid.max() < 1e-6
    # phase II is not reactionless: the coupling momentum is there
    t, q, qd = _arrays(rec)
    mid = (t > 10) & (t < 20)
    _, mwm = robot.momentum_batch(q[mid])
    assert relative_residual(mwm, qd[mid]).max() > 1e-3
    # FA-1 is folded at theta4 = -pi; the wrist joints never move
    fa1 = np.asarray(rec["metrics"]["fa1_rad"])
    assert fa1[3] == pytest.approx(-math.pi, abs=1e-4)
    assert np.abs(qd[:, robot.wrist_index]).max() == 0.0


def test_rns_3phase_fold_path_stops_before_singularity(run, robot, problems):
    """FA-2: the path from q_f is cut before sigma_min(M~_wm,P) falls below the configured bound."""
    m = run("ptp-3phase", "rns-3phase")["metrics"]
    bound = problems["ptp-3phase"].params.rns.min_singular_value
    fa2 = np.asarray(m["fa2_rad"])
    _, mwm = robot.momentum_matrices(fa2)
    assert np.linalg.svd(mwm[:, robot.positioning_index], compute_uv=False)[-1] >= bound * 0.99
    assert m["phase3_min_singular_value"] >= bound
    assert fa2[3] == pytest.approx(m["phase3_fold_reached_rad"], abs=1e-4)


def test_fold_path_refuses_a_singular_start(robot):
    # arm straight up (q = 0) is singular: M~_wm,P loses rank
    with pytest.raises(PlannerError, match="cannot start"):
        fold_path(robot, np.zeros(robot.n), -math.pi, 5.0, RNSPathSettings(trace_step=1e-3), 1e-3)


def _roll(rec):
    return rec["metrics"]["max_dev_deg"][0]


def test_rns_3phase_halves_roll_of_joint_interpolation(run):
    assert _roll(run("ptp-3phase", "rns-3phase")) <= 0.5 * _roll(run("ptp-3phase", "joint-interp"))


@pytest.mark.parametrize("baseline", ["inverse-jacobian", "transpose-jacobian"])
def test_rns_3phase_halves_roll_of_task_space_controllers(run, baseline):
    assert _roll(run("ptp-3phase", "rns-3phase")) <= 0.5 * _roll(run("ptp-3phase", baseline))


@pytest.mark.parametrize("planner", ["inverse-jacobian", "transpose-jacobian"])
def test_task_space_controllers_reach_target(run, planner):
    assert run("ptp-3phase", planner)["metrics"]["final_task_error_m"] < 1e-3


# ------------------------------------------------------------------- deployment


def test_full_deployment_is_reactionless(run, robot, problems):
    rec = run("deploy-full", "rns-deploy")
    m = rec["metrics"]
    assert max(m["max_dev_deg"]) < 0.01
    assert m["max_reactionless_residual"] < 1e-6
    t, q, _ = _arrays(rec)
    params = problems["deploy-full"].params
    k = int(np.argmin(np.abs(t - params.report_time)))
    assert m["report_time_s"] == pytest.approx(params.report_time)
    assert np.allclose(m["q_at_report_rad"], q[k])
    # it does deploy: the elbow unfolds
    assert abs(q[-1, 3] - q[0, 3]) > math.radians(10)


def test_partial_deployment_less_pitch_than_joint_interpolation(run, robot, problems):
    rns = run("deploy-partial", "rns-deploy-partial")
    js = run("deploy-partial", "joint-interp")
    params = problems["deploy-partial"].params
    p_rns, p_js = rns["metrics"]["max_pitch_dev_deg"], js["metrics"]["max_pitch_dev_deg"]
    assert p_rns < p_js
    assert p_rns == pytest.approx(rns["metrics"]["max_dev_deg"][1])
    for rec in (rns, js):
        _, q, _ = _arrays(rec)
        assert np.abs(q[-1] - np.asarray(params.q_f)).max() < 1e-3
    resid, mask = _residual_in_reactionless_phases(robot, rns)
    assert mask.any() and resid.max() < 1e-6
    q_sw = np.asarray(rns["metrics"]["switch_configuration_rad"])
    t, q, _ = _arrays(rns)
    assert np.allclose(q[np.argmin(np.abs(t - params.durations[0]))], q_sw, atol=1e-6)


# -------------------------------------------------------------------- RW mode


@pytest.mark.parametrize(
    "problem, planner",
    [
        ("inspection", "wrist-inverse-jacobian"),
        ("ptp-3phase", "joint-interp"),
        ("ptp-3phase", "inverse-jacobian"),
        ("ptp-3phase", "transpose-jacobian"),
        ("deploy-partial", "joint-interp"),
    ],
)
def test_rw_mode_holds_the_base(run, problems, problem, planner):
    free = run(problem, planner)["metrics"]
    rw = run(problem, planner, wheels=True)
    assert rw["mode"] == "rw"
    assert rw["metrics"]["max_rw_torque"] > 0
    # the wheels spin up to take the coupling momentum; the locked-wheel run keeps them still
    assert np.abs(np.asarray(rw["wheel_rate"])).max() > 0
    assert np.abs(np.asarray(run(problem, planner)["wheel_rate"])).max() == 0
    # ideal wheels (eq. 26 without limits) hold the base
    prob = problems[problem]
    robot = prob.load_robot()
    plan = make_plan(prob, robot, Options(), planner)
    ideal = simulate(robot, plan.traj, dt=1e-3, wheels=True, wheel_limits=(np.inf, np.inf))
    assert np.abs(deviation_deg(ideal.quat)).max() < 0.01 * max(free["max_dev_deg"])
    # the URDF's wheels hold it where their torque suffices, else saturate at the limit
    limit = robot.wheel_effort_limit.max()
    if np.abs(ideal.wheel_torque).max() <= limit:
        assert rw["metrics"]["rw_saturated_s"] == 0.0
        assert max(rw["metrics"]["max_dev_deg"]) < 0.01 * max(free["max_dev_deg"])
    else:
        assert rw["metrics"]["rw_saturated_s"] > 0.0
        assert rw["metrics"]["max_rw_torque"] == pytest.approx(limit, rel=1e-12)


@pytest.mark.parametrize("planner", ["rns-inspection", "wrist-inverse-jacobian"])
def test_inspection_survives_a_wrist_singularity(problems, planner):
    """Start with joints 5 and 7 aligned (theta6 = 0): the rates stay finite and bounded."""
    prob = problems["inspection"]
    q0 = list(prob.params.q0)
    q0[5] = 0.0
    singular = dataclasses.replace(prob, params=dataclasses.replace(prob.params, q0=tuple(q0)))
    rec = solve(singular, planner)
    qd = np.asarray(rec["qdot"])
    assert np.all(np.isfinite(qd))
    assert np.abs(qd).max() < 5.0  # rad/s
    assert rec["metrics"]["camera_orientation_error_rad"] < 1e-3


def test_wrist_singularity_needs_the_damping(problems):
    """Without DLS damping the wrist-only inverse Jacobian diverges at theta6 = 0 (the test above is not vacuous)."""
    prob = problems["inspection"]
    q0 = list(prob.params.q0)
    q0[5] = 0.0
    dls = dataclasses.replace(prob.params.dls, damping=0.0)
    undamped = dataclasses.replace(prob, params=dataclasses.replace(prob.params, q0=tuple(q0), dls=dls))
    with pytest.raises(PlannerError, match="non-finite"):
        solve(undamped, "wrist-inverse-jacobian")
