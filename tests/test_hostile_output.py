"""Hostile output places (audit of b804bfe, N1-N7): a manifest naming files outside its
directory, symlinks and FIFOs where a file is written, stale temporaries, empty
arguments, an earlier record lost to a failed plot, a planar arm's "singular" warning.

Every refusal is one stderr line and exit status 2 (or a PlannerError through the API);
nothing outside the output directory is touched.
"""

import json
import os
import re
import stat
import time

import pytest
from conftest import no_solve, one_line
from matplotlib.figure import Figure
from test_hostile import _cli, _copy, _fake_figures

from planner.errors import PlannerError
from planner.info import generic_rank
from planner.record import save_figure
from planner.report import build as report
from planner.report import figures as report_figures
from planner.report.files import RECORDS_MANIFEST, STALE_TMP_S, plain_names
from planner.view import scene as viewer

PROBLEM = "ptp-3phase"
PLANNER = "joint-interp"  # the cheapest planner with a trajectory (about a second)


def _small(tmp_path):
    """A copy of ptp-3phase with joint-interp as its only planner: a report of it takes seconds."""
    src = tmp_path / "src"
    src.mkdir(exist_ok=True)
    planners = 'planners = ["rns-3phase", "joint-interp", "inverse-jacobian", "transpose-jacobian", "nlp-3phase"]'
    path = _copy(src, PROBLEM, planners, f'planners = ["{PLANNER}"]\ndefault_planner = "{PLANNER}"')
    text = path.read_text().replace('default_planner = "rns-3phase"\n', "", 1)
    path.write_text(re.sub(r"^rw_planners = .*\n", "", text, flags=re.M))  # RW runs of the removed planners
    return path


def _victim(tmp_path, name):
    path = tmp_path / name
    path.write_text("mine")
    return path


def _link(path, target):
    path.unlink(missing_ok=True)
    path.symlink_to(target)


# ------------------------------------------------------------------ N1. manifests name plain files only


@pytest.mark.parametrize(
    "name, ok",
    [
        ("a.png", True),
        ("a b.png", True),
        ("/tmp/a.png", False),
        ("../a.png", False),
        ("sub/a.png", False),
        ("..", False),
        (".", False),
        (".png", False),
        ("a.json", False),
        ("a\0.png", False),
        (3, False),
    ],
)
def test_manifest_names_must_be_plain_file_names(name, ok):
    assert plain_names([name], ".png") == ([name] if ok else [])
    assert plain_names({"a.png": 1}, ".png") == [] and plain_names("a.png", ".png") == []


def test_report_never_deletes_what_a_manifest_names_outside_its_directory(tmp_path, monkeypatch):
    path = _small(tmp_path)
    out = tmp_path / "out"
    monkeypatch.setattr(report_figures, "plot_section", _fake_figures(["a.png"]))
    report.run_report(out, progress=False, problems=[path])
    absolute = _victim(tmp_path, "absolute.png")
    up = _victim(tmp_path, "up.png")
    record = _victim(tmp_path, "record.json")
    figures = out / "figures" / PROBLEM
    # a changed key: the figures are redrawn and the listed ones no longer drawn are pruned
    (figures / "manifest.json").write_text(json.dumps({"key": "old", "files": [str(absolute), "../../../up.png"]}))
    manifest = out / "records" / RECORDS_MANIFEST
    manifest.write_text(json.dumps({"records": [str(record), "../../record.json", ".."]}))
    report.run_report(out, progress=False, problems=[path])
    for p in (absolute, up, record):
        assert p.read_text() == "mine", f"{p} was deleted"
    assert (figures / "a.png").is_file()


def test_a_stopped_report_lists_the_records_it_wrote(tmp_path, monkeypatch):
    """SIGTERM or Ctrl-C after some runs: their records are in the manifest, so a later
    report that no longer has them removes them (unlisted, they stayed for ever)."""
    path = _small(tmp_path)
    out = tmp_path / "out"
    real = report.run_all

    def stopped(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "run_all", stopped)
    with pytest.raises(KeyboardInterrupt):
        report.run_report(out, progress=False, problems=[path])
    written = sorted(p.name for p in (out / "records").glob("*.json"))
    assert written, "the run wrote no record"
    listed = json.loads((out / "records" / RECORDS_MANIFEST).read_text())["records"]
    assert listed == written


# ------------------------------------------------------------------ N2. a failed plot keeps the earlier record


def test_failed_plot_keeps_the_earlier_record(capsys, tmp_path):
    out = _victim(tmp_path, "rec.json")
    plot = "/proc/planner-test/figs"  # passes the up-front checks as root; mkdir fails
    code, _, err = _cli(capsys, "solve", PROBLEM, "--planner", PLANNER, "--out", str(out), "--plot", plot, "--quiet")
    one_line(code, err, plot)
    assert out.read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.json"]  # no temporary either


