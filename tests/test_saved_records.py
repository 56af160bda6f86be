"""Saved records as inputs: ``compare --planner/--skip --out`` writes them, and ``plot``,
``export`` and ``animate --record`` read them back without solving again; a file that is
no record (or of another format) is one line naming the file and key."""

import json
import os
import tomllib

import numpy as np
import pytest
from conftest import no_solve, one_line
from scipy.spatial.transform import Rotation

from planner import cli, problems
from planner.errors import PlannerError
from planner.export import record_table
from planner.saved import load_record
from planner.solving import solve

PROBLEM = "ptp-3phase"
PLANNERS = ("rns-3phase", "joint-interp")


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """Two closed-form records of ptp-3phase written by ``compare --planner ... --out``."""
    out = tmp_path_factory.mktemp("records")
    argv = ["compare", PROBLEM, "--quiet", "--out", str(out)]
    for name in PLANNERS:
        argv += ["--planner", name]
    assert cli.main(argv) == 0
    return {name: out / f"{PROBLEM}__{name}.json" for name in PLANNERS}


def test_compare_writes_one_record_a_chosen_planner(saved):
    """Only the chosen planners ran: one record each, nothing else in the directory."""
    assert sorted(p.name for p in next(iter(saved.values())).parent.iterdir()) == sorted(p.name for p in saved.values())
    for name, path in saved.items():
        record = load_record(path)
        assert record["planner"] == name and record["format"] == 1 and record["validity"]["valid"]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--planner", "nope"], "--planner nope: not a planner of ptp-3phase; its planners: rns-3phase"),
        (["--skip", "rns-3phase", "--planner", "rns-3phase"], "--skip: leaves none of ptp-3phase's planners"),
    ],
)
def test_compare_refuses_a_selection_that_is_no_planner(capsys, monkeypatch, argv, needle):
    no_solve(monkeypatch)
    one_line(cli.main(["compare", PROBLEM, *argv]), capsys.readouterr().err, needle)


