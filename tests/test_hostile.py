"""Hostile input (issue 13): every case is one stderr line and exit status 2, or works correctly.

The CLI runs in-process (``planner.cli.main``): a PlannerError becomes the one-line
message and status 2; any other exception would escape and fail the test. Every case is
refused before the expensive part of a run (solve, sweep, simulation).
"""

import dataclasses
import json
import os
import re
import stat
import time
import warnings

import numpy as np
import pytest
from conftest import no_solve, one_line

from planner import ipopt_options, registry, solving
from planner.analysis import energy_compare
from planner.cli import main
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR
from planner.options import Options
from planner.problems import PROBLEMS_DIR, load_problem
from planner.record import write_record
from planner.report import build as report
from planner.report import figures as report_figures
from planner.report import grid
from planner.report.cache import cached_record
from planner.report.files import RECORDS_MANIFEST, STALE_TMP_S, remove_stale_tmp


def _cli(capsys, *argv):
    code = main([*argv])
    out, err = capsys.readouterr()
    return code, out, err


def _without_rw(text: str) -> str:
    """A problem file's text without its ``rw_planners`` line (for copies with fewer planners)."""
    return re.sub(r"^rw_planners = .*\n", "", text, flags=re.M)


def _copy(tmp_path, name, old, new, dst=None):
    src = (PROBLEMS_DIR / f"{name}.toml").read_text()
    assert old in src
    path = tmp_path / (dst or f"{name}.toml")
    path.write_text(src.replace(old, new, 1))
    return path


# ------------------------------------------------------------------ 1. IPOPT options


@pytest.mark.parametrize(
    "pair, needles",
    [
        ("bogus_option=3", ("bogus_option", "unknown")),
        ("tol=abc", ("tol", "number")),
        ("tol=-1", ("tol", "> 0")),
        ("mu_init=0", ("mu_init", "> 0")),
        ("max_iter=1.5", ("max_iter", "integer")),
        ("max_iter=-1", ("max_iter", ">= 0")),
        ("print_level=13", ("print_level", "[0, 12]")),
        ("mumps_mem_percent=-5", ("mumps_mem_percent", ">= 0")),
        ("mumps_mem_percent=1.5", ("mumps_mem_percent", "integer")),
        ("linear_solver=nosuch", ("linear_solver", "mumps")),
        ("hessian_approximation=bfgs", ("hessian_approximation", "limited-memory")),
        ("tol", ("KEY=VALUE",)),
    ],
)
def test_bad_ipopt_flag(capsys, tmp_path, monkeypatch, pair, needles):
    no_solve(monkeypatch)
    out = tmp_path / "rec.json"
    code, _, err = _cli(capsys, "solve", "ptp-3phase", "--planner", "nlp-3phase", "--ipopt", pair, "--out", str(out))
    one_line(code, err, "--ipopt", *needles)
    assert not out.exists()


@pytest.mark.parametrize("line", ["tol = 0", "mu_init = 0", "print_level = 12\nlinear_solver = 'nosuch'"])
def test_bad_ipopt_table(tmp_path, line):
    path = _copy(tmp_path, "ptp-3phase", "[nlp.ipopt]\n", f"[nlp.ipopt]\n{line}\n")
    key = line.split("\n")[-1].split(" ")[0]
    with pytest.raises(PlannerError, match=rf"{tmp_path}.*\.nlp\.ipopt: {key} ") as info:
        load_problem(path)
    assert "\n" not in str(info.value)


def test_ipopt_values_are_converted_and_checked_through_the_api(monkeypatch):
    assert ipopt_options.parse_pair("max_iter=5") == ("max_iter", 5)
    assert ipopt_options.parse_pair("tol=1") == ("tol", 1.0)
    assert ipopt_options.parse_pair("hessian_approximation=limited-memory")[1] == "limited-memory"
    assert ipopt_options.check_pairs((("tol", 1),)) == (("tol", 1.0),)
    no_solve(monkeypatch)
    with pytest.raises(PlannerError, match="tol"):
        solving.solve("ptp-3phase", "nlp-3phase", Options(ipopt=(("tol", 0.0),)))


# ------------------------------------------------------------------ 2. sweep grids and sizes