def test_plot_below_a_file_is_refused_before_solving(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    _victim(tmp_path, "f")
    code, _, err = _cli(capsys, "solve", PROBLEM, "--plot", str(tmp_path / "f" / "figs"), "--quiet")
    one_line(code, err, "--plot", "not a directory")


def test_failed_record_write_removes_its_figures(capsys, tmp_path, monkeypatch):
    def fail(record, path, what="--out"):
        raise PlannerError(f"{what} {path}: cannot write: No space left on device")

    monkeypatch.setattr("planner.cli.write_record", fail)
    figs = tmp_path / "figs"
    out = tmp_path / "rec.json"
    code, _, err = _cli(capsys, "solve", PROBLEM, "--planner", PLANNER, "--out", str(out), "--plot", str(figs))
    one_line(code, err, "No space left")
    assert not out.exists() and not (figs.exists() and list(figs.iterdir()))


# ------------------------------------------------------------------ N3. report outputs never write through a link


@pytest.mark.parametrize("name", ["index.html", "summary.md"])
def test_report_refuses_a_symlinked_page_before_any_work(tmp_path, monkeypatch, name):
    no_solve(monkeypatch)
    out = tmp_path / "out"
    out.mkdir()
    target = _victim(tmp_path, "target")
    _link(out / name, target)
    with pytest.raises(PlannerError, match="is a symlink") as info:
        report.run_report(out, progress=False, problems=[_small(tmp_path)])
    assert str(out / name) in str(info.value) and "\n" not in str(info.value)
    assert target.read_text() == "mine" and (out / name).is_symlink()


def test_report_refuses_a_symlinked_directory(tmp_path, monkeypatch):
    no_solve(monkeypatch)
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "figures" / PROBLEM).symlink_to(elsewhere)
    with pytest.raises(PlannerError, match="is a symlink; expected a directory"):
        report.run_report(out, progress=False, problems=[_small(tmp_path)])
    assert not list(elsewhere.iterdir())


def test_report_never_writes_through_a_symlinked_view_key_or_figure(tmp_path):
    path = _small(tmp_path)
    out = tmp_path / "out"
    report.run_report(out, progress=False, problems=[path])
    figures = out / "figures" / PROBLEM
    png = sorted(figures.glob("*.png"))[0]
    links = {
        out / "views" / f".{PROBLEM}.key": _victim(tmp_path, "key"),
        out / "views" / f"{PROBLEM}.html": _victim(tmp_path, "view"),
        png: _victim(tmp_path, "png"),
    }
    for link, target in links.items():
        _link(link, target)
    (figures / "manifest.json").unlink()  # the figures are redrawn
    with pytest.raises(PlannerError, match=r"failed: ptp-3phase \(figures\), ptp-3phase \(3D view\)"):
        report.run_report(out, progress=False, problems=[path])
    for link, target in links.items():
        assert target.read_text() == "mine", f"{link} was written through"
    html = (out / "index.html").read_text()
    assert f"{png}: is a symlink" in html  # the note names the refused file
    for link in links:
        link.unlink(missing_ok=True)  # a failed view removes its key
    report.run_report(out, progress=False, problems=[path])  # once the links are gone, all is drawn again
    assert png.is_file() and not png.is_symlink() and (out / "views" / f"{PROBLEM}.html").is_file()