def test_plot_draws_saved_records_without_solving(saved, tmp_path, monkeypatch, capsys):
    """Each record's figures and, for two, the side-by-side ones of compare --plot."""
    no_solve(monkeypatch)
    out = tmp_path / "figs"
    assert cli.main(["plot", *map(str, saved.values()), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert f"{PROBLEM}_compare_deviation.png" in names and f"{PROBLEM}_compare_snapshots.png" in names
    assert all(any(n.startswith(f"{PROBLEM}_{p}") for n in names) for p in PLANNERS)
    assert all(p.stat().st_size > 10_000 for p in out.iterdir())


def test_export_csv_and_npz_carry_the_samples_with_units(saved, tmp_path):
    """The columns read back exactly; the rotation angle is the geodesic angle of
    R(0)^T R(t) (checked with scipy's rotations, not the package's quaternion code)."""
    record = load_record(saved["joint-interp"])
    csv, npz = tmp_path / "r.csv", tmp_path / "r.npz"
    assert cli.main(["export", str(saved["joint-interp"]), "--format", "csv", "--out", str(csv)]) == 0
    assert cli.main(["export", str(saved["joint-interp"]), "--format", "npz", "--out", str(npz)]) == 0
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert header[0] == "t [s]" and "q joint4 [rad]" in header and "base rotation angle [deg]" in header
    assert np.array_equal(data[:, 0], record["t"])
    assert np.array_equal(data[:, header.index("qdot joint2 [rad/s]")], np.array(record["qdot"])[:, 1])
    rots = Rotation.from_quat(np.array(record["base_quat"]))
    angle = np.degrees((rots[0].inv() * rots).magnitude())
    assert np.allclose(data[:, header.index("base rotation angle [deg]")], angle, atol=1e-9)
    assert angle.max() > 1.0  # joint interpolation turns the base: the column is not all zeros
    with np.load(npz) as z:
        assert list(z["columns"]) == header
        assert np.array_equal(z["data"], data)
        assert json.loads(str(z["record"]))["planner"] == "joint-interp"


def test_animate_shows_saved_records(saved, tmp_path, monkeypatch, capsys):
    no_solve(monkeypatch)
    out = tmp_path / "v.html"
    assert cli.main(["animate", *[a for p in saved.values() for a in ("--record", str(p))], "--out", str(out)]) == 0
    page = out.read_text()
    assert all(p in page for p in PLANNERS)
    code = cli.main(["animate", PROBLEM, "--record", str(saved["rns-3phase"]), "--out", str(tmp_path / "w.html")])
    one_line(code, capsys.readouterr().err, "animate --record: shows saved records as they are; PROBLEM")
    assert not (tmp_path / "w.html").exists()


def _variant(saved, tmp_path, change) -> str:
    record = json.loads(saved["rns-3phase"].read_text())
    change(record)
    path = tmp_path / "old.json"
    path.write_text(json.dumps(record))
    return str(path)


def test_a_record_from_before_the_format_key_is_read(saved, tmp_path, monkeypatch):
    """Records written before ``format`` existed follow the same contract: read as format 1."""
    no_solve(monkeypatch)
    path = _variant(saved, tmp_path, lambda r: r.pop("format"))
    assert cli.main(["export", path, "--format", "csv", "--out", str(tmp_path / "o.csv")]) == 0
    names, data = record_table(load_record(path))
    assert data.shape == (len(load_record(path)["t"]), len(names))


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda r: r.update(format=2), "old.json.format: 2; this version reads record format 1"),
        (lambda r: r.pop("q"), "old.json: missing key 'q'"),
        (lambda r: r.update(q=r["q"][:-1]), "old.json.q: shape"),
        (lambda r: r.update(base_quat=[[None] * 4] * len(r["t"])), "old.json.base_quat: expected numbers"),
        (lambda r: r.update(robot="problems/robots/nope.urdf"), "old.json.robot: problems/robots/nope.urdf: URDF"),
        (lambda r: r.update(problem="no-such-problem"), "old.json.problem: 'no-such-problem' is no named problem"),
        (lambda r: r["q"][3].__setitem__(0, 10**400), "old.json.q: expected numbers"),
        (lambda r: r.update(initial_momentum=[10**400, 0, 0]), "old.json.initial_momentum: expected three numbers"),
        (lambda r: r.update(phases="x"), "old.json.phases: expected a list of phases, got str"),
        (lambda r: r["phases"][0].pop("t0"), "old.json.phases[0]: expected {name, t0 [s], t1 [s], reactionless"),
        (lambda r: r.update(validity="x"), "old.json.validity: expected an object, got str"),
        (lambda r: r.update(base_quat=[[0, 0, 0, 0]] * len(r["t"])), "old.json.base_quat[0]: |q| = 0; expected unit"),
        (lambda r: r.update(format=True), "old.json.format: True; this version reads record format 1"),
        (lambda r: r.update(t=[0.0] * len(r["t"])), "old.json.t: expected at least two non-decreasing times"),
        (lambda r: r.update(joint_names=list(range(7))), "old.json.joint_names: expected the arm's joint names"),
        (lambda r: r["joint_names"].reverse(), "old.json.joint_names: ['joint7'"),
    ],
)
def test_a_file_that_is_no_record_is_one_line(saved, tmp_path, capsys, monkeypatch, change, needle):
    no_solve(monkeypatch)
    path = _variant(saved, tmp_path, change)
    code = cli.main(["plot", path, "--out", str(tmp_path / "figs")])
    one_line(code, capsys.readouterr().err, needle)
    assert not (tmp_path / "figs").exists() or not any((tmp_path / "figs").iterdir())


