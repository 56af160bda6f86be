"""A fold angle and phase durations a problem leaves out, picked by a scan: the picked plans
are valid where the old fixed defaults (fold -180 deg, 5/20/5 s and 20/10 s) were not, the
picked durations meet the rate and acceleration limits on the executed samples, and what was
picked is said on stderr and in the record."""

import math
import subprocess
import sys

import numpy as np
import pytest

from planner import solving
from planner.errors import PlannerError
from planner.model.attitude import rotation_angle_deg
from planner.planners import fold_scan
from planner.planners.kinds import DeployPartialParams, PTPParams

SPART_PTP = """name = "spart-ptp"
kind = "ptp"
robot = "spart-7dof"
default_planner = "rns-3phase"
planners = ["rns-3phase", "joint-interp"]

[params]
q_i_deg = [15, -80, -122, -91, 6, -138, 44]
q_f_deg = [100, 41, 150, -100, 6, -138, 44]
target = [2.3, 0.2, 1.4]
rns = { fold_joint = "Joint_4" }
"""
ETS7_DEPLOY = """name = "my-deploy"
kind = "deploy-partial"
robot = "ets7-7dof"
default_planner = "rns-deploy-partial"
planners = ["rns-deploy-partial", "joint-interp"]

[params]
q_i_deg = [90, -90, 0, -180, 180, 180, 0]
q_f_deg = [90, 50, 0, -300, 0, 20, 0]
rns = { fold_joint = "joint4" }
"""
ETS7_PTP = """name = "my-ptp"
kind = "ptp"
robot = "ets7-7dof"
default_planner = "rns-3phase"
planners = ["rns-3phase", "joint-interp"]

[params]
q_i_deg = [-20, -40, 0, -60, 180, 180, 0]
q_f_deg = [-120, 50, 0, -60, 180, 180, 0]
target = [-1.7, 0.45, 1.7]
rns = { fold_joint = "joint4" }
"""
ETS7_DEPLOY_FULL = """name = "my-unfold"
kind = "deploy-full"
robot = "ets7-7dof"
default_planner = "rns-deploy"
planners = ["rns-deploy"]

[params]
q0_deg = [90, -90, 0, -180, 180, 180, 0]
fold_target_deg = -60.0
rns = { fold_joint = "joint4" }
"""
OLD_FOLD = "fold_angle_deg = -180.0\n"  # the fold angle every problem got before the scan


def _problem(tmp_path, text: str, extra: str = "", name: str = "p.toml") -> str:
    path = tmp_path / name
    path.write_text(text.replace("[params]\n", f"[params]\n{extra}"))
    return str(path)


def test_phase_duration_is_the_quintic_bound_of_a_straight_line():
    """A straight line of travel d under the quintic law peaks at 15/8 d / T in rate and
    10 / sqrt(3) d / T^2 in acceleration: the shortest T is the closed form of whichever binds."""
    d = np.array([1.2, -0.4, 0.0])
    q = fold_scan.interp_path(np.zeros(3), d, 50)
    v, a = np.array([1.0, 1.0, np.inf]), np.array([np.inf, 0.5, np.inf])
    t = fold_scan.phase_duration(q, v, a, fraction=0.8)
    t_rate = 15 / 8 * 1.2 / 0.8
    t_acc = math.sqrt(10 / math.sqrt(3) * 0.4 / (0.8 * 0.5))
    assert t == pytest.approx(max(t_rate, t_acc), rel=1e-4)
    assert fold_scan.phase_duration(q, np.full(3, np.inf), np.full(3, np.inf)) == 0.0


def test_base_rotation_estimate_matches_the_simulated_record(tmp_path):
    """The scan's timing-free base rotation of the joint interpolation equals the base
    rotation the simulator (RKMK4 on SO(3), 1 kHz) gives for joint-interp's plan."""
    path = _problem(tmp_path, ETS7_PTP, "durations = [5.0, 20.0, 5.0]\nfold_angle_deg = -180.0\n")
    rec = solving.solve(path, "joint-interp")
    prob = solving.load_problem(path)
    robot = prob.load_robot()
    q = fold_scan.interp_path(np.asarray(prob.params.q_i), np.asarray(prob.params.q_f), 400)
    estimate = fold_scan.base_rotation_deg(robot, q)
    flown = rotation_angle_deg(np.asarray(rec["base_quat"]))
    assert estimate.max() == pytest.approx(flown.max(), rel=2e-3)
    assert estimate[-1] == pytest.approx(flown[-1], rel=2e-3)


def test_spart_ptp_fold_picked_clear_where_the_old_default_hits_the_base(tmp_path):
    """SPART's public URDF: at the old fold angle -180 deg the 3-phase plan drives Link_6
    into the base (0.48 m deep); the scan's pick is clear."""
    old = solving.solve(_problem(tmp_path, SPART_PTP, OLD_FOLD, "old.toml"), "rns-3phase")
    assert old["validity"]["valid"] is False
    assert any("Chaser_Base" in v for v in old["validity"]["violations"]), old["validity"]["violations"]
    rec = solving.solve(_problem(tmp_path, SPART_PTP), "rns-3phase")
    assert rec["validity"]["valid"] is True, rec["validity"]["violations"]
    m = rec["metrics"]
    assert m["phase1_fold_target_rad"] == m["picked_fold_angle_rad"] == m["phase3_fold_target_rad"]
    assert not m["phase1_fold_limited"] and not m["phase3_fold_limited"]
    assert 0 < m["fold_scan_feasible"] < m["fold_scan_candidates"]
    # no rate or acceleration limit in this URDF: the nominal durations, said as such
    assert m["picked_durations_s"] == [5.0, 20.0, 5.0] and m["picked_durations_limit_fraction"] is None
    flown = rotation_angle_deg(np.asarray(rec["base_quat"])).max()
    assert flown == pytest.approx(m["picked_peak_estimate_deg"], rel=0.02)


