"""The report's same-motion table (planner.report.motion): plans of one q_i -> q_f from
different problems side by side, its figures checked against the problem files.

Two cheap copies of the named problems that share ptp-3phase's motion (the 3-phase RNS
plan and joint interpolation in 30 s; joint interpolation in ptp-reactionless's 120 s)
run through the report; the expected travel, duration and end error come from the TOML
files' own numbers, not from the report's code.
"""

import re
import tomllib

import numpy as np
import pytest

from planner.problems import PROBLEMS_DIR
from planner.record import read_record
from planner.report import build as report
from planner.report.motion import HEAD, motion_groups, plan_figures


def _copy(tmp_path, name: str, planners: list[str], extra: str = "") -> tuple:
    src = (PROBLEMS_DIR / f"{name}.toml").read_text()
    src = re.sub(r"^rw_planners = .*$", "rw_planners = []", src, flags=re.M)
    src = re.sub(r"^full_only = .*$", "full_only = []", src, flags=re.M)
    src = re.sub(r"^planners = .*$", f"planners = {planners!r}".replace("'", '"'), src, flags=re.M)
    src = re.sub(r"^default_planner = .*$", f'default_planner = "{planners[0]}"', src, flags=re.M)
    path = tmp_path / f"{name}.toml"
    path.write_text(src + extra)
    return path, tomllib.loads(src)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("motion")
    three, three_data = _copy(d, "ptp-3phase", ["rns-3phase", "joint-interp"])
    rl, rl_data = _copy(d, "ptp-reactionless", ["joint-interp"])
    out = d / "out"
    sections = report.run_report(out, progress=False, problems=[three, rl])
    return out, sections, three_data, rl_data


def _rows(text: str, title_start: str) -> list[list[str]]:
    block = text.split(title_start, 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in block.splitlines() if ln.startswith("| ")]
    assert lines[0].strip("| ").split(" | ") == list(HEAD)
    return [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines[1:]]


def test_same_motion_table_in_summary_and_html(built):
    out, sections, three, rl = built
    assert [[s.problem.name for s in g] for g in motion_groups(sections)] == [["ptp-3phase", "ptp-reactionless"]]
    rows = _rows((out / "summary.md").read_text(), "## The same motion q_i -> q_f")
    assert [(r[0], r[1]) for r in rows] == [
        ("ptp-3phase", "rns-3phase"),
        ("ptp-3phase", "joint-interp"),
        ("ptp-reactionless", "joint-interp"),
    ]
    # joint interpolation's travel is |q_f - q_i|_1 and it lasts the problem's duration (from the TOML)
    line_travel = np.radians(np.abs(np.subtract(three["params"]["q_f_deg"], three["params"]["q_i_deg"]))).sum()
    col = {h: i for i, h in enumerate(HEAD)}
    for r, duration in ((rows[1], sum(three["params"]["durations"])), (rows[2], rl["params"]["duration"])):
        assert float(r[col["joint travel [rad]"]]) == pytest.approx(line_travel, rel=1e-3)
        assert float(r[col["duration [s]"]]) == pytest.approx(duration, rel=1e-6)
        assert float(r[col["end error to q_f [rad]"]]) < 1e-9
    # the 3-phase plan folds the elbow and back: it travels further than the straight line
    assert float(rows[0][col["joint travel [rad]"]]) > 1.5 * line_travel
    html_text = (out / "index.html").read_text()
    assert "The same motion q_i -&gt; q_f: ptp-3phase, ptp-reactionless" in html_text


def test_peak_deviation_and_energy_are_the_records(built):
    out, sections, _, _ = built
    rows = _rows((out / "summary.md").read_text(), "## The same motion q_i -> q_f")
    col = {h: i for i, h in enumerate(HEAD)}
    recs = [read_record(out / "records" / f"{p}__{pl}.json") for p, pl in (r[:2] for r in rows)]
    for r, rec in zip(rows, recs):
        peak = max(abs(x) for x in rec["metrics"]["max_dev_deg"])
        assert float(r[col["peak dev [deg]"]]) == pytest.approx(peak, rel=1e-3, abs=1e-12)
        assert float(r[col["T_sum [J s]"]]) == pytest.approx(rec["metrics"]["T_sum"], rel=1e-3)


def test_plan_figures_follow_the_samples():
    """Travel is the sampled path length: a loop out and back counts twice; the end error is the last sample's."""
    t = np.linspace(0.0, 2.0, 5)
    q = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, -0.2], [0.5, 0.0], [0.0, 0.1]])
    fig = plan_figures({"t": t.tolist(), "q": q.tolist()}, (0.0, 0.0))
    assert fig == pytest.approx({"duration_s": 2.0, "joint_travel_rad": 2.0 + 0.4 + 0.1, "end_error_rad": 0.1})


def test_other_motions_are_not_grouped(tmp_path):
    class P:
        def __init__(self, name, q_f, robot="ets7-7dof"):
            self.name, self.robot = name, robot
            self.params = type("Params", (), {"q_i": (0.0, 0.0), "q_f": q_f})()

    class S:
        def __init__(self, problem):
            self.problem, self.runs = problem, []

    a, b, c, d = S(P("a", (1.0, 0.0))), S(P("b", (1.0, 1e-6))), S(P("c", (1.0, 0.0), "orbiter")), S(P("d", (1.0, 0.0)))
    assert [[s.problem.name for s in g] for g in motion_groups([a, b, c, d])] == [["a", "d"]]