def test_solve_plot_never_writes_through_a_symlinked_figure(capsys, tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir()
    target = _victim(tmp_path, "target")
    link = figs / f"{PROBLEM}_{PLANNER}_joints.png"
    link.symlink_to(target)
    code, _, err = _cli(capsys, "solve", PROBLEM, "--planner", PLANNER, "--plot", str(figs), "--quiet")
    one_line(code, err, str(link), "symlink")
    assert target.read_text() == "mine" and link.is_symlink()


def test_save_figure_is_atomic(tmp_path):
    fig = Figure()
    fig.add_subplot().plot([0, 1])
    path = save_figure(fig, tmp_path / "a.png")
    assert path.read_bytes().startswith(b"\x89PNG") and stat.S_IMODE(path.stat().st_mode) == 0o666 & ~_umask()

    def broken(*args, **kwargs):
        raise ValueError("no renderer")

    fig.savefig = broken
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "b.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# ------------------------------------------------------------------ N4. animate --out checked up front


@pytest.mark.parametrize("kind", ["symlink", "fifo"])
def test_animate_never_replaces_a_special_file(capsys, tmp_path, monkeypatch, kind):
    no_solve(monkeypatch)
    target = _victim(tmp_path, "target")
    out = tmp_path / "view.html"
    if kind == "symlink":
        out.symlink_to(target)
    else:
        os.mkfifo(out)
    code, _, err = _cli(capsys, "animate", PROBLEM, "--out", str(out), "--quiet")
    one_line(code, err, f"--out {out}: is ")
    assert target.read_text() == "mine"
    assert out.is_symlink() or stat.S_ISFIFO(os.lstat(out).st_mode)


def test_animate_below_a_file_is_refused_before_solving(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    _victim(tmp_path, "f")
    code, _, err = _cli(capsys, "animate", PROBLEM, "--out", str(tmp_path / "f" / "x.html"), "--quiet")
    one_line(code, err, "--out", "is not a directory")


def test_write_view_refuses_a_symlink(tmp_path, ets7):
    target = _victim(tmp_path, "target")
    (tmp_path / "v.html").symlink_to(target)
    with pytest.raises(PlannerError, match="is a symlink"):
        viewer.write_view([{"planner": "x"}], ets7, tmp_path / "v.html")
    assert target.read_text() == "mine"


# ------------------------------------------------------------------ N5. stale temporaries in every report directory


def test_report_removes_stale_temporaries_in_every_directory_it_writes(tmp_path, monkeypatch):
    out = tmp_path / "out"
    views, figures = out / "views", out / "figures" / PROBLEM
    stale = [
        out / ".index.html.k3j2h1g0.tmp",
        out / ".summary.md.a1b2c3d4.tmp",
        out / "records" / f".{PROBLEM}__{PLANNER}.json.x1y2z3w4.tmp",
        views / f".{PROBLEM}.html.q1w2e3r4.tmp",
        views / f"..{PROBLEM}.key.t5y6u7i8.tmp",
        figures / ".a.png.o9p8i7u6.tmp",
        figures / ".manifest.json.l1k2j3h4.tmp",
    ]
    fresh = views / f".{PROBLEM}.html.fresh123.tmp"
    others = [out / ".notes.tmp", views / "draft.tmp", figures / ".a.txt.abcdefgh.tmp"]
    old = time.time() - 2 * STALE_TMP_S
    for p in [*stale, fresh, *others]:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("<")
    target = _victim(tmp_path, "target")
    link = views / f".{PROBLEM}.html.link1234.tmp"
    link.symlink_to(target)
    for p in [*stale, *others, target]:
        os.utime(p, (old, old))
    monkeypatch.setattr(report_figures, "plot_section", _fake_figures(["a.png"]))
    report.run_report(out, progress=False, problems=[_small(tmp_path)])
    left = [p for p in stale if p.exists()]
    assert not left, f"stale temporaries left: {left}"
    assert fresh.exists() and all(p.exists() for p in others)
    assert link.is_symlink() and target.read_text() == "mine"


# ------------------------------------------------------------------ N6. empty arguments


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["solve", PROBLEM, "--out", ""], "--out: expected a file path, got ''"),
        (["solve", PROBLEM, "--planner", ""], "--planner: expected a planner name, got ''"),
        (["solve", PROBLEM, "--plot", ""], "--plot: expected a directory, got ''"),
        (["compare", PROBLEM, "--plot", ""], "--plot: expected a directory, got ''"),
        (["animate", PROBLEM, "--planner", "", "--out", "x.html"], "--planner: expected a planner name"),
        (["report", "--out", ""], "--out: expected a directory, got ''"),
        (["suite", "ptp-random", "--out", ""], "--out: expected a directory, got ''"),
        (["suite", "ptp-random", "--planner", ""], "--planner: expected a planner name"),
        (["info", ""], "robot: expected a robot name or URDF path, got ''"),
        (["solve", ""], "problem: expected a problem name or TOML path, got ''"),
    ],
)
def test_empty_argument_is_refused(capsys, tmp_path, monkeypatch, argv, needle):
    no_solve(monkeypatch)

    def boom(*args, **kwargs):
        raise AssertionError("the command ran although an argument is empty")

    monkeypatch.setattr("planner.cli.run_report", boom)
    monkeypatch.setattr("planner.suite.run_suite", boom)
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli(capsys, *argv, "--quiet") if argv[0] != "info" else _cli(capsys, *argv)
    one_line(code, err, needle)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ N7. singular: below the generic rank


def test_planar_arm_is_not_singular_everywhere(capsys, planar, ets7):
    for argv in (["info", "planar-2dof"], ["info", "planar-2dof", "--q-deg", "0", "0"]):
        code, out, err = _cli(capsys, *argv)
        assert code == 0 and "warning" not in err, err
        assert "RNS dim      1 (arm)" in out
    code, _, err = _cli(capsys, "info", "--q-deg", *["0"] * 7)
    assert code == 0 and "M~_wm is singular" in err and "generic n - 3" in err
    assert generic_rank(planar) == 1 and generic_rank(ets7) == 3