def _phase_ratios(rec, velocity: float, acceleration: float) -> list[float]:
    """Per phase, the larger of peak |qdot| / velocity and peak |qddot| / acceleration,
    by finite differences of the record's samples (not the planner's code)."""
    t = np.asarray(rec["t"])
    q = np.asarray(rec["q"])
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    out = []
    for ph in rec["phases"]:
        inside = (t > ph["t0"] + 0.05) & (t < ph["t1"] - 0.05)  # the kinks at the switches left out
        out.append(max(np.abs(qd[inside]).max() / velocity, np.abs(qdd[inside]).max() / acceleration))
    return out


@pytest.mark.parametrize(
    ("text", "planner", "phases"),
    [(ETS7_PTP, "rns-3phase", 3), (ETS7_DEPLOY, "rns-deploy-partial", 2), (ETS7_DEPLOY_FULL, "rns-deploy", 1)],
)
def test_picked_durations_are_the_shortest_within_the_limits(tmp_path, text, planner, phases):
    """ets7-7dof's 1 rad/s and 1.5 rad/s^2: every phase of the picked timing reaches
    RETIME_FRACTION of one of them on the executed samples and exceeds neither."""
    rec = solving.solve(_problem(tmp_path, text), planner)
    m = rec["metrics"]
    assert len(m["picked_durations_s"]) == phases and m["picked_durations_limit_fraction"] == 0.8
    assert rec["phases"][-1]["t1"] == pytest.approx(sum(m["picked_durations_s"]))
    assert rec["validity"]["valid"] is True, rec["validity"]["violations"]
    ratios = _phase_ratios(rec, 1.0, 1.5)
    assert ratios == pytest.approx([fold_scan.RETIME_FRACTION] * phases, abs=0.02)
    v = rec["validity"]
    assert max(v["max_rate_ratio"], v["max_accel_ratio"]) == pytest.approx(fold_scan.RETIME_FRACTION, abs=0.02)


def test_deploy_partial_fold_picked_clear_where_the_old_default_collides(tmp_path):
    """deploy-partial's endpoints: at the old fold angle -180 deg the reactionless path
    drives link7 into link2; the scan's pick is valid and turns the base less than
    joint interpolation."""
    given = "durations = [20.0, 10.0]\n"
    old = solving.solve(_problem(tmp_path, ETS7_DEPLOY, given + OLD_FOLD, "old.toml"), "rns-deploy-partial")
    assert old["validity"]["valid"] is False
    assert any(v.startswith("clearance") for v in old["validity"]["violations"])
    path = _problem(tmp_path, ETS7_DEPLOY, given)
    rec = solving.solve(path, "rns-deploy-partial")
    assert rec["validity"]["valid"] is True, rec["validity"]["violations"]
    assert "picked_durations_s" not in rec["metrics"]  # given: kept
    js = solving.solve(path, "joint-interp")
    assert rec["metrics"]["max_rotation_deg"] < js["metrics"]["max_rotation_deg"]


def test_what_was_picked_is_one_stderr_line_and_a_scan_without_candidates_names_the_key(tmp_path):
    path = _problem(tmp_path, ETS7_PTP)
    out = subprocess.run(
        [sys.executable, "-m", "planner", "solve", path, "--planner", "rns-3phase"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if "picked" in ln]
    assert len(lines) == 1 and "p.toml: picked fold angle -180.0 deg" in lines[0], out.stderr
    assert "within 80% of their limits" in lines[0]
    # joint4 held within 2 deg of q_i's and q_f's -60 deg: no candidate fold angle
    narrow = _problem(
        tmp_path,
        ETS7_PTP.replace(
            "[params]",
            "[limits]\nlower_deg = [-360, -90, -360, -62, -360, -360, -360]\nupper_deg = [360, 90, 360, -58, 360, 360, 360]\n\n[params]",
        ),
        name="n.toml",
    )
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "planner",
            "solve",
            narrow,
            "--planner",
            "rns-3phase",
            "--out",
            str(tmp_path / "r.json"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("planner: error: ")
    assert "n.toml.params.fold_angle_deg: not given, and no fold angle in [-62, -58] deg" in out.stderr
    assert not (tmp_path / "r.json").exists()


def test_params_without_fold_or_durations_have_no_total_time_until_picked():
    p = PTPParams(q_i=(0.0,) * 7, q_f=(0.1,) * 7, target=(0.0, 0.0, 0.0))
    assert p.fold_angle is None and p.durations is None and p.total_time is None
    d = DeployPartialParams(q_i=(0.0,) * 7, q_f=(0.1,) * 7, durations=(1.0, 2.0))
    assert d.total_time == 3.0


def test_a_scan_that_cannot_trace_names_the_key_from_the_files_top(tmp_path):
    singular = _problem(
        tmp_path, ETS7_PTP.replace('"joint4" }', '"joint4", min_singular_value = 100.0 }'), name="s.toml"
    )
    with pytest.raises(PlannerError, match=r"s\.toml\.params\.q_i_deg: the reactionless path cannot start"):
        solving.solve(singular, "rns-3phase")
    three = ETS7_PTP.replace('"joint4" }', '"joint3" }') + '\n[joints]\npositioning = ["joint1", "joint2", "joint3"]\n'
    with pytest.raises(PlannerError, match=r"t\.toml\.joints\.positioning: the fold path needs 4 positioning joints"):
        solving.solve(_problem(tmp_path, three, name="t.toml"), "rns-3phase")
