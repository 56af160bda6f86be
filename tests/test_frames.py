"""Frames (issue 13, item 1): link names as frames, the [frames] mapping, planner info's default configuration."""

import numpy as np
import pytest

from planner import cli, solving
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR
from planner.problems import load_problem


@pytest.fixture(scope="module")
def renamed(tmp_path_factory):
    """ets7-7dof with its frame links renamed: no ``camera`` or ``wrist`` frame (like a third-party URDF)."""
    d = tmp_path_factory.mktemp("renamed")
    text = (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    text = text.replace('"camera"', '"Link_EE"').replace('"wrist"', '"wrist_centre"')
    (d / "renamed.urdf").write_text(text)
    return d


def _ptp(directory, frames=""):
    src = load_problem("ptp-3phase").path.read_text()
    src = src.replace('robot = "ets7-7dof"', 'robot = "renamed.urdf"')
    src = src.replace('task_frame = "camera"\n', "") + frames
    path = directory / "ptp-renamed.toml"
    path.write_text(src)
    return path


def test_default_task_frame_is_the_end_effector(renamed):
    """Without a camera frame, rns-3phase (which never uses the task frame) and IJ-C run: the task is the last link."""
    path = _ptp(renamed)
    problem = load_problem(path)
    robot = problem.load_robot()
    assert robot.end_effector == "Link_EE" and "camera" not in robot.frames
    rns = solving.solve(problem, "rns-3phase")
    ij = solving.solve(problem, "inverse-jacobian")
    ref = solving.solve("ptp-3phase", "inverse-jacobian")
    # the renamed end effector is the same link: the same plan, to round-off
    assert np.allclose(ij["q"], ref["q"], atol=1e-9)
    assert rns["metrics"]["final_task_error_m"] == pytest.approx(
        solving.solve("ptp-3phase", "rns-3phase")["metrics"]["final_task_error_m"], rel=1e-9
    )


def test_frames_table_maps_a_link(renamed):
    """[frames] task = a link name: IJ-C then steers that link (another plan than the end effector's)."""
    path = _ptp(renamed, '\n[frames]\ntask = "link7"\n')
    problem = load_problem(path)
    assert problem.params.task_frame == "link7"
    rec = solving.solve(problem, "inverse-jacobian")
    ref = solving.solve("ptp-3phase", "inverse-jacobian")
    assert not np.allclose(rec["q"], ref["q"], atol=1e-6)


def test_unknown_frame_is_one_line_listing_links(renamed, capsys):
    path = _ptp(renamed, '\n[frames]\ntask = "camera"\n')
    code = cli.main(["solve", str(path), "--planner", "inverse-jacobian", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"{path}.frames.task: no frame 'camera' in the robot" in err[0] and "Link_EE" in err[0]


def test_frames_table_on_a_kind_without_frames(tmp_path):
    src = load_problem("deploy-partial").path.read_text()
    path = tmp_path / "dp.toml"
    path.write_text(src + '\n[frames]\ntask = "link7"\n')
    with pytest.raises(PlannerError, match=r"frames\.task: this problem's kind has no task frame"):
        load_problem(path)


def test_info_defaults_to_a_regular_configuration_and_warns_when_singular(capsys):
    assert cli.main(["info"]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.err
    assert "RNS dim      4 (arm)" in out.out and "links" not in out.err
    assert "end effector camera" in out.out
    assert cli.main(["info", "--q-deg", *["0"] * 7]) == 0
    out = capsys.readouterr()
    assert "M~_wm is singular" in out.err and len(out.err.strip().splitlines()) == 1