@pytest.mark.parametrize("grid", ["0", "1", "100000"])
def test_grid_outside_the_schema(capsys, monkeypatch, grid):
    monkeypatch.setattr("planner.analysis.analyses.sweep_cerr", lambda *a, **k: pytest.fail("the sweep ran"))
    code, _, err = _cli(capsys, "solve", "energy-planar-2dof", "--grid", grid, "--quiet")
    one_line(code, err, "--grid", grid, "params.grid")


def test_grid_over_the_sweep_size_limit(capsys, monkeypatch):
    monkeypatch.setattr("planner.analysis.analyses.sweep_cerr", lambda *a, **k: pytest.fail("the sweep ran"))
    code, _, err = _cli(capsys, "solve", "energy-spatial-4dof", "--grid", "300", "--quiet")
    one_line(code, err, "--grid", "MAX_SWEEP_POINTS")


def test_problem_grid_over_the_sweep_size_limit(tmp_path, monkeypatch):
    monkeypatch.setattr("planner.analysis.analyses.sweep_cerr", lambda *a, **k: pytest.fail("the sweep ran"))
    path = _copy(tmp_path, "energy-spatial-4dof", "grid = 50 ", "grid = 400 ")
    with pytest.raises(PlannerError, match=rf"{path}\.params\.grid: .*MAX_SWEEP_POINTS"):
        solving.solve(load_problem(path))


def test_huge_duration_is_refused_before_simulating(tmp_path, monkeypatch):
    no_solve(monkeypatch)
    path = _copy(tmp_path, "ptp-3phase", "durations = [5.0, 20.0, 5.0]", "durations = [5.0, 1e9, 5.0]")
    with pytest.raises(PlannerError, match=rf"{path}\.params\.durations: .*MAX_SIM_STEPS"):
        solving.solve(load_problem(path), "joint-interp")


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_options_refuse_a_bad_step(dt):
    with pytest.raises(PlannerError, match="dt"):
        Options(dt=dt)


# ------------------------------------------------------------------ 3. problem names


@pytest.mark.parametrize("name", ["/tmp/x/data", "../x", ".hidden", "a b", ""])
def test_problem_name_must_be_one_path_component(tmp_path, name):
    path = _copy(tmp_path, "deploy-full", 'name = "deploy-full"', f"name = {json.dumps(name)}")
    with pytest.raises(PlannerError, match=rf"^{path}\.name: ") as info:
        load_problem(path)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------------ 4. and 8. report files


def _fake_figures(names):
    def plot(records, problem, outdir):
        outdir.mkdir(parents=True, exist_ok=True)
        paths = [outdir / n for n in names]
        for p in paths:
            p.write_bytes(b"\x89PNG\r\n\x1a\n")
        return paths

    return plot


def test_report_prunes_only_the_files_it_wrote(tmp_path, monkeypatch):
    src = tmp_path / "src"
    src.mkdir()
    planners = 'planners = ["rns-3phase", "joint-interp", "inverse-jacobian", "transpose-jacobian", "nlp-3phase"]'
    two = 'planners = ["joint-interp", "inverse-jacobian"]\ndefault_planner = "joint-interp"'
    path = _copy(src, "ptp-3phase", planners, two)
    path.write_text(_without_rw(path.read_text().replace('default_planner = "rns-3phase"\n', "", 1)))
    out = tmp_path / "out"
    monkeypatch.setattr(report_figures, "plot_section", _fake_figures(["a.png", "b.png"]))
    report.run_report(out, progress=False, problems=[path])
    records, figures = out / "records", out / "figures" / "ptp-3phase"
    assert (records / "ptp-3phase__inverse-jacobian.json").is_file() and (figures / "b.png").is_file()
    mine = [records / "mine.json", records / "ptp-3phase__old.json", figures / "mine.png", figures / "sub" / "x.png"]
    for p in mine:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("[]")

    path.write_text(
        path.read_text().replace('planners = ["joint-interp", "inverse-jacobian"]', 'planners = ["joint-interp"]')
    )
    monkeypatch.setattr(report_figures, "plot_section", _fake_figures(["a.png"]))
    report.run_report(out, progress=False, problems=[path])
    assert not (records / "ptp-3phase__inverse-jacobian.json").exists()  # its own record of a dropped run
    assert not (figures / "b.png").exists()  # its own figure no longer drawn
    assert (records / "ptp-3phase__joint-interp.json").is_file() and (figures / "a.png").is_file()
    for p in mine:
        assert p.is_file(), f"{p} was deleted"


