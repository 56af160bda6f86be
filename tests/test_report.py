"""planner report: cache, tables, paper column, reduced sweeps, and the HTML checked in headless Chromium.

The report runs on copies of the two cheapest named problems (by the reference's solve
times), one with a trajectory and, where one exists, one analysis, so the test stays
well under a minute while every part of the pipeline runs for real.
"""

import html
import os
import re
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.model.validity import verdict
from planner.options import Options
from planner.problems import list_problems, load_problem
from planner.record import read_record
from planner.report import build as report
from planner.report import grid, paper
from planner.report import pool as report_pool
from planner.report.cache import cache_key, input_files, source_hash
from planner.report.reference import load_entries
from planner.report.render import section_notes
from planner.report.rows import claim_rows, figure_caption, main_rows
from planner.report.sections import Run, Section, _with_free_floating_plan, plan_sections
from planner.report.tables import RESIDUAL_NOTE, ROTATION_NOTE, cell
from planner.solving import solve

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
# run after the load event: mark every image as loaded (decoded, naturalWidth > 0) or broken
_CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  for (const img of document.images) {
    img.setAttribute('data-check', img.complete && img.naturalWidth > 0 ? 'ok' : 'broken');
  }
  document.body.setAttribute('data-checked', String(document.images.length));
});
</script>"""


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs))


def images_of(html_text: str) -> list[dict]:
    parser = _Images()
    parser.feed(html_text)
    return parser.images


def browser_image_check(index: Path, tmp: Path) -> list[tuple[str, str]]:
    """Render ``index`` in headless Chromium; (src, 'ok' | 'broken') per image, in page order.

    A sibling copy of the page gets a script that marks each image after the load event
    (so relative image paths resolve exactly as in the report); ``--dump-dom`` returns the
    marked DOM.
    """
    if not CHROMIUM.is_file():
        msg = f"{CHROMIUM} not found: install Debian's chromium (apt-get install -y chromium)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(msg)
        pytest.skip(msg)
    page = index.with_name(f".check-{index.name}")
    page.write_text(index.read_text().replace("</body>", _CHECK_SCRIPT + "</body>"))
    try:
        out = subprocess.run(
            [
                str(CHROMIUM),
                *CHROMIUM_FLAGS,
                f"--user-data-dir={tmp / 'chromium-profile'}",
                "--virtual-time-budget=10000",
                "--dump-dom",
                page.resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        page.unlink()
    assert out.returncode == 0, f"chromium failed ({out.returncode}): {out.stderr[-2000:]}"
    checked = re.search(r'data-checked="(\d+)"', out.stdout)
    assert checked, f"the check script did not run; DOM starts: {out.stdout[:500]}"
    marks = [(img.get("src", ""), img.get("data-check", "unmarked")) for img in images_of(out.stdout)]
    assert len(marks) == int(checked.group(1))
    return marks


# ---------------------------------------------------------------- fixtures


def _cheapest_problems() -> list[str]:
    """The cheapest problem with a trajectory and the cheapest analysis problem (by reference solve times)."""
    cost, moving = {}, {}
    for e in load_entries():
        if e.variant:
            continue
        cost[e.problem] = cost.get(e.problem, 0.0) + e.solve_time_s + (1e9 if e.slow else 0.0)
        moving[e.problem] = moving.get(e.problem, False) or any(v.path == "metrics.T_sum" for v in e.values)
    names = set(list_problems())
    complete = {p for p in cost if p in names and set(load_problem(p).planners) <= _planners_with_entries(p)}
    if not complete:
        pytest.fail("results/reference/ holds no entries for the named problems: run `planner reference update`")
    pick = []
    for want in (True, False):
        group = sorted((p for p in complete if moving[p] == want and cost[p] < 1e9), key=cost.get)
        pick += group[:1]
    return pick


def _planners_with_entries(problem: str) -> set[str]:
    return {e.planner for e in load_entries() if e.problem == problem}


@pytest.fixture(scope="module")
def copied(tmp_path_factory):
    """Copies of the chosen problem files (editable without touching problems/)."""
    d = tmp_path_factory.mktemp("problems")
    paths = []
    for name in _cheapest_problems():
        src = load_problem(name).path
        dst = d / src.name
        shutil.copy(src, dst)
        paths.append(dst)
    return paths


@pytest.fixture(scope="module")
def built(copied, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    start = time.perf_counter()
    sections = report.run_report(out, full=False, progress=False, problems=copied)
    return out, sections, time.perf_counter() - start


# ---------------------------------------------------------------- tests


def test_report_files(built, copied):
    out, sections, _ = built
    assert (out / "index.html").is_file() and (out / "summary.md").is_file()
    for s in sections:
        for run in s.runs:
            assert run.error is None, f"{s.problem.name}/{run.planner}: {run.error}"
            assert (out / "records" / f"{s.problem.name}__{run.planner}.json").is_file()
        assert s.figures, f"{s.problem.name}: no figures"
        assert all(f.suffix == ".png" and f.stat().st_size > 0 for f in s.figures)
    html_text = (out / "index.html").read_text()
    for s in sections:
        assert f"id='{s.problem.name}'" in html_text
    # each comparison table says what its rotation angle and residual columns are
    for note in (ROTATION_NOTE, RESIDUAL_NOTE):
        assert html_text.count(html.escape(note)) == len(sections)
    srcs = [img["src"] for img in images_of(html_text)]
    assert len(srcs) == sum(len(s.figures) for s in sections)


def test_every_record_has_validity_shown_in_tables_and_captions(built):
    """Each record of the report carries a validity block; the tables and every caption say it."""
    out, sections, _ = built
    html_text = (out / "index.html").read_text()
    for s in sections:
        for run in s.runs:
            block = read_record(out / "records" / f"{s.problem.name}__{run.planner}.json")["validity"]
            assert "valid" in block and "violations" in block
            if block["valid"] is not None:
                assert {"min_clearance_m", "clearance_pair", "max_torque_ratio"} <= set(block)
        head, rows = main_rows(s)
        col = head.index("valid")
        assert [r[col] for r in rows] == [verdict(run.record["validity"]) for run in s.runs]
        for fig in s.figures:
            caption = figure_caption(s, fig)
            if any(run.record["validity"]["valid"] is not None for run in s.runs):
                assert "plans:" in caption and html.escape(caption) in html_text


def test_summary_columns(built):
    out, sections, _ = built
    text = (out / "summary.md").read_text()
    for s in sections:
        assert f"## {s.problem.name}" in text
        block = text.split(f"## {s.problem.name}")[1].split("\n## ")[0]
        head = next(line for line in block.splitlines() if line.startswith("| planner"))
        for col in ("max dev r/p/y [deg]", "final dev r/p/y [deg]", "T_sum", "T_max", "solve time [s]", "paper"):
            assert col in head, f"{s.problem.name}: column '{col}' missing in {head}"
        rows = [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| planner")]
        table_rows = [r for r in rows if r.split("|")[1].strip().split(" ")[0] in s.problem.planners]
        assert [r.split("|")[1].strip() for r in table_rows] == list(s.problem.planners)


def test_second_run_is_cached_and_fast(built, copied, capsys):
    out, sections, _ = built
    before = {p: p.stat().st_mtime_ns for p in (out / "records").glob("*.json")}
    figs = {p: p.stat().st_mtime_ns for p in (out / "figures").rglob("*.png")}
    start = time.perf_counter()
    again = report.run_report(out, full=False, progress=True, problems=copied)
    wall = time.perf_counter() - start
    err = capsys.readouterr().err
    assert all(r.cached for s in again for r in s.runs)
    assert {p: p.stat().st_mtime_ns for p in (out / "records").glob("*.json")} == before
    assert {p: p.stat().st_mtime_ns for p in (out / "figures").rglob("*.png")} == figs
    assert wall < 5.0, f"cached report took {wall:.1f} s"
    total = sum(len(s.runs) for s in again)
    assert f"[{total}/{total}]" in err and "cached" in err


def test_changed_problem_file_reruns_only_that_problem(built, copied, tmp_path):
    out, _, _ = built
    local = tmp_path / "out"
    shutil.copytree(out, local)
    edited = copied[0]
    text = edited.read_text()
    try:
        # a comment is enough: the cache keys the file's bytes, not its meaning
        edited.write_text(text + "\n# edited\n")
        sections = report.run_report(local, full=False, progress=False, problems=copied)
    finally:
        edited.write_text(text)
    for s in sections:
        rerun = [not r.cached for r in s.runs]
        assert all(rerun) if s.problem.path == edited else not any(rerun), s.problem.name


def test_failed_run_is_reported_and_raised(copied, tmp_path):
    """A run that fails (here: its robot URDF does not parse) is a table row; the report is written, then raises."""

    src = copied[0]
    (tmp_path / "broken.urdf").write_text("<robot name='broken'><link")
    dst = tmp_path / src.name
    dst.write_text(re.sub(r"(?m)^robot\s*=.*$", 'robot = "broken.urdf"', src.read_text()))
    name = load_problem(dst).name
    with pytest.raises(PlannerError, match=f"failed: {name}/"):
        report.run_report(tmp_path / "out", full=False, progress=False, problems=[dst])
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert summary.count("error: PlannerError") == len(load_problem(dst).planners)
    assert (tmp_path / "out" / "index.html").is_file()
    assert not list((tmp_path / "out" / "records").glob("*.json"))


def test_images_load_in_chromium(built, tmp_path):
    out, sections, _ = built
    marks = browser_image_check(out / "index.html", tmp_path)
    assert len(marks) == sum(len(s.figures) for s in sections) > 0
    broken = [src for src, state in marks if state != "ok"]
    assert not broken, f"images that did not load in Chromium: {broken}"


def test_chromium_check_detects_a_missing_image(built, tmp_path):
    out, _, _ = built
    local = tmp_path / "out"
    shutil.copytree(out, local)
    victim = next((local / "figures").rglob("*.png"))
    victim.unlink()
    marks = browser_image_check(local / "index.html", tmp_path)
    broken = [src for src, state in marks if state != "ok"]
    assert broken == [victim.relative_to(local).as_posix()]


def test_reduced_sweep_is_announced():
    big = [load_problem(n) for n in list_problems() if grid.reduced_grid(load_problem(n)) is not None]
    for prob in big:
        assert grid.sweep_points(prob) > grid.FULL_POINTS_LIMIT
        assert grid.run_options(prob, full=False, progress=False).grid == grid.REDUCED_GRID
        assert grid.run_options(prob, full=True, progress=False).grid is None
        note = section_notes(Section(prob), full=False)[0]
        assert "reduced grid" in note and f"{grid.REDUCED_GRID} points per joint" in note
        assert not section_notes(Section(prob), full=True)


def test_cache_key_changes_with_inputs(copied):

    prob = load_problem(copied[0])
    code = source_hash()
    key = cache_key(prob, prob.default_planner, Options(), code)
    assert key == cache_key(prob, prob.default_planner, Options(progress=True), code)
    assert key != cache_key(prob, prob.default_planner, Options(wheels=True), code)
    assert key != cache_key(prob, prob.default_planner, Options(), code + "x")
    other = [p for p in prob.planners if p != prob.default_planner]
    if other:
        assert key != cache_key(prob, other[0], Options(), code)


def test_input_files_follow_references(copied, tmp_path):
    """A string value naming another problem or robot makes its file part of the cache key."""
    src = load_problem(copied[0]).path
    other = next(n for n in list_problems() if n != load_problem(src).name)
    text = re.sub(r"(?m)^description\s*=.*$", f'description = "{other}"', src.read_text())
    dst = tmp_path / src.name
    dst.write_text(text)
    files = input_files(load_problem(dst))
    assert load_problem(other).path.resolve() in files
    assert dst.resolve() in files


def test_paper_column_and_claims():
    """The paper's numbers go in their own column; cross-planner claims are computed from our records."""
    for name in {v.problem for v in paper.PAPER} & set(list_problems()):
        prob = load_problem(name)
        vals = paper.paper_values(name)
        for v in vals:
            assert (v.planner or prob.default_planner) in prob.planners, f"{name}: {v}"
            assert all(p in prob.planners for p in v.versus), f"{name}: {v}"
        # records with chosen numbers: the claims table must combine them as the paper does
        recs = {p: {"metrics": {"max_dev_deg": [1.0 + i, 2.0 + i, 3.0 + i]}} for i, p in enumerate(prob.planners)}
        section = Section(prob, [Run(prob, p, record=r) for p, r in recs.items()])
        head, rows = claim_rows(section)
        assert head[:3] == ["paper's statement", "source", "paper"]
        for v, row in zip(vals, rows):
            assert row[2] == v.display()
            ours = v.ours(recs, prob.default_planner)
            assert row[3].split(" ")[0] == cell(ours)
        _, main = main_rows(section)
        for v in vals:
            row = next(r for r in main if r[0] == (v.planner or prob.default_planner))
            assert v.display() in row[-1]