def test_a_record_too_long_to_view_is_one_line(saved, tmp_path, capsys, monkeypatch):
    """Times stretched a billion-fold would ask the view for 3e11 frames (terabytes)."""
    no_solve(monkeypatch)
    path = _variant(saved, tmp_path, lambda r: r.update(t=[1e9 * x for x in r["t"]]))
    code = cli.main(["animate", "--record", path, "--out", str(tmp_path / "v.html")])
    one_line(code, capsys.readouterr().err, "frames; the view shows at most 20000")
    assert not (tmp_path / "v.html").exists()


def test_a_truncated_record_is_one_line(saved, tmp_path, capsys):
    path = tmp_path / "cut.json"
    path.write_text(saved["rns-3phase"].read_text()[:5000])
    code = cli.main(["export", str(path), "--format", "csv", "--out", str(tmp_path / "o.csv")])
    one_line(code, capsys.readouterr().err, f"{path}: not a JSON record")
    assert not (tmp_path / "o.csv").exists()


def test_a_fifo_or_directory_record_is_refused_not_read(tmp_path, capsys):
    """A FIFO would block the read for ever (as for --warm-start, the same reader)."""
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    for path in (fifo, tmp_path):
        code = cli.main(["export", str(path), "--format", "csv", "--out", str(tmp_path / "o.csv")])
        one_line(code, capsys.readouterr().err, f"{path}: not a regular file")
    assert not (tmp_path / "o.csv").exists()


def test_the_rotation_angle_metrics_are_the_geodesic_angle(saved):
    """max/final_rotation_deg: the angle of R(0)^T R(t) (scipy, not the package's code),
    the max over the simulation grid, at least the largest of the recorded samples."""
    record = load_record(saved["joint-interp"])
    rots = Rotation.from_quat(np.array(record["base_quat"]))
    angle = np.degrees((rots[0].inv() * rots).magnitude())
    m = record["metrics"]
    assert m["final_rotation_deg"] == pytest.approx(angle[-1], abs=1e-9)
    assert angle.max() - 1e-9 <= m["max_rotation_deg"] <= angle.max() + 1e-2
    assert m["max_rotation_deg"] >= max(abs(x) for x in m["max_dev_deg"]) - 1e-9


@pytest.mark.parametrize("problem, wheels", [("ptp-3phase", True), ("ptp-orbiter", False)])
def test_the_table_has_units_and_wheel_columns_only_with_wheels(capsys, problem, wheels):
    """Every metric header carries its unit; T_sum, T_max and the RW torque (eq. 24's
    energies with the wheels holding the base, the wheels' torque) only for a robot with
    wheels; the rotation angle and the residual are explained under the table."""
    assert cli.main(["solve", problem, "--planner", "joint-interp", "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = [h.strip() for h in lines[0].split("  ") if h.strip()]
    metric = head[2 : head.index("time [s]")]
    assert all(h.endswith("]") for h in metric), metric
    assert ("T_sum [J s]" in head and "max RW torque [N m]" in head) is wheels
    assert "max rot [deg]" in head and "final rot [deg]" in head
    assert lines[-2].startswith("rot: the base's rotation angle") and lines[-1].startswith("RL resid: ")


def test_a_problem_from_a_dict_is_the_problem_of_its_file(tmp_path):
    """problems.from_dict takes a file's tables as a dict (degrees as in TOML), checks them
    the same way (an unknown key names <dict>.params) and leaves the dict as it was."""
    tables = tomllib.loads(problems.load_problem(PROBLEM).path.read_text())
    before = json.dumps(tables, sort_keys=True)
    built = problems.from_dict(tables)
    assert json.dumps(tables, sort_keys=True) == before
    assert built.params == problems.load_problem(PROBLEM).params
    a, b = solve(built, "joint-interp"), solve(PROBLEM, "joint-interp")
    assert a["metrics"]["max_dev_deg"] == b["metrics"]["max_dev_deg"]
    with pytest.raises(PlannerError, match=r"^<dict>\.params: unknown key 'bogus'"):
        problems.from_dict({**tables, "params": {**tables["params"], "bogus": 1}})
