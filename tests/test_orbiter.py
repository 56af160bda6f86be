"""orbiter-7dof, the third-party-style robot, end to end (issue 13, item 2).

Nothing of ets7-7dof carries over: joint names Actuator1..7, continuous joints (cos/sin in
Pinocchio), no wheels, a cylindrical bus with the arm on its curved side, no acceleration
attribute in the URDF. Its two problems (``ptp-orbiter``, ``deploy-orbiter``) run through
the registry like the paper's; each plan is checked by the validity block (coal, the limits,
inverse dynamics on the executed samples) and by a residual recomputed with Pinocchio's CRBA.
"""

import coal
import numpy as np
import pytest
from conftest import crba_reduced

from planner import cli
from planner.model.collision import ROOT_JOINT, CollisionModel
from planner.model.rns import relative_residual
from planner.problems import load_problem
from planner.solving import solve

PLANS = [
    ("ptp-orbiter", "rns-3phase"),
    ("ptp-orbiter", "joint-interp"),
    ("ptp-orbiter", "inverse-jacobian"),
    ("ptp-orbiter", "transpose-jacobian"),
    ("deploy-orbiter", "rns-deploy-partial"),
    ("deploy-orbiter", "joint-interp"),
]
TASK_SPACE = ("inverse-jacobian", "transpose-jacobian")


@pytest.fixture(scope="module")
def run():
    """Solve (problem, planner) once per module."""
    cache = {}

    def get(problem, planner):
        if (problem, planner) not in cache:
            cache[problem, planner] = solve(problem, planner)
        return cache[problem, planner]

    return get


def peak(rec) -> float:
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


def test_robot_is_unlike_ets7(orbiter):
    continuous = [j for j, jid in zip(orbiter.arm_joints, orbiter.arm_ids) if orbiter.model.joints[jid].nq == 2]
    assert continuous == ["Actuator1", "Actuator3", "Actuator5", "Actuator7"]
    assert np.isinf(orbiter.lower[[0, 2, 4, 6]]).all() and np.isfinite(orbiter.lower[[1, 3, 5]]).all()
    assert orbiter.nr == 0 and orbiter.end_effector == "EndEffector_Link"
    base = [go for go in CollisionModel(orbiter).geom.geometryObjects if go.parentJoint == ROOT_JOINT]
    assert len(base) == 1 and isinstance(base[0].geometry, coal.Cylinder)
    limits = load_problem("ptp-orbiter").resolved_limits(orbiter)
    assert np.all(limits.acceleration == 1.5), "the acceleration limit comes from the problem's [limits]"


@pytest.mark.parametrize("problem, planner", PLANS)
def test_plan_is_valid_and_reaches_its_goal(run, problem, planner):
    rec = run(problem, planner)
    block = rec["validity"]
    assert block["valid"], block["violations"][:3]
    assert block["min_clearance_m"] >= block["clearance_margin_m"]
    params = load_problem(problem).params
    q = np.asarray(rec["q"])
    assert np.allclose(q[0], params.q_i, atol=1e-9)
    if planner in TASK_SPACE:  # the end effector reaches the target within its 0.07 m offset
        assert rec["metrics"]["final_task_error_m"] < 0.1
    else:
        assert np.abs(q[-1] - np.asarray(params.q_f)).max() < 1e-3


@pytest.mark.parametrize("problem, planner", [("ptp-orbiter", "rns-3phase"), ("deploy-orbiter", "rns-deploy-partial")])
def test_reactionless_phases_by_crba(run, orbiter, problem, planner):
    """|M~_wm qdot| / (|M~_wm| |qdot|) at round-off on the reactionless samples, M~_wm by Pinocchio's CRBA."""
    rec = run(problem, planner)
    t, q, qd = (np.asarray(rec[k]) for k in ("t", "q", "qdot"))
    checked = 0
    for p in (p for p in rec["phases"] if p["reactionless"]):
        idx = np.flatnonzero((t > p["t0"]) & (t < p["t1"]))[::10]
        mwm = np.stack([crba_reduced(orbiter, q[k])[1][:3, 3 : 3 + orbiter.n] for k in idx])
        moving = np.linalg.norm(qd[idx], axis=1) > 1e-6
        assert moving.mean() > 0.9
        assert relative_residual(mwm[moving], qd[idx][moving]).max() < 1e-9
        checked += moving.sum()
    assert checked > 50