def test_paper_value_arithmetic():
    v = paper.PaperValue("p", "a", "max_dev_deg[1]", 0.285, "=", "x", "", "s", versus=("b",), combine="reduction")
    recs = {"a": {"metrics": {"max_dev_deg": [0, 5.48, 0]}}, "b": {"metrics": {"max_dev_deg": [0, 7.66, 0]}}}
    assert v.ours(recs, "a") == pytest.approx(1 - 5.48 / 7.66)
    assert v.holds(v.ours(recs, "a"))
    w = paper.PaperValue("p", "a", "max_dev_deg[0]", 0.5, "<=", "x", "", "s", versus=("b", "c"), combine="ratio")
    recs = {p: {"metrics": {"max_dev_deg": [r, 0, 0]}} for p, r in (("a", 1.0), ("b", 4.0), ("c", 1.5))}
    assert w.ours(recs, "a") == pytest.approx(1 / 1.5)  # the weakest case decides
    assert w.holds(w.ours(recs, "a")) is False
    assert w.ours({"a": recs["a"]}, "a") is None
    assert paper.metric_value({"metrics": {"x": None}}, "x") is None
    assert paper.metric_value({"solver": {"cost": 2}}, "solver.cost") == 2.0


def test_rw_planners_run_beside_the_free_floating_ones(tmp_path):
    """A problem's ``rw_planners`` run a second time in RW mode: their own rows (``+ wheels``,
    mode rw) and records, and the figures and the paper's numbers keep the free-floating plans."""
    src = load_problem("deploy-full").path
    dst = tmp_path / src.name
    text = src.read_text()
    assert "\nplanners = " in text
    dst.write_text(text.replace("\nplanners = ", '\nrw_planners = ["rns-deploy"]\nplanners = ', 1))
    out = tmp_path / "out"
    (section,) = report.run_report(out, full=False, progress=False, problems=[dst])
    assert [r.label for r in section.runs] == ["rns-deploy", "rns-deploy + wheels"]
    free, rw = (read_record(out / "records" / f"deploy-full__{stem}.json") for stem in ("rns-deploy", "rns-deploy__rw"))
    assert free["mode"] == "free-floating" and rw["mode"] == "rw"
    assert section.records() == {"rns-deploy": section.runs[0].record}
    head, rows = main_rows(section)
    mode = head.index("mode")
    assert [(row[0], row[mode]) for row in rows] == [("rns-deploy", "free-floating"), ("rns-deploy + wheels", "rw")]
    assert "rns-deploy + wheels" in (out / "summary.md").read_text()
    # the figures draw the free-floating plan only, and their captions say so
    assert section.figures
    for fig in section.figures:
        caption = figure_caption(section, fig)
        assert "rns-deploy valid" in caption and "wheels" not in caption


