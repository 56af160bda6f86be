"""Problem suites (``planner suite``): the drawn cases, the run, the table and the records."""

import json
import os
import subprocess
import sys

import coal
import distributed
import numpy as np
import pinocchio as pin
import pytest

from planner import suite as st
from planner.errors import PlannerError
from planner.options import Options
from planner.planners.frames import frame_positions
from planner.problems import load_problem
from planner.suite import SUITES_DIR


@pytest.fixture(scope="module")
def suite():
    return st.load_suite("ptp-random")


def _replace(tmp_path, old, new):
    src = (SUITES_DIR / "ptp-random.toml").read_text()
    assert old in src
    path = tmp_path / "s.toml"
    path.write_text(src.replace(old, new, 1))
    return path


def _coal_clearance(robot, geom, q) -> float:
    """Smallest distance over the non-adjacent geometry pairs at arm angles q, by coal through
    Pinocchio's geometry model of the URDF (not the planner's collision model)."""
    model, parents = robot.model, robot.model.parents
    data = model.createData()
    x = pin.neutral(model)
    for name, angle in zip(robot.arm_joints, q):
        x[model.joints[model.getJointId(name)].idx_q] = angle
    arm = {model.getJointId(n) for n in robot.arm_joints}
    gdata = pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, x)
    # the base (root joint 1) against the arm, arm against arm; not adjacent bodies, nor
    # the base and the link mounted on it
    objs = [
        (k, go.parentJoint, go.geometry) for k, go in enumerate(geom.geometryObjects) if go.parentJoint in arm | {1}
    ]
    best = np.inf
    for i, (ka, ja, ga) in enumerate(objs):
        for kb, jb, gb in objs[i + 1 :]:
            if ja == jb or parents[ja] == jb or parents[jb] == ja or (min(ja, jb) == 1 and parents[max(ja, jb)] == 1):
                continue
            res = coal.DistanceResult()
            d = coal.distance(
                ga, coal.Transform3s(gdata.oMg[ka]), gb, coal.Transform3s(gdata.oMg[kb]), coal.DistanceRequest(), res
            )
            best = min(best, d)
    return best


def test_shipped_suite_has_twenty_admissible_distinct_cases(suite):
    """>= 20 cases; each q within the URDF limits, collision-free by coal (pairs and distances
    computed here) and non-singular (sigma_min(M~_wm,P) >= 1 kg m^2 by the SVD)."""
    assert len(suite.cases) >= 20
    robot = suite.cases[0].load_robot()
    geom = pin.buildGeomFromUrdf(robot.model, str(robot.urdf), pin.GeometryType.COLLISION)
    qs = [np.array(q) for c in suite.cases for q in (c.params.q_i, c.params.q_f)]
    assert len({tuple(np.round(q, 9)) for q in qs}) == len(qs)
    for q in qs:
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
        mwm = robot.momentum_matrices(q)[1][:, robot.positioning_index]
        assert np.linalg.svd(mwm, compute_uv=False)[-1] >= 1.0
        assert _coal_clearance(robot, geom, q) >= 0.05
    for c in suite.cases:
        assert np.max(np.abs(np.subtract(c.params.q_f, c.params.q_i))) >= np.radians(30.0) - 1e-12


def test_cases_are_reproducible_and_depend_on_the_seed(tmp_path, suite):
    again = st.load_suite("ptp-random")
    assert [c.params.q_i for c in again.cases] == [c.params.q_i for c in suite.cases]
    other = st.load_suite(_replace(tmp_path, "seed = 20261217", "seed = 1"))
    assert other.cases[0].params.q_i != suite.cases[0].params.q_i


def test_a_case_is_the_base_problem_with_its_target_at_q_f(suite):
    c = suite.cases[0]
    assert c.kind == "ptp" and c.robot == "ets7-7dof" and c.name == "ptp-random-01"
    robot = c.load_robot()
    x, _ = frame_positions(robot, c.params.task_frame, np.array([c.params.q_f]))
    assert np.allclose(x[0], c.params.target)


def test_the_suites_nlp_table_replaces_the_bases(tmp_path, suite):
    """The cases take the suite's [nlp] table whole; without one they keep the base problem's."""
    base = load_problem("ptp-3phase")
    assert suite.cases[0].nlp.torque_eighths and not suite.cases[0].nlp.quarter_points
    assert suite.cases[0].nlp != base.nlp
    src = (SUITES_DIR / "ptp-random.toml").read_text()
    assert "\n[nlp]\n" in src
    path = tmp_path / "s.toml"
    path.write_text(src[: src.index("\n[nlp]\n")].replace("cases = 24", "cases = 2"))
    assert all(c.nlp == base.nlp for c in st.load_suite(path).cases)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("cases = 24", "cases = 0", "generate.cases"),
        ("seed = 20261217", "seed = 1.5", "generate.seed"),
        (
            'base = "ptp-3phase"',
            'base = "deploy-full"',
            "s.toml.base: 'deploy-full' is of kind 'deploy-full'; a suite needs",
        ),
        ('"nlp-3phase"]', '"rns-deploy"]', "planners: 'rns-deploy' does not apply"),
        ("[-150, -20]", "[-150, 200]", "generate.range_deg[3]"),
        ("[-150, -20], ", "", "generate.range_deg: expected 7"),
        ("min_clearance_m = 0.05", "min_clearance_m = 5.0", "draws gave 0 of 24"),
        ("min_travel_deg", "min_trip_deg", "unknown key 'min_trip_deg'"),
        ("torque_eighths = true", "torque_eighth = true", "s.toml.nlp: unknown key 'torque_eighth'"),
        ("w_jerk = 0.1", "w_jerk = -0.1", "s.toml.nlp.w_jerk"),
        ('mu_strategy = "monotone"', 'mu_strategy = "fast"', "s.toml.nlp.ipopt.mu_strategy"),
    ],
)
def test_bad_suite_files_name_file_and_key(tmp_path, old, new, needle):
    path = _replace(tmp_path, old, new)
    path.write_text(path.read_text().replace("[generate]", "[generate]\nmax_draws = 2000"))
    with pytest.raises(PlannerError) as err:
        st.load_suite(path)
    assert str(path) in str(err.value) and needle in str(err.value), str(err.value)


