"""``--warm-start RECORD`` of nlp-reactionless (planner.planners.nlp.retime): a record's plan re-timed
to another duration, and the one-line refusals of records it cannot use."""

import json

import numpy as np
import pytest

from planner.cli import main
from planner.errors import PlannerError
from planner.options import Options
from planner.planners.nlp.retime import START_TOL_RAD, retimed_plan
from planner.problems import load_problem
from planner.record import write_record
from planner.record_file import load_record
from planner.solving import solve

NAME = "ptp-reactionless"


@pytest.fixture(scope="module")
def line_record(tmp_path_factory):
    """joint-interp's 120 s record of the motion (10 ms samples), written as `solve --out` does."""
    rec = solve(NAME, "joint-interp", Options(dt=0.01))
    path = tmp_path_factory.mktemp("warm") / "line.json"
    write_record(rec, path)
    return path, rec


def test_retimed_path_is_the_records_path_at_the_new_speed(line_record):
    path, rec = line_record
    problem = load_problem(NAME)
    robot = problem.load_robot()
    traj, label = retimed_plan(
        load_record(path), str(path), robot.arm_joints, problem.params.q_i, problem.params.q_f, 60.0
    )
    assert (traj.t0, traj.t1) == pytest.approx((0.0, 60.0))
    assert label.endswith("120 s -> 60 s")  # it ends on q_f
    t, q, qdot = (np.asarray(rec[k]) for k in ("t", "q", "qdot"))
    k = np.array([0, 1234, 6000, 9999, len(t) - 1])
    q_new, v_new = traj.sample(t[k] / 2.0)
    np.testing.assert_allclose(q_new, q[k], atol=1e-12)
    np.testing.assert_allclose(v_new, 2.0 * qdot[k], atol=1e-12)


def test_a_record_that_ends_away_from_q_f_says_how_far(tmp_path, line_record):
    """A solve that did not land may be restarted from its record: it is taken, and the
    warm start's name (the result record's ``warm_start``) says where it ends."""
    problem = load_problem(NAME)
    edited = _edited(tmp_path, line_record, lambda rec: rec["q"][-1].__setitem__(3, rec["q"][-1][3] + 0.25))
    joints = problem.load_robot().arm_joints
    _, label = retimed_plan(load_record(edited), edited, joints, problem.params.q_i, problem.params.q_f, 60.0)
    assert label.endswith("120 s -> 60 s, ending 0.25 rad from q_f"), label


def _cli_error(capsys, *argv) -> str:
    code = main(["solve", NAME, "--planner", "nlp-reactionless", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    return err[0]


def _edited(tmp_path, line_record, edit) -> str:
    rec = json.loads(line_record[0].read_text())
    edit(rec)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(rec))
    return str(path)


def _shift_start(rec):
    rec["q"][0][2] += 10 * START_TOL_RAD


@pytest.mark.parametrize(
    "edit, needle",
    [
        (
            lambda rec: rec.update(joint_names=rec["joint_names"][::-1]),
            "edited.json.joint_names: expected the robot's arm joints",
        ),
        (lambda rec: rec.pop("qdot"), "edited.json: missing key 'qdot'"),
        (lambda rec: rec["q"][5].__setitem__(1, None), "edited.json.q: expected numbers, with no null"),
        (lambda rec: rec.update(t=rec["t"][::-1]), "edited.json.t: expected at least two non-decreasing times"),
        (lambda rec: rec["t"].__setitem__(7, rec["t"][6]), "edited.json.t[7]: "),
        (_shift_start, "edited.json.q: starts 1e-05 rad from the problem's q_i"),
    ],
)
def test_records_it_cannot_use_are_refused(tmp_path, capsys, line_record, edit, needle):
    line = _cli_error(capsys, "--warm-start", _edited(tmp_path, line_record, edit))
    assert needle in line, line


def test_unreadable_records_are_refused(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert "bad.json: not a JSON record" in _cli_error(capsys, "--warm-start", str(bad))
    bad.write_text("[1, 2]")
    assert "expected a JSON object (a record of planner solve --out), got list" in _cli_error(
        capsys, "--warm-start", str(bad)
    )
    assert "missing.json: record file not found" in _cli_error(capsys, "--warm-start", str(tmp_path / "missing.json"))


def test_other_planners_refuse_it(line_record):
    with pytest.raises(
        PlannerError,
        match=r"planner 'joint-interp' does not take --warm-start \(it applies to: nlp-3phase, nlp-deploy, nlp-reactionless\)",
    ):
        solve(NAME, "joint-interp", Options(warm_start=str(line_record[0])))