def test_reactionless_phases_lower_the_deviation(run):
    """Measured 2026-12-17: ptp 3.39 vs 7.41 deg, deploy 2.93 vs 4.94 deg."""
    assert peak(run("ptp-orbiter", "rns-3phase")) < 0.6 * peak(run("ptp-orbiter", "joint-interp"))
    assert peak(run("deploy-orbiter", "rns-deploy-partial")) < 0.7 * peak(run("deploy-orbiter", "joint-interp"))


def test_rw_mode_is_refused_without_wheels(tmp_path, capsys):
    out = tmp_path / "rec.json"
    code = cli.main(["solve", "ptp-orbiter", "--planner", "joint-interp", "--wheels", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "RW mode needs reaction wheels" in err[0]
    assert not out.exists()


def test_guard_above_the_start_is_one_line(tmp_path, capsys):
    """An [nlp] singularity guard the start configuration already fails is refused before IPOPT."""
    src = load_problem("ptp-orbiter").path.read_text().replace("min_singular_value = 0.3", "min_singular_value = 1.0")
    path = tmp_path / "ptp-orbiter-guard.toml"
    path.write_text(src)
    code = cli.main(["solve", str(path), "--planner", "nlp-3phase", "--out", str(tmp_path / "r.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "nlp.min_singular_value" in err[0] and "start configuration (0.89 kg m^2" in err[0]
    assert not (tmp_path / "r.json").exists()


NLP_CASES = {"ptp-orbiter": ("nlp-3phase", "rns-3phase"), "deploy-orbiter": ("nlp-deploy", "rns-deploy-partial")}


@pytest.mark.slow  # about 2 min each on 2 cores (IPOPT, 300 iterations), compile included
@pytest.mark.parametrize("problem", NLP_CASES)
def test_nlp_plan_is_valid_reactionless_and_far_below_rns(run, orbiter, problem):
    """Solve_Succeeded and valid; exact ends at rest; residual <= 1e-9 by CRBA on the
    reactionless samples; below 0.3 x the RNS plan's peak deviation (measured 2026-12-17:
    ptp 0.298 vs 3.39 deg, deploy 0.456 vs 2.93 deg)."""
    nlp, rns = NLP_CASES[problem]
    rec = run(problem, nlp)
    assert rec["solver"]["return_status"] == "Solve_Succeeded"
    assert rec["validity"]["valid"], rec["validity"]["violations"][:3]
    params = load_problem(problem).params
    q, qd, t = (np.asarray(rec[k]) for k in ("q", "qdot", "t"))
    assert np.allclose(q[0], params.q_i, atol=1e-9) and np.allclose(q[-1], params.q_f, atol=1e-9)
    assert np.allclose(qd[[0, -1]], 0.0, atol=1e-9)
    for p in (p for p in rec["phases"] if p["reactionless"]):
        idx = np.flatnonzero((t >= p["t0"]) & (t <= p["t1"]))[::5]
        mwm = np.stack([crba_reduced(orbiter, q[k])[1][:3, 3 : 3 + orbiter.n] for k in idx])
        assert relative_residual(mwm, qd[idx]).max() <= 1e-9
    assert peak(rec) < 0.3 * peak(run(problem, rns))


def test_a_start_where_the_rns_path_cannot_begin_names_the_file_and_key(tmp_path, capsys):
    """Elbow at -5 deg: sigma_min(M~_wm,P) 0.235 kg m^2 < the problem's 0.5 at q_i; one line naming
    FILE.params.q_i_deg (the key as the file writes it) and the guard."""
    src = load_problem("ptp-orbiter").path.read_text()
    path = tmp_path / "ptp-orbiter-bad.toml"
    path.write_text(src.replace("q_i_deg = [-171, 35, 151, -56,", "q_i_deg = [-171, 35, 151, -5,", 1))
    code = cli.main(["solve", str(path), "--planner", "rns-3phase", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"planner: error: {path}.params.q_i_deg: the reactionless path cannot start")
    assert "min_singular_value 0.5 kg m^2" in err[0]