def test_rw_planners_must_take_the_wheels(tmp_path):
    src = load_problem("ptp-3phase").path.read_text()
    path = tmp_path / "p.toml"
    path.write_text(src.replace('rw_planners = ["rns-3phase"', 'rw_planners = ["bogus", "rns-3phase"', 1))
    with pytest.raises(PlannerError, match=r"p\.toml\.rw_planners\[0\]: 'bogus' is not listed in planners"):
        load_problem(path)


def test_pool_solves_in_worker_processes_like_this_one():
    """Two runs on two spawned workers give the records a solve in this process gives; a
    failure comes back as its one line, not as an exception."""

    jobs = [
        (str(load_problem("ptp-3phase").path), "joint-interp", Options()),
        (str(load_problem("deploy-full").path), "rns-deploy", Options()),
        (str(load_problem("deploy-full").path), "joint-interp", Options()),
    ]
    got = {}
    report_pool.solve_all(jobs, [1.0, 2.0, 0.0], lambda k, outcome: got.setdefault(k, outcome))
    assert sorted(got) == [0, 1, 2]
    for k in (0, 1):
        ref = solve(load_problem(jobs[k][0]), jobs[k][1])
        assert got[k].error is None and np.array_equal(got[k].record["q"], ref["q"])
    assert got[2].record is None and got[2].error.startswith("PlannerError: planner 'joint-interp' does not apply")
    assert report_pool.worker_count(1) == 1 and report_pool.worker_count(10) <= report_pool.MAX_WORKERS