def test_report_failure_is_not_fatal_to_files_it_did_not_write(tmp_path):
    out = tmp_path / "out"
    assert cached_record(out / "records" / "none.json", "k") is None
    for text in ("[]", "null", "3", '"x"', '{"report": []}', '{"report": null}'):
        path = tmp_path / "rec.json"
        path.write_text(text)
        assert cached_record(path, "k") is None, text


def test_report_removes_its_own_stale_temporary_files(tmp_path):
    records = tmp_path / "records"
    records.mkdir()
    old = time.time() - 2 * STALE_TMP_S
    stale = records / ".ptp-3phase__joint-interp.json.abc123.tmp"
    fresh = records / ".ptp-3phase__rns-3phase.json.def456.tmp"
    manifest_tmp = records / f".{RECORDS_MANIFEST}.x1.tmp"
    other = records / ".notes.tmp"
    for p in (stale, fresh, manifest_tmp, other):
        p.write_text("{")
    for p in (stale, manifest_tmp, other):
        os.utime(p, (old, old))
    remove_stale_tmp(tmp_path)
    assert not stale.exists() and not manifest_tmp.exists()
    assert fresh.exists() and other.exists()


# ------------------------------------------------------------------ 5. output paths


def test_out_onto_a_directory(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    (tmp_path / "d").mkdir()
    code, _, err = _cli(capsys, "solve", "deploy-full", "--out", str(tmp_path / "d"), "--quiet")
    one_line(code, err, str(tmp_path / "d"), "directory")
    assert (tmp_path / "d").is_dir() and not list((tmp_path / "d").iterdir())


def test_out_below_a_file(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    (tmp_path / "f").write_text("mine")
    code, _, err = _cli(capsys, "solve", "deploy-full", "--out", str(tmp_path / "f" / "rec.json"), "--quiet")
    one_line(code, err, "not a directory")
    assert (tmp_path / "f").read_text() == "mine"


def test_out_in_an_unwritable_place(tmp_path):
    with pytest.raises(PlannerError, match="/proc is not writable") as info:
        write_record({"a": 1}, "/proc/planner-test/rec.json")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kind", ["symlink", "fifo", "device"])
def test_out_never_replaces_a_special_file(capsys, tmp_path, monkeypatch, kind):
    no_solve(monkeypatch)
    target = tmp_path / "target"
    target.write_text("mine")
    out = tmp_path / "out.json"
    if kind == "symlink":
        out.symlink_to(target)
    elif kind == "fifo":
        os.mkfifo(out)
    else:
        out = tmp_path / "null-link"
        out.symlink_to("/dev/null")
    code, _, err = _cli(capsys, "solve", "deploy-full", "--out", str(out), "--quiet")
    one_line(code, err, str(out))
    assert target.read_text() == "mine"
    assert out.is_symlink() or stat.S_ISFIFO(os.lstat(out).st_mode)
    with pytest.raises(PlannerError):
        write_record({"a": 1}, "/dev/null")


def test_report_out_onto_a_file(capsys, tmp_path):
    (tmp_path / "f").write_text("mine")
    code, _, err = _cli(capsys, "report", "--out", str(tmp_path / "f"), "--quiet")
    one_line(code, err, str(tmp_path / "f"), "not a directory")
    assert (tmp_path / "f").read_text() == "mine"


def test_plot_onto_a_file_leaves_no_record(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    (tmp_path / "f").write_text("mine")
    out = tmp_path / "rec.json"
    code, _, err = _cli(capsys, "solve", "deploy-full", "--out", str(out), "--plot", str(tmp_path / "f"), "--quiet")
    one_line(code, err, "--plot")
    assert not out.exists()


def test_failed_plot_removes_the_record(capsys, tmp_path, monkeypatch):
    def fail(record, problem, outdir):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("planner.cli.plot_record", fail)
    path = _copy(tmp_path, "deploy-full", "duration = 60.0", "duration = 40.0")
    out = tmp_path / "rec.json"
    code, _, err = _cli(capsys, "solve", str(path), "--out", str(out), "--plot", str(tmp_path / "figs"), "--quiet")
    one_line(code, err, "--plot", "No space left")
    assert not out.exists() and not list(tmp_path.glob(".rec.json*"))


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_records_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        path = write_record({"a": 1}, tmp_path / "rec.json")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == mode


# ------------------------------------------------------------------ 6. unreadable input


def test_non_utf8_problem_file(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes((PROBLEMS_DIR / "deploy-full.toml").read_bytes().replace(b"fully", b"fully \xff\xfe"))
    code, _, err = _cli(capsys, "solve", str(path), "--quiet")
    one_line(code, err, str(path), "UTF-8")


def test_scheduler_that_is_not_an_address(capsys, monkeypatch):
    monkeypatch.setattr("planner.analysis.analyses.sweep_cerr", lambda *a, **k: pytest.fail("the sweep ran"))
    code, _, err = _cli(capsys, "solve", "energy-planar-2dof", "--scheduler", "not a url", "--quiet")
    one_line(code, err, "--scheduler", "not a url")


# ------------------------------------------------------------------ 7. energy-compare and schemas


@pytest.fixture
def no_conditions(monkeypatch):
    monkeypatch.setattr(energy_compare, "compare_condition", lambda *a, **k: pytest.fail("a condition ran"))


@pytest.mark.parametrize(
    "old, new, key, needle",
    [
        (
            'inspection_planners = ["rns-inspection", "wrist-inverse-jacobian"]',
            'inspection_planners = ["joint-interp", "rns-inspection"]',
            "params.inspection_planners[0]",
            "does not apply to problem 'inspection'",
        ),
        (
            'ptp_planners = ["rns-3phase", "joint-interp"]',
            'ptp_planners = ["rns-3phase", "nlp-3phase"]',
            "params.ptp_planners[1]",
            "no RW mode",
        ),
        (
            "q0_deg = [60, -20, 0, -80, 180, -30, 0]",
            "q0_deg = [60, -20, 0, -80, 180, -30]",
            "params.inspection[2].q0",
            "shape",
        ),
        (
            "q_f_deg = [-140, 30, 0, -80, 180, 180, 0]",
            "q_f_deg = [-140, 30, 0, -80, 180, 180, 900]",
            "params.ptp[3].q_f",
            "joint7",
        ),
        ("ptp_durations = [20.0, 60.0, 20.0]", "ptp_durations = [20.0, 1e9, 20.0]", "params.ptp_durations", "steps"),
    ],
)
def test_energy_compare_is_checked_up_front(tmp_path, no_conditions, old, new, key, needle):
    path = _copy(tmp_path, "energy-compare", old, new)
    with pytest.raises(PlannerError) as info:
        solving.solve(load_problem(path))
    msg = str(info.value)
    assert msg.startswith(f"{path}.{key}") and needle in msg and "\n" not in msg, msg


def test_zero_rotation_axis_of_a_condition(tmp_path):
    path = _copy(tmp_path, "energy-compare", "axis = [0.0, 1.0, 0.0]", "axis = [0.0, 0.0, 0.0]")
    with pytest.raises(PlannerError, match=r"params\.inspection\[1\].*axis"):
        load_problem(path)


@pytest.mark.parametrize(
    "joints, needle",
    [
        ('arm = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"]\n'
         'wheels = ["rw_x", "rw_y", "joint7"]', "joints.wheels: joint(s) joint7 also in arm"),
        ('arm = ["joint1", "joint1", "joint3", "joint4", "joint5", "joint6", "joint7"]',
         "joints.arm: joint(s) joint1 listed more than once"),
        ('positioning = ["joint1", "joint2", "joint3", "joint4"]\nwrist = ["joint4", "joint5", "joint6", "joint7"]',
         "joints.wrist: joint(s) joint4 also in positioning"),
    ],
)  # fmt: skip
def test_joint_groups_must_not_overlap(tmp_path, joints, needle):
    path = _copy(tmp_path, "deploy-full", "[params]", f"[joints]\n{joints}\n\n[params]")
    with pytest.raises(PlannerError, match="^" + re.escape(f"{path}.{needle}")):
        load_problem(path)


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("intervals = [8, 30, 8]", "intervals = [100000, 100000, 100000]", "nlp.intervals: expected 2 to 200"),
        ("intervals = [8, 30, 8]", "intervals = [8, 1, 8]", "nlp.intervals: expected 2 to 200"),
        ("peak_norm = 0", "peak_norm = 3", "nlp.peak_norm: expected 0 or an even power"),
    ],
)
def test_nlp_mesh_checks_name_file_and_key(tmp_path, old, new, key):
    """A mesh too large to allocate (298 GiB at 100000) is refused at load, naming the key."""
    path = _copy(tmp_path, "ptp-3phase", old, new)
    with pytest.raises(PlannerError, match="^" + re.escape(f"{path}.{key}")):
        load_problem(path)


@pytest.mark.parametrize(
    "name, old, new, planner",
    [
        ("inspection", "angle_deg = 180.0 ", "angle_deg = 1e300 ", "rns-inspection"),
        ("ptp-3phase", "tj_gain = 20.0 ", "tj_gain = 1e300 ", "transpose-jacobian"),
    ],
)
def test_a_diverging_plan_is_an_error_not_a_record_of_nans(tmp_path, capsys, name, old, new, planner):
    path = _copy(tmp_path, name, old, new)
    out = tmp_path / "rec.json"
    code = main(["solve", str(path), "--planner", planner, "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2 and len(err) == 1, captured.err
    assert err[0].startswith(f"planner: error: {path}: {planner} diverged: ") and "not finite" in err[0]
    assert not out.exists()


def test_degree_key_out_of_range_shows_degree_bounds(tmp_path):
    path = _copy(tmp_path, "ptp-3phase", "trace_step_deg = 0.05 ", "trace_step_deg = 1e-6 ")
    with pytest.raises(
        PlannerError, match=re.escape(f"{path}.params.rns.trace_step_deg: 1e-06 out of range [5.72958e-05, 5.72958]")
    ):
        load_problem(path)


@pytest.mark.parametrize(
    "old, new, key",
    [
        (
            'ptp_planners = ["rns-3phase", "joint-interp"]',
            'ptp_planners = ["rns-3phase", "rns-3phase"]',
            "ptp_planners",
        ),
        ('name = "I2 turn about y"', 'name = "I1 paper"', "inspection"),
    ],
)
def test_energy_compare_refuses_duplicates(tmp_path, old, new, key):
    path = _copy(tmp_path, "energy-compare", old, new)
    with pytest.raises(PlannerError, match="^" + re.escape(f"{path}.params.{key}: ")):
        load_problem(path)


def test_info_refuses_a_configuration_outside_the_limits(capsys):
    assert main(["info", "--q-deg", "1e308", "0", "0", "0", "0", "0", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["planner: error: --q-deg: joint joint1 = 1.75e+306 rad; expected an angle within +-1e+06 rad"]
    assert main(["info", "--q-deg", "400", "0", "0", "0", "0", "0", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["planner: error: --q-deg: joint joint1 = 400 deg is outside its limits [-360.001, 360.001] deg"]


@pytest.mark.parametrize("robot", ["ets7-7dof", "orbiter-7dof"])
def test_info_refuses_an_angle_beyond_any_precision(capsys, robot):
    """1e308 rad: numpy's overflow warning was a second stderr line (ets7-7dof), and a
    continuous joint (orbiter-7dof, no limits) took it, printing inf degrees."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["info", robot, "--q", "1e308", "0.3", "0.2", "0.4", "0.1", "0.5", "0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("planner: error: --q: joint "), err
    assert err[0].endswith(" = 1e+308 rad; expected an angle within +-1e+06 rad"), err


def test_usage_error_is_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", "ptp-3phase", "--grid", "abc"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "invalid int value: 'abc'" in err[0]


def test_a_wheel_on_the_arm_is_refused(tmp_path):
    """[joints] wheels naming an arm joint (the arm then takes rw_z): one line naming the key,
    not a singular matrix in RW mode."""
    path = _copy(tmp_path, "deploy-full", "[params]", '[joints]\nwheels = ["rw_x", "rw_y", "joint7"]\n\n[params]')
    with pytest.raises(
        PlannerError,
        match="^" + re.escape(f"{path}.joints.wheels: ") + ".*wheel joint joint7 is not mounted on the base",
    ):
        load_problem(path).load_robot()


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('iyy="0.06" iyz="0" izz="0.06"/></inertial>\n  </link>\n  <joint name="rw_y"',
         'iyy="0.02" iyz="0" izz="0.09"/></inertial>\n  </link>\n  <joint name="rw_y"', "transverse inertias 0.02 and 0.09"),
        ('<inertial><origin xyz="0 0 0"/><mass value="10.0"/>', '<inertial><origin xyz="0 0.05 0"/><mass value="10.0"/>',
         "centre of mass 0.05 m off it"),
    ],
)  # fmt: skip
def test_an_unbalanced_rotor_is_refused(tmp_path, old, new, needle):
    """eq. (26) and the NLP's wheel model take a wheel's inertia as independent of its angle."""
    from planner import load_robot

    text = (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    assert old in text
    path = tmp_path / "rotor.urdf"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(
        PlannerError, match=re.escape(f"{path}: wheel joint rw_x: expected a rotor balanced") + ".*" + re.escape(needle)
    ):
        load_robot(path)


def test_robot_refuses_overlapping_groups_through_the_api():
    from planner import load_robot

    arm = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"]
    with pytest.raises(PlannerError, match="joint7 are both arm and wheel"):
        load_robot("ets7-7dof", arm, ["rw_x", "rw_y", "joint7"])
    with pytest.raises(PlannerError, match="joint1 listed more than once"):
        load_robot("ets7-7dof", ["joint1", *arm])


def test_param_variation_range_must_be_ordered(tmp_path):
    path = _copy(tmp_path, "energy-param-variation", "alpha_max = 1.0", "alpha_max = 0.05")
    with pytest.raises(PlannerError, match=rf"^{path}\.params: alpha_max 0.05 is below alpha_min 0.1"):
        load_problem(path)


# ------------------------------------------------------------------ 9. reference timing


def test_reference_slow_flag_is_decided_by_a_warm_run(tmp_path, monkeypatch):
    from planner.report import reference, reference_update

    times = iter([reference_update.SLOW_S + 20.0, 1.0])  # cold (compiling), then warm
    calls = []

    def fake_solve(problem, planner, options):
        calls.append(planner)
        rec = {"metrics": {"T_sum": 2.0}, "solver": {"cost": None, "iterations": 0, "return_status": "closed_form"}}
        rec["solver"]["solve_time_s"] = next(times)
        return rec

    monkeypatch.setattr(reference_update, "planned_runs", lambda: [("p", "q", "", {})])
    monkeypatch.setattr(solving, "solve", fake_solve)
    (path,) = reference_update.update_reference(progress=False, directory=tmp_path)
    entry = reference.read_entry(path)
    assert calls == ["q", "q"]
    assert not entry.slow and entry.solve_time_s == 1.0


def test_reference_slow_when_the_warm_run_is_slow_too(tmp_path, monkeypatch):
    from planner.report import reference, reference_update

    def fake_solve(problem, planner, options):
        rec = {"metrics": {"T_sum": 2.0}, "solver": {"cost": None, "iterations": 0, "return_status": "sweep"}}
        rec["solver"]["solve_time_s"] = reference_update.SLOW_S + 5.0
        return rec

    monkeypatch.setattr(reference_update, "planned_runs", lambda: [("p", "q", "", {})])
    monkeypatch.setattr(solving, "solve", fake_solve)
    (path,) = reference_update.update_reference(progress=False, directory=tmp_path)
    assert reference.read_entry(path).slow


# ------------------------------------------------------------------ 10. compare with a failed planner


def test_compare_shows_the_other_rows_when_one_planner_fails(capsys, tmp_path, monkeypatch):
    path = _copy(
        tmp_path,
        "deploy-partial",
        'planners = ["rns-deploy-partial", "joint-interp", "nlp-deploy"]',
        'planners = ["rns-deploy-partial", "joint-interp"]',
    )
    path.write_text(_without_rw(path.read_text()))
    real = solving.solve

    def solve(problem, planner=None, options=None):
        if planner == "rns-deploy-partial":
            raise PlannerError("rns-deploy-partial: the path stops at a singularity")
        return real(problem, planner, options)

    monkeypatch.setattr(solving, "solve", solve)
    code, out, err = _cli(capsys, "compare", str(path), "--quiet")
    # the stderr line carries the cause, not only the table row
    line = one_line(code, err, "1 planner(s) failed: rns-deploy-partial: the path stops at a singularity")
    assert "joint-interp" not in line
    rows = {r.split()[0]: r for r in out.splitlines()[2:]}
    assert "error: rns-deploy-partial: the path stops at a singularity" in rows["rns-deploy-partial"]
    assert "success" in rows["joint-interp"]


# ------------------------------------------------------------------ 11. options that do not apply


@pytest.mark.parametrize(
    "problem, planner, flags, flag",
    [
        ("ptp-3phase", "rns-3phase", ["--objective", "energy"], "--objective"),
        ("ptp-3phase", "joint-interp", ["--ipopt", "tol=1e-6"], "--ipopt"),
        ("ptp-3phase", "rns-3phase", ["--grid", "10"], "--grid"),
        ("ptp-3phase", "rns-3phase", ["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler"),
        ("ptp-3phase", "nlp-3phase", ["--grid", "5"], "--grid"),
        ("energy-planar-2dof", "cerr-map", ["--wheels"], "--wheels"),
        ("energy-planar-2dof", "cerr-map", ["--objective", "energy"], "--objective"),
        ("energy-compare", "energy-compare", ["--wheels"], "--wheels"),
        ("energy-compare", "energy-compare", ["--grid", "5"], "--grid"),
    ],
)
def test_option_that_does_not_apply_is_refused(capsys, monkeypatch, problem, planner, flags, flag):
    no_solve(monkeypatch)
    code, _, err = _cli(capsys, "solve", problem, "--planner", planner, *flags, "--quiet")
    line = one_line(code, err, f"planner '{planner}' does not take {flag}", "it applies to:")
    takers = line.split("it applies to: ")[1].rstrip(")").split(", ")
    assert takers == registry.takers(flag.lstrip("-")) and planner not in takers


def test_rw_planners_need_wheels_and_the_attitude_objective(tmp_path):
    """Both refused before any work: at load (the objective), and by the report before its first run (the robot)."""
    path = _copy(tmp_path, "ptp-3phase", 'objective = "attitude"', 'objective = "energy"')
    with pytest.raises(
        PlannerError, match=re.escape(f"{path}.rw_planners[4]: 'nlp-3phase' in RW mode needs [nlp] objective")
    ):
        load_problem(path)
    orb = _copy(
        tmp_path, "ptp-orbiter", 'planners = ["rns-3phase"', 'rw_planners = ["joint-interp"]\nplanners = ["rns-3phase"'
    )
    with pytest.raises(PlannerError, match=re.escape(f"{orb}.rw_planners: robot orbiter-7dof has no reaction wheels")):
        report.run_report(tmp_path / "out", progress=False, problems=[orb])
    assert not (tmp_path / "out" / "records").exists()


def test_wheel_limits_on_a_robot_without_wheels(tmp_path):
    path = _copy(tmp_path, "ptp-orbiter", "acceleration = 1.5 ", "acceleration = 1.5\nwheel_effort = 0.1 ")
    with pytest.raises(
        PlannerError, match=re.escape(f"{path}.limits.wheel_effort: orbiter-7dof has no reaction wheels")
    ):
        solving.solve(load_problem(path), "joint-interp")


def test_out_where_root_cannot_write_is_refused_before_solving(capsys, monkeypatch):
    """/sys: os.access says writable to root, a real file says not; refused before any solve."""
    no_solve(monkeypatch)
    code, _, err = _cli(capsys, "solve", "ptp-3phase", "--planner", "joint-interp", "--out", "/sys/planner-test.json")
    one_line(code, err, "--out /sys/planner-test.json: /sys is not writable")


def test_wheels_with_the_energy_objective_is_one_line(capsys, tmp_path):
    out = tmp_path / "r.json"
    code, _, err = _cli(
        capsys, "solve", "ptp-3phase", "--planner", "nlp-3phase", "--wheels", "--objective", "energy", "--out", str(out)
    )
    one_line(code, err, "--wheels: expected the attitude objective")
    assert not out.exists()


def test_api_refuses_an_option_that_does_not_apply(monkeypatch):
    no_solve(monkeypatch)
    with pytest.raises(PlannerError, match=r"planner 'rns-3phase' does not take --objective \(it applies to: nlp-"):
        solving.solve("ptp-3phase", "rns-3phase", Options(objective="energy"))


def test_every_planner_declares_its_options():
    assert set(registry.APPLICABLE) == set(registry.planner_names())
    assert registry.takers("objective") == ["nlp-3phase", "nlp-deploy"]
    assert registry.takers("grid") == registry.takers("scheduler") == ["cerr-map", "cerr-param-variation"]


def test_compare_passes_each_planner_only_its_options(capsys, monkeypatch):
    seen = {}

    def solve(problem, planner=None, options=None):
        seen[planner] = options
        return {"planner": planner, "mode": "rw", "metrics": {}, "solver": {"status": "success"}}

    monkeypatch.setattr(solving, "solve", solve)
    code, _, _ = _cli(capsys, "compare", "deploy-partial", "--wheels", "--objective", "energy", "--quiet")
    assert code == 0
    assert seen["joint-interp"].wheels and seen["joint-interp"].objective is None
    assert seen["nlp-deploy"].objective == "energy" and seen["nlp-deploy"].wheels


def test_compare_refuses_an_option_no_planner_takes(capsys, monkeypatch):
    no_solve(monkeypatch)
    code, _, err = _cli(capsys, "compare", "inspection", "--objective", "energy", "--quiet")
    one_line(code, err, "--objective", "none of inspection's planners")


def test_report_passes_each_planner_only_its_options():
    prob = load_problem("energy-spatial-4dof")
    opts = grid.run_options(prob, full=False, progress=False)
    assert registry.restrict(opts, "cerr-map").grid == grid.REDUCED_GRID
    assert registry.restrict(opts, "joint-interp") == dataclasses.replace(opts, grid=None)
    assert registry.restrict(Options(wheels=True, ipopt=(("tol", 1e-6),)), "rns-3phase") == Options(wheels=True)


# ------------------------------------------------------------------ 13. an independent reactionless residual


def _residual(robot, rec) -> float:
    """max |M~_wm qdot| / (|M~_wm|_2 |qdot|) over the reactionless samples, from the record alone."""
    t, q, qdot = (np.asarray(rec[k], dtype=float) for k in ("t", "q", "qdot"))
    inside = np.zeros(len(t), dtype=bool)
    for ph in rec["phases"]:
        if ph["reactionless"]:
            inside |= (t >= ph["t0"] - 1e-9) & (t <= ph["t1"] + 1e-9)
    _, mwm = robot.momentum_batch(q[inside])
    out = []
    for m, v in zip(mwm, qdot[inside]):
        if np.linalg.norm(v) >= 1e-12:
            out.append(np.linalg.norm(m @ v) / (np.linalg.svd(m, compute_uv=False)[0] * np.linalg.norm(v)))
    return max(out, default=0.0)


def _assert_residual(robot, rec) -> None:
    mine, theirs = _residual(robot, rec), rec["metrics"]["max_reactionless_residual"]
    assert abs(mine - theirs) <= max(1e-6 * abs(mine), 1e-14), (mine, theirs)


@pytest.mark.parametrize(
    "problem, planner, resolved",
    [
        ("inspection", "rns-inspection", True),  # 5e-8: eq. (7)'s gradient term, well above round-off
        ("deploy-full", "rns-deploy", False),  # 1e-15: round-off, below the absolute floor
    ],
)
def test_reactionless_residual_recomputed_independently(problem, planner, resolved):
    # at dt = the record's 10 ms sampling, the record holds every simulated sample
    rec = solving.solve(problem, planner, Options(dt=0.01))
    robot = load_problem(problem).load_robot()
    assert len(rec["t"]) >= 100 and len(rec["t"]) == round(rec["t"][-1] / 0.01) + 1
    _assert_residual(robot, rec)
    under = {**rec, "metrics": {**rec["metrics"]}}
    under["metrics"]["max_reactionless_residual"] /= 10
    if resolved:  # an under-reported residual is caught
        assert rec["metrics"]["max_reactionless_residual"] > 1e-12
        with pytest.raises(AssertionError):
            _assert_residual(robot, under)