def test_summary_counts_failures_and_compares_with_the_baseline():
    def rec(peak, valid, status="success", t=1.0):
        return {
            "metrics": {"max_dev_deg": [0.0, -peak, peak / 2]},
            "validity": {"valid": valid},
            "solver": {"status": status, "solve_time_s": t},
        }

    results = [
        ("c1", "joint-interp", rec(2.0, True), None),
        ("c1", "nlp-3phase", rec(0.5, True, t=3.0), None),
        ("c2", "joint-interp", rec(1.0, True), None),
        ("c2", "nlp-3phase", rec(1.5, False, t=5.0), None),
        ("c3", "joint-interp", rec(1.0, True), None),
        ("c3", "nlp-3phase", None, "IPOPT stopped with Infeasible_Problem_Detected"),
    ]
    rows = {r["planner"]: r for r in st.summary(results)}
    nlp = rows["nlp-3phase"]
    assert (nlp["cases"], nlp["solved"], nlp["valid"]) == (3, 2, 1)
    assert (nlp["below_baseline"], nlp["compared"]) == (1, 2)
    assert nlp["peak_deg"] == (1.0, 1.5) and nlp["solve_time_s"] == (4.0, 5.0)
    assert rows["joint-interp"]["below_baseline"] is None
    lines = st.summary_table(st.summary(results))
    assert "| nlp-3phase | 2/3 | 1/3 | 1/2 | 1.000 / 1.500 | 4.00 / 5.00 |" in lines


def test_run_locally_and_on_a_dask_cluster_agree(suite):
    planners = ("joint-interp",)
    local = st.run_suite(suite, planners, Options(), cases=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        remote = st.run_suite(suite, planners, Options(), scheduler=cl.scheduler_address, cases=2)
    assert [(c, p) for c, p, _, _ in local] == [("ptp-random-01", "joint-interp"), ("ptp-random-02", "joint-interp")]
    for (_, _, a, ea), (_, _, b, eb) in zip(local, remote):
        assert ea is None and eb is None
        assert a["metrics"]["max_dev_deg"] == b["metrics"]["max_dev_deg"]
        assert a["validity"] == b["validity"]


def _cli(*args, cwd=None):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "planner", "suite", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=cwd,
    )


def test_cli_writes_every_record_and_a_summary_that_matches_them(tmp_path):
    out = tmp_path / "run"
    proc = _cli("ptp-random", "--cases", "2", "--planner", "joint-interp", "--planner", "rns-3phase", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    records = sorted((out / "records").glob("*.json"))
    assert [p.name for p in records] == [
        "ptp-random-01__joint-interp.json",
        "ptp-random-01__rns-3phase.json",
        "ptp-random-02__joint-interp.json",
        "ptp-random-02__rns-3phase.json",
    ]
    recs = [json.loads(p.read_text()) for p in records]
    peaks = [max(abs(x) for x in r["metrics"]["max_dev_deg"]) for r in recs]
    text = (out / "summary.md").read_text()
    for peak in peaks:
        assert f"{peak:.3f} deg" in text
    ji = sorted(peaks[0::2])
    assert f"| joint-interp | 2/2 | 2/2 | - | {np.median(ji):.3f} / {ji[-1]:.3f} |" in text
    assert "| joint-interp | 2/2 |" in proc.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("nosuch",), "unknown suite 'nosuch'; known suites: ets7-deploy, ets7-ptp, orbiter-deploy"),
        (("ptp-random", "--planner", "rns-deploy"), "--planner rns-deploy: not a planner of suite ptp-random"),
        (("ptp-random", "--cases", "0"), "--cases: expected 1 to 24"),
        (("ptp-random", "--planner", "joint-interp", "--ipopt", "tol=1e-6"), "--ipopt applies to none of suite"),
        (("ptp-random", "--scheduler", "not a url"), "--scheduler: expected a dask scheduler address"),
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, args, needle):
    out = tmp_path / "run"
    proc = _cli(*args, "--out", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert not out.exists()


def test_cli_refuses_an_output_that_is_a_file(tmp_path):
    out = tmp_path / "run"
    out.write_text("x")
    proc = _cli("ptp-random", "--cases", "1", "--out", str(out))
    assert proc.returncode == 2 and "exists and is not a directory" in proc.stderr
    assert out.read_text() == "x"


def test_draw_budget_is_bounded(tmp_path):
    path = _replace(tmp_path, "[generate]", "[generate]\nmax_draws = 2000000")
    with pytest.raises(PlannerError, match=r"generate\.max_draws: 2000000 out of range \[1, 1000000\]"):
        st.load_suite(path)