def test_full_only_planners_run_with_full_only_and_are_said_to_be_left_out():
    """ptp-reactionless's nlp-reactionless (a solve of tens of minutes) is not run by the
    default report: its section and the report's header say so and how to get it; --full
    runs it."""
    prob = load_problem("ptp-reactionless")
    assert prob.full_only == ("nlp-reactionless",)
    (quick,) = plan_sections([prob], full=False)
    assert [r.planner for r in quick.runs] == ["joint-interp"]
    assert "nlp-reactionless" in quick.notes[0] and "planner report --full" in quick.notes[0]
    assert any("ptp-reactionless/nlp-reactionless" in line for line in report.left_out([prob], False))
    (full,) = plan_sections([prob], full=True)
    assert [r.planner for r in full.runs] == ["nlp-reactionless", "joint-interp"] and not full.notes
    assert report.left_out([prob], True) == []


def test_full_only_must_name_the_problems_planners(tmp_path):
    src = load_problem("ptp-reactionless").path.read_text()
    path = tmp_path / "p.toml"
    path.write_text(src.replace('full_only = ["nlp-reactionless"]', 'full_only = ["rns-3phase"]', 1))
    with pytest.raises(PlannerError, match=r"p\.toml\.full_only\[0\]: 'rns-3phase' is not listed in planners"):
        load_problem(path)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_job_that_waits_starts_after_its_prerequisite_as_prepared_from_its_outcome(monkeypatch, workers):
    """``waits``: job 1 (the most expensive, so first without the wait) starts once job 0 has
    ended, as ``prepare`` makes it from job 0's outcome; on one worker and on two."""
    monkeypatch.setattr(report_pool, "worker_count", lambda jobs: workers)
    ptp, deploy = (str(load_problem(name).path) for name in ("ptp-3phase", "deploy-full"))
    jobs = [(ptp, "joint-interp", Options()), (deploy, "no-such-planner", Options())]
    seen, order = {}, []

    def prepare(outcome):
        seen["prerequisite"] = outcome
        return deploy, "rns-deploy", Options()

    report_pool.solve_all(jobs, [0.0, 99.0], lambda k, outcome: order.append((k, outcome)), waits={1: (0, prepare)})
    assert [k for k, _ in order] == [0, 1]
    assert seen["prerequisite"].record["planner"] == "joint-interp"
    assert order[1][1].error is None and order[1][1].record["planner"] == "rns-deploy"
    assert jobs[1][1] == "no-such-planner"  # the caller's list is not changed
    # a wait that could never run is refused before any job starts
    for waits in ({1: (5, prepare)}, {0: (1, prepare), 1: (0, prepare)}, {1: (1, prepare)}):
        with pytest.raises(ValueError, match="solve_all: job"):
            report_pool.solve_all(jobs, [0.0, 0.0], lambda k, outcome: pytest.fail("ran"), waits=waits)


def test_an_rw_nlp_run_of_the_report_starts_from_its_free_floating_run():
    """The report's RW run of an NLP planner gets the free-floating run's record: at once when
    that run is cached; else it waits for that run and gets its record, or runs as it was
    when that run failed; the record's cache key is the run's without it."""
    prob = load_problem("ptp-3phase")
    free, rw = Run(prob, "nlp-3phase"), Run(prob, "nlp-3phase", wheels=True)
    section = Section(prob, [free, rw])
    job = (str(prob.path), "nlp-3phase", Options(wheels=True))
    free.record = {"planner": "nlp-3phase", "q": [[0.0]]}
    waits = {}
    path, planner, options = _with_free_floating_plan(section, rw, job, [], waits, 3)
    assert options.free_floating_plan is free.record and not waits and (path, planner) == job[:2]
    free.record = None
    pending = [(1, section, Run(prob, "rns-3phase"), None, ""), (2, section, free, None, "")]
    assert _with_free_floating_plan(section, rw, job, pending, waits, 3) == job
    prerequisite, prepare = waits[3]
    assert prerequisite == 1 and prepare(None) == job  # the free-floating run failed: as it was
    free.record = {"planner": "nlp-3phase"}
    assert prepare(None)[2].free_floating_plan is free.record
