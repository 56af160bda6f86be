"""Hostile input found by a hostile CLI test (2026-12-22): each case is one stderr line and
exit status 2 before any expensive work, or a refusal that names the file and the key.

The CLI runs in-process (``planner.cli.main``) except for the signal test; see
tests/test_hostile.py for the earlier cases.
"""

import dataclasses
import os
import re
import signal
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import distributed
import numpy as np
import pytest
from conftest import CHAIN_SCRIPT, no_solve, one_line

from planner import ipopt_options, problems
from planner.analysis.sweep import dask_client
from planner.cli import main
from planner.errors import CacheError, PlannerError
from planner.model import cache, codegen, trajectory, urdf_parse
from planner.model.paths import ROBOTS_DIR
from planner.model.robot import load_robot
from planner.model.urdf_check import check_mimic
from planner.options import Options
from planner.problems import PROBLEMS_DIR, load_problem, named_file
from planner.report import reference_update
from planner.solving import solve
from planner.suite import SUITES_DIR, load_suite
from planner.terminate import TERMINATED_STATUS

REPO = Path(__file__).resolve().parents[1]
HUGE = "1" + "0" * 400  # a TOML integer beyond a double's range


def _one_line(capsys, code, *needles):
    return one_line(code, capsys.readouterr().err, *needles)


def _copy(src: Path, dst: Path, old: str, new: str) -> Path:
    text = src.read_text()
    assert old in text, f"{old!r} not in {src}"
    dst.write_text(text.replace(old, new, 1))
    return dst


def _small_suite(tmp_path, extra: tuple[str, str] = ("", "")) -> Path:
    """ptp-random with one case (and ``extra``'s replacement), written to tmp_path."""
    path = _copy(SUITES_DIR / "ptp-random.toml", tmp_path / "small.toml", "cases = 24", "cases = 1")
    if extra[0]:
        _copy(path, path, *extra)
    return path


# ------------------------------------------------------------------ numbers and nesting


@pytest.mark.parametrize("key", ["ij_gain", "fold_angle_deg"])
def test_a_number_beyond_a_double_names_the_key(tmp_path, key):
    line = {"ij_gain": "ij_gain = 1.0 ", "fold_angle_deg": "fold_angle_deg = -180.0 "}[key]
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", line, f"{key} = {HUGE} ")
    with pytest.raises(PlannerError, match=rf"^{path}\.params\.{key}: a number beyond") as info:
        load_problem(path)
    assert "\n" not in str(info.value)


def test_an_integer_beyond_64_bits_is_refused(tmp_path):
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "max_iter = 1000 ", f"max_iter = {HUGE} ")
    with pytest.raises(PlannerError, match=rf"^{path}\.nlp\.ipopt\.max_iter: expected an integer within"):
        load_problem(path)


def test_deeply_nested_arrays_are_one_line(tmp_path, capsys):
    deep = "[" * 5000 + "1" + "]" * 5000
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "ij_gain = 1.0 ", f"ij_gain = {deep} ")
    _one_line(capsys, main(["solve", str(path), "--planner", "joint-interp"]), str(path), "nested too deep")


def test_a_negative_suite_seed_names_the_key(tmp_path):
    path = _small_suite(tmp_path, ("seed = 20261217", "seed = -1"))
    with pytest.raises(PlannerError, match=rf"^{path}\.generate\.seed: -1 out of range \(expected >= 0\)"):
        load_suite(path)


def test_an_unknown_suite_base_names_the_suite_file(tmp_path):
    path = _small_suite(tmp_path, ('base = "ptp-3phase"', 'base = "nope"'))
    with pytest.raises(PlannerError, match=rf"^{path}\.base: unknown problem 'nope'"):
        load_suite(path)


# ------------------------------------------------------------------ IPOPT's linear solver


def test_only_linear_solvers_this_ipopt_can_use_are_accepted(capsys, monkeypatch, tmp_path):
    usable = ipopt_options.linear_solvers()
    assert "mumps" in usable  # compiled into CasADi's IPOPT
    assert ipopt_options.check_option("linear_solver", "mumps", "--ipopt") == "mumps"
    missing = [s for s in ("wsmp", "pardiso", *ipopt_options._HSL_SOLVERS) if s not in usable]
    no_solve(monkeypatch)
    for name in missing:  # refused up front: IPOPT would fail after the NLP's build, or crash (ma97)
        code = main(["solve", "ptp-3phase", "--planner", "nlp-3phase", "--ipopt", f"linear_solver={name}"])
        _one_line(capsys, code, f"linear_solver = '{name}'", "mumps")
    if missing:
        line = 'linear_solver = "mumps"'
        path = _copy(
            PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "max_iter = 1000", f"{line}\nmax_iter = 1000"
        )
        _copy(path, path, line, f'linear_solver = "{missing[0]}"')
        with pytest.raises(PlannerError, match=rf"^{path}\.nlp\.ipopt: linear_solver = '{missing[0]}'"):
            load_problem(path)


# ------------------------------------------------------------------ reference update --only


def test_reference_only_refuses_no_entry_and_a_typo(capsys, monkeypatch, tmp_path):
    def boom(*args, **kwargs):
        raise AssertionError("a reference run started")

    monkeypatch.setattr(reference_update, "warm_solve", boom)
    with pytest.raises(SystemExit) as info:  # argparse: at least one entry
        main(["reference", "update", "--only"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and len(err.strip().splitlines()) == 1 and "--only" in err
    code = main(["reference", "update", "--only", "ptp-3phase/joint-interp", "ptp-3phase/typo-planner"])
    _one_line(capsys, code, "ptp-3phase/typo-planner", "matches no")


# ------------------------------------------------------------------ names and output paths


@pytest.mark.parametrize("name", ["../problems/ptp-3phase", "problems/ptp-3phase", "..", "x/../ptp-3phase"])
def test_names_are_plain_names(capsys, monkeypatch, name):
    no_solve(monkeypatch)
    _one_line(
        capsys, main(["solve", name, "--planner", "joint-interp"]), f"problem '{name}'", "expected a problem name"
    )
    _one_line(capsys, main(["suite", name]), f"suite '{name}'", "expected a suite name")


def test_a_directory_named_toml_is_no_known_problem(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    (tmp_path / "real.toml").write_text("")
    with pytest.raises(PlannerError) as info:
        named_file("nope", tmp_path, "problem")
    assert "known problems: real" in str(info.value) and "dir" not in str(info.value).split("known problems:")[1]
    with pytest.raises(PlannerError, match=r"dir\.toml: not a regular file; expected a problem TOML file"):
        named_file(tmp_path / "dir.toml", tmp_path, "problem")  # it said 'problem file not found'


def test_an_upper_case_toml_suffix_is_a_path(tmp_path):
    """UP.TOML was taken as a problem name: 'unknown problem'."""
    (tmp_path / "UP.TOML").write_text("")
    assert named_file(tmp_path / "UP.TOML", tmp_path, "problem") == tmp_path / "UP.TOML"


def test_suite_output_goes_under_the_suite_name(capsys, tmp_path, monkeypatch):
    path = _small_suite(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["suite", str(path), "--planner", "joint-interp", "--quiet"]) == 0
    assert (tmp_path / "results" / "suites" / "ptp-random" / "summary.md").is_file()
    assert (tmp_path / "results" / "suites" / "ptp-random" / "records" / "ptp-random-1__joint-interp.json").is_file()
    assert not (tmp_path / "results" / "suites" / str(path).lstrip("/")).exists()


@pytest.mark.parametrize("obstacle", ["records-file", "record-symlink"])
def test_suite_record_paths_are_checked_before_solving(capsys, tmp_path, monkeypatch, obstacle):
    path = _small_suite(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    if obstacle == "records-file":
        (out / "records").write_text("")
    else:
        (out / "records").mkdir()
        (out / "records" / "ptp-random-1__joint-interp.json").symlink_to(tmp_path / "elsewhere.json")
    no_solve(monkeypatch)
    code = main(["suite", str(path), "--planner", "joint-interp", "--out", str(out), "--quiet"])
    _one_line(capsys, code, "records")
    assert not (out / "summary.md").exists() and not (tmp_path / "elsewhere.json").exists()


def test_out_is_not_the_problem_file_nor_the_plot_directory(capsys, tmp_path, monkeypatch):
    problem = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "victim.toml", "ij_gain", "ij_gain")
    before = problem.read_text()
    no_solve(monkeypatch)
    code = main(["solve", str(problem), "--planner", "joint-interp", "--out", str(problem)])
    _one_line(capsys, code, "is an input of ptp-3phase")
    assert problem.read_text() == before
    urdf = tmp_path / "robot.urdf"
    urdf.write_text((ROBOTS_DIR / "ets7-7dof.urdf").read_text())
    own = _copy(problem, tmp_path / "own.toml", 'robot = "ets7-7dof"', 'robot = "robot.urdf"')
    code = main(["solve", str(own), "--planner", "joint-interp", "--out", str(urdf)])
    _one_line(capsys, code, "is an input of ptp-3phase")
    assert urdf.read_text() == (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    both = tmp_path / "both"
    code = main(["solve", "ptp-3phase", "--planner", "joint-interp", "--plot", str(both), "--out", str(both)])
    _one_line(capsys, code, "--plot directory")
    assert not both.exists()


def test_a_fifo_warm_start_is_refused_not_read(capsys, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code = main(["solve", "ptp-reactionless", "--planner", "nlp-reactionless", "--warm-start", str(fifo)])
    _one_line(capsys, code, f"--warm-start {fifo}", "not a regular file")


def test_animate_refuses_an_analysis_before_running_it(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    code = main(["animate", "energy-spatial-4dof", "--out", str(tmp_path / "a.html")])
    _one_line(capsys, code, "energy-spatial-4dof", "is an analysis")
    assert not (tmp_path / "a.html").exists()


def test_an_intervals_count_that_does_not_match_names_the_file(tmp_path, capsys):
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "intervals = [8, 30, 8]", "intervals = [8, 30]")
    code = main(["solve", str(path), "--planner", "nlp-3phase"])
    _one_line(capsys, code, f"{path}.nlp.intervals: 2 value(s) for 3 phases")


# ------------------------------------------------------------------ robots


def test_a_prismatic_arm_joint_is_refused(tmp_path, capsys):
    src = ROBOTS_DIR / "ets7-7dof.urdf"
    path = _copy(
        src,
        tmp_path / "prismatic.urdf",
        '<joint name="joint1" type="revolute">',
        '<joint name="joint1" type="prismatic">',
    )
    with pytest.raises(PlannerError, match=rf"^{path}: arm joint joint1 is prismatic; expected revolute"):
        load_robot(path)
    _one_line(capsys, main(["info", str(path)]), "joint1 is prismatic")


def test_a_urdf_without_a_robot_root_is_one_line(tmp_path, capsys):
    path = tmp_path / "foo.urdf"
    path.write_text("<foo/>\n")
    code = main(["info", str(path)])
    _one_line(capsys, code, str(path), "expected a <robot> root element")


@pytest.mark.parametrize(
    "old, new, reason",
    [
        ('<parent link="link3"/>', '<parent link="nolink"/>', "parent link [nolink] of joint [joint4] not found"),
        ('type="revolute"', 'type="bogus"', "Joint [joint1] has no known type [bogus]"),
    ],
)
def test_urdfdom_reasons_are_the_one_line(tmp_path, capfd, old, new, reason):
    """urdfdom writes its reasons (several lines each) to file descriptor 2 itself; they
    become the error line, and nothing else reaches stderr (capfd: the descriptor)."""
    path = _copy(ROBOTS_DIR / "ets7-7dof.urdf", tmp_path / "bad.urdf", old, new)
    code = main(["info", str(path)])
    one_line(code, capfd.readouterr().err, f"{path}: cannot parse URDF: ", reason)


# ------------------------------------------------------------------ signals


def test_sigterm_ends_the_cli_like_ctrl_c(tmp_path):
    """SIGTERM becomes an exception in the main thread, so that ``finally`` clean-ups run
    (a compile's temporary file, an atomic write's), and the exit status is 128 + 15."""
    marker = tmp_path / "cleaned"
    script = f"""
import os, signal, sys, threading, time
import planner.cli as cli
def slow(args):
    try:
        time.sleep(60)
    finally:
        open({str(marker)!r}, "w").close()
cli.cmd_list = slow
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
sys.exit(cli.main(["list"]))
"""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == TERMINATED_STATUS == 128 + signal.SIGTERM, proc.stderr
    assert proc.stderr.strip() == "planner: terminated"
    assert marker.exists()


def test_sigterm_in_ipopt_iterations_is_termination_not_a_solver_failure(tmp_path):
    """CasADi's IPOPT checks for signals between iterations and swallows the raised
    exception (the solve ended with NonIpopt_Exception_Thrown, reported as a failed
    solve, exit 2); solve_nlp asks afterwards. A 2000-variable Rosenbrock chain takes
    about 3000 iterations (6 s); the signal comes after 1 s."""
    script = (
        CHAIN_SCRIPT
        + """
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
try:
    with sigterm_raises():
        res = solve_nlp(built, {"max_iter": 100000, "tol": 1e-14, "print_level": 0, "sb": "yes"})
    print("returned", res.status)
except Terminated:
    print("terminated")
"""
    )
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert proc.stdout.strip() == "terminated", (proc.stdout, proc.stderr)


def test_rw_mode_on_a_robot_without_wheels_is_refused_up_front(capsys, monkeypatch):
    no_solve(monkeypatch)
    for command in ("compare", "solve"):
        code = main([command, "ptp-orbiter", "--wheels"])
        _one_line(capsys, code, "--wheels", "RW mode needs reaction wheels", "ptp-orbiter")


def test_a_terminated_report_pool_stops_its_workers_at_once(tmp_path):
    """The report's worker pool: SIGTERM cancels the queued solves and ends the running
    ones (their solves take minutes), instead of waiting for the whole queue."""
    (tmp_path / "sleepy.py").write_text("import time\n\ndef sleepy(*job):\n    time.sleep(60)\n")
    script = f"""
import os, signal, sys, threading, time
sys.path.insert(0, {str(tmp_path)!r})
from sleepy import sleepy
from planner.report.pool import solve_all
from planner.terminate import Terminated, sigterm_raises
threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
start = time.perf_counter()
try:
    with sigterm_raises():
        solve_all([("p", "x", None)] * 6, [1.0] * 6, lambda i, o: None, worker=sleepy)
except Terminated:
    print(f"{{time.perf_counter() - start:.1f}}")
"""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.strip()) < 15.0, proc.stdout  # six 60 s jobs on two workers: 180 s before


def test_huge_integers_on_every_route_are_one_line(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    code = main(["solve", "ptp-3phase", "--planner", "nlp-3phase", "--ipopt", f"max_iter={HUGE}"])
    _one_line(capsys, code, "--ipopt", "max_iter", "out of range")
    longer = "1" * 5000  # beyond Python's int() limit of 4300 digits: tomllib and json raise ValueError
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "ij_gain = 1.0 ", f"ij_gain = {longer} ")
    _one_line(capsys, main(["solve", str(path), "--planner", "joint-interp"]), str(path), "malformed TOML")


def test_a_warm_start_with_a_huge_integer_is_one_line(capsys, tmp_path):
    longer = "1" * 5000
    record = tmp_path / "rec.json"
    record.write_text('{"t": [' + longer + "]}")
    code = main(["solve", "ptp-reactionless", "--planner", "nlp-reactionless", "--warm-start", str(record)])
    _one_line(capsys, code, f"--warm-start {record}", "not a JSON record")


def test_a_symlinked_records_directory_is_refused(capsys, tmp_path, monkeypatch):
    path = _small_suite(tmp_path)
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "records").symlink_to(elsewhere)
    no_solve(monkeypatch)
    code = main(["suite", str(path), "--planner", "joint-interp", "--out", str(out), "--quiet"])
    _one_line(capsys, code, "is a symlink")
    assert not any(elsewhere.iterdir())


def test_hsl_solvers_are_offered_only_with_libhsl(monkeypatch):
    monkeypatch.setattr(ipopt_options.ctypes.util, "find_library", lambda name: None)
    assert ipopt_options.linear_solvers() == ("mumps", "spral")
    with pytest.raises(PlannerError, match="expected one of mumps, spral"):
        ipopt_options.check_option("linear_solver", "ma27", "--ipopt")
    monkeypatch.setattr(ipopt_options.ctypes.util, "find_library", lambda name: f"lib{name}.so")
    monkeypatch.setattr(ipopt_options.ctypes, "CDLL", lambda path: object())
    assert ipopt_options.linear_solvers() == ("mumps", "spral", *ipopt_options._HSL_SOLVERS)
    assert ipopt_options.check_option("linear_solver", "ma27", "--ipopt") == "ma27"
    assert ipopt_options.check_option("mu_strategy", "monotone", "--ipopt") == "monotone"


def test_animate_checks_every_planner_before_the_first_solve(capsys, tmp_path, monkeypatch):
    no_solve(monkeypatch)
    out = tmp_path / "a.html"
    for bad in ("nope", "rns-deploy"):  # unknown; known but not one of ptp-3phase's
        code = main(["animate", "ptp-3phase", "--planner", "joint-interp", "--planner", bad, "--out", str(out)])
        _one_line(capsys, code, bad)
    assert not out.exists()


def _valid_value(key: str, spec):
    """A value inside ``spec``'s range (the first choice of a string option)."""
    if spec.kind == "str":
        return "mumps" if key == "linear_solver" else spec.choices[0]
    lo = spec.lo if spec.lo is not None else 0
    if spec.kind == "float" and spec.hi is not None:  # inside both bounds, open or not
        return (lo + spec.hi) / 2
    value = lo + 1 if spec.lo_open or spec.kind == "int" else lo
    return min(value, spec.hi) if spec.hi is not None else value


def test_every_allowed_option_is_one_ipopt_takes():
    """Each option of the allow-list, at a value its range allows, builds and runs IPOPT on a
    one-variable NLP: an option IPOPT does not know (or a value it refuses) would otherwise
    pass the up-front check and fail after the NLP's build, as a traceback."""
    x = ca.SX.sym("x")
    for key, spec in ipopt_options.ALLOWED.items():
        value = ipopt_options.check_option(key, _valid_value(key, spec), "test")
        opts = {"print_level": 0, "sb": "yes", "max_iter": 50, key: value}
        solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": (x - 1) ** 2}, {"print_time": False, "ipopt": opts})
        solver(x0=0.0)
        assert solver.stats()["return_status"] != "Invalid_Option", key


def test_a_server_that_is_not_dask_is_one_line(monkeypatch):
    """An address that answers, but not as a dask scheduler (an HTTP server, measured by a
    hostile test): distributed read its reply as a frame length of exabytes and raised
    MemoryError, a traceback. Any failure of the handshake is one line naming the address."""

    class NotDask:
        def __init__(self, *args, **kwargs):
            raise MemoryError("Unable to allocate 3.07 EiB")

    monkeypatch.setattr(distributed, "Client", NotDask)
    with pytest.raises(PlannerError, match=r"^--scheduler 10\.0\.0\.1:8786: no dask scheduler answered there"):
        with dask_client("10.0.0.1:8786"):
            pass


@pytest.mark.parametrize("place", ["problems/zz.json", "results/reference/x.json", "results/reference"])
def test_outputs_never_go_into_the_inputs(capsys, monkeypatch, place):
    no_solve(monkeypatch)
    target = REPO / place
    if place.endswith(".json"):
        code = main(["solve", "ptp-3phase", "--planner", "joint-interp", "--out", str(target)])
        _one_line(capsys, code, "holds inputs")
        code = main(["animate", "ptp-3phase", "--out", str(target.with_suffix(".html"))])
        _one_line(capsys, code, "holds inputs")
    else:
        before = sorted(p.name for p in target.iterdir())
        for argv in (["report", "--out", str(target)], ["suite", "ptp-random", "--out", str(target)]):
            _one_line(capsys, main(argv), "holds inputs")
        _one_line(
            capsys, main(["solve", "ptp-3phase", "--planner", "joint-interp", "--plot", str(target)]), "holds inputs"
        )
        assert sorted(p.name for p in target.iterdir()) == before
    assert not (REPO / "problems" / "zz.json").exists()


def test_a_suite_planner_listed_twice_is_refused(capsys, tmp_path, monkeypatch):
    path = _small_suite(
        tmp_path,
        ('planners = ["joint-interp", "rns-3phase", "nlp-3phase"]', 'planners = ["joint-interp", "joint-interp"]'),
    )
    with pytest.raises(PlannerError, match=rf"^{path}\.planners: 'joint-interp' is listed twice"):
        load_suite(path)
    no_solve(monkeypatch)
    code = main(["suite", str(_small_suite(tmp_path)), "--planner", "joint-interp", "--planner", "joint-interp"])
    _one_line(capsys, code, "--planner joint-interp given more than once")


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_a_urdf_path_that_is_no_regular_file(capsys, tmp_path, kind):
    path = tmp_path / "robot.urdf"
    os.mkfifo(path) if kind == "fifo" else path.mkdir()
    _one_line(capsys, main(["info", str(path)]), str(path), "not a regular file")


@pytest.mark.parametrize(
    "pair, needle",
    [
        ('["joint5", "joint7"]', "unknown link 'joint5'; expected two of base_link, link1"),
        ('["link1", "link1"]', "paired with itself"),
    ],
)
def test_exclude_pairs_name_two_links(tmp_path, pair, needle):
    path = _copy(
        PROBLEMS_DIR / "ptp-3phase.toml",
        tmp_path / "p.toml",
        "[limits]\n",
        f"[limits]\nexclude_pairs = [{pair}]\n",
    )
    problem = load_problem(path)
    with pytest.raises(PlannerError, match=rf"^{path}\.limits\.exclude_pairs\[0\]: ") as info:
        problem.resolved_limits(problem.load_robot())
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "table, key",
    [("arm = []", "arm"), ('positioning = ["joint1", "rw_x"]', "positioning"), ('arm = ["joint1", "rw_x"]', "arm")],
)
def test_joint_group_errors_name_the_problem_file_and_key(tmp_path, table, key):
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "[params]", f"[joints]\n{table}\n\n[params]")
    with pytest.raises(PlannerError, match=rf"^{path}\.joints\.{key}: "):
        load_problem(path).load_robot()


@pytest.mark.parametrize("problem, frame", [("inspection", "base_link"), ("ptp-3phase", "rw_x_link")])
def test_a_task_frame_the_arm_does_not_move_is_refused(tmp_path, capsys, monkeypatch, problem, frame):
    """A task frame fixed to the base (or on a wheel) has a zero Jacobian: inverse-Jacobian
    control reported success there without moving (hostile test, 2026-12-22)."""
    path = _copy(
        PROBLEMS_DIR / f"{problem}.toml", tmp_path / "p.toml", "[params]", f'[frames]\ntask = "{frame}"\n\n[params]'
    )
    no_solve(monkeypatch)
    code = main(["solve", str(path), "--planner", "inverse-jacobian" if problem == "ptp-3phase" else "rns-inspection"])
    _one_line(capsys, code, str(path), f"'{frame}' is moved by no arm joint")


@pytest.mark.parametrize(
    "problem, planner",
    [
        ("ptp-3phase", "rns-deploy"),
        ("deploy-partial", "rns-3phase"),
        ("inspection", "joint-interp"),
        ("ptp-reactionless", "transpose-jacobian"),
        ("deploy-full", "energy-compare"),
        ("ptp-3phase", "nlp-deploy"),
    ],
)
def test_a_planner_of_another_kind_is_refused_at_load(tmp_path, capsys, monkeypatch, problem, planner):
    """A problem listing a planner of another kind: each of these was a traceback when run
    (AttributeError, ValueError or KeyError on the params; hostile test, 2026-12-22)."""
    path = _copy(
        PROBLEMS_DIR / f"{problem}.toml", tmp_path / "p.toml", "\nplanners = [", f'\nplanners = ["{planner}", '
    )
    no_solve(monkeypatch)
    code = main(["solve", str(path), "--planner", planner])
    _one_line(capsys, code, f"{path}.planners[0]: planner '{planner}' does not apply to kind")


def test_solve_refuses_a_planner_of_another_kind_given_in_code(monkeypatch):
    """The same check holds for a Problem built in code (not through its TOML)."""
    problem = load_problem("ptp-3phase")
    bad = dataclasses.replace(problem, planners=(*problem.planners, "rns-inspection"))
    no_solve(monkeypatch)
    with pytest.raises(PlannerError, match="planner 'rns-inspection' does not apply to kind 'ptp'"):
        solve(bad, "rns-inspection")


@pytest.mark.parametrize("line", ["limits = 5", "limits = [1, 2]", "nlp = 5"])
def test_a_table_key_that_is_no_table_is_one_line(tmp_path, capsys, monkeypatch, line):
    """`limits = 5` where a [limits] table belongs was an AttributeError traceback."""
    text = (PROBLEMS_DIR / "inspection.toml").read_text()
    text = re.sub(r"\n\[limits\]\n.*?\n\n", "\n", text, flags=re.S)  # the file's own table: the key is the only one
    path = tmp_path / "p.toml"
    path.write_text(text.replace("\ndescription", f"\n{line}\ndescription", 1))
    no_solve(monkeypatch)
    key = line.split()[0]
    _one_line(capsys, main(["solve", str(path)]), f"{path}.{key}: expected a table, got")


def test_a_path_the_system_refuses_is_one_line(tmp_path, capsys, monkeypatch):
    """A name component over 255 bytes, a symbolic link loop: OSError / RuntimeError
    tracebacks from wherever the path was first used."""
    no_solve(monkeypatch)
    long = tmp_path / ("a" * 300)
    for argv in (
        ["solve", "ptp-3phase", "--planner", "joint-interp", "--out", f"{long}.json"],
        ["solve", f"{long}.toml"],
        ["info", f"{long}.urdf"],
    ):
        _one_line(capsys, main(argv), "File name too long")
    (tmp_path / "loop1").symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(tmp_path / "loop1")
    out = tmp_path / "loop1" / "x.json"
    code = main(["solve", "ptp-3phase", "--planner", "joint-interp", "--out", str(out)])
    _one_line(capsys, code, "symbolic link loop")


@pytest.mark.parametrize(
    "old, new, needle",
    [
        (  # a revolute wheel's position limits were never checked (wheel_q 608 rad, valid)
            '<joint name="rw_x" type="continuous">',
            '<joint name="rw_x" type="revolute">',
            'wheel joint rw_x: expected type "continuous"',
        ),
        (  # taken as an independent seventh arm joint
            '<joint name="joint2" type="revolute">',
            '<joint name="joint2" type="revolute"><mimic joint="joint1"/>',
            "joint 'joint2' <mimic joint=\"joint1\">: an arm or wheel joint in a mimic coupling is not modelled",
        ),
    ],
)
def test_a_wheel_with_limits_or_a_mimic_joint_is_refused(tmp_path, capsys, old, new, needle):
    path = _copy(ROBOTS_DIR / "ets7-7dof.urdf", tmp_path / "r.urdf", old, new)
    _one_line(capsys, main(["info", str(path)]), str(path), needle)


def test_a_zero_joint_axis_is_named_as_such(tmp_path, capsys):
    """Pinocchio called it 'JointModelRevoluteUnaligned ... neither revolute nor prismatic'."""
    text = (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    start = text.index('<joint name="joint2"')
    axis = text.index("<axis", start)
    path = tmp_path / "r.urdf"
    path.write_text(text[:axis] + '<axis xyz="0 1e-300 0"/>' + text[text.index("/>", axis) + 2 :])
    _one_line(capsys, main(["info", str(path)]), "joint 'joint2' <axis xyz=\"0 1e-300 0\">: expected a non-zero axis")


@pytest.mark.parametrize("values", ["[-1.0]", "[1e9]", "[0.0]"])
def test_clearance_relaxations_are_fractions(tmp_path, values):
    """Like coupling_homotopy: a negative relaxation tightened the rows beyond the exact ones."""
    path = _copy(
        PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "\n[nlp]\n", f"\n[nlp]\nclearance_homotopy = {values}\n"
    )
    with pytest.raises(PlannerError, match=rf"^{path}\.nlp\.clearance_homotopy: expected values in \(0, 1\]"):
        load_problem(path)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["solve", "ptp-3phase", "--planner", "joint-interp", "--planner", "rns-3phase"], "--planner given twice"),
        (["solve", "ptp-3phase", "--out", "a.json", "--out", "b.json"], "--out given twice"),
        (["suite", "ptp-random", "--cases", "1", "--cases", "2"], "--cases given twice"),
        (["info", "--q-deg", "0", "--q-deg", "1"], "--q-deg given twice"),
    ],
)
def test_an_option_given_twice_is_refused(capsys, monkeypatch, argv, needle):
    """argparse kept the last value silently (only rns-3phase ran; only b.json was written)."""
    no_solve(monkeypatch)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    line = one_line(exc.value.code, capsys.readouterr().err, needle)
    assert line.startswith(f"planner: error: {argv[0]}: "), line  # was 'planner solve: error:'


def test_an_ipopt_option_given_twice_is_refused(capsys, monkeypatch):
    no_solve(monkeypatch)
    argv = ["solve", "ptp-3phase", "--planner", "nlp-3phase", "--ipopt", "max_iter=0", "--ipopt", "max_iter=5"]
    _one_line(capsys, main(argv), "--ipopt: option 'max_iter' given twice")


def test_an_out_file_ending_in_a_slash_is_refused(capsys, monkeypatch, tmp_path):
    """`--out DIR/` wrote a file named DIR (pathlib drops the trailing slash)."""
    no_solve(monkeypatch)
    out = f"{tmp_path / 'newdir'}/"
    code = main(["solve", "ptp-3phase", "--planner", "joint-interp", "--out", out])
    _one_line(capsys, code, f"--out {out}: ends in '/'")
    assert not (tmp_path / "newdir").exists()


@pytest.mark.parametrize(
    "problem, old, new, key",
    [
        ("inspection", "axis = [1.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]", "params.axis"),
        ("deploy-full", "report_time = 30.0", "report_time = 100.0", "params.report_time"),
        ("inspection", 'robot = "ets7-7dof"', 'robot = "nosuch"', "robot"),
    ],
)
def test_error_lines_name_the_file_and_key(tmp_path, capsys, monkeypatch, problem, old, new, key):
    """These named neither the file nor the key ('rotation axis must be non-zero')."""
    path = _copy(PROBLEMS_DIR / f"{problem}.toml", tmp_path / "p.toml", old, new)
    no_solve(monkeypatch)
    _one_line(capsys, main(["solve", str(path)]), f"{path}.{key}: ")


def test_a_spatial_wrist_of_the_wrong_length_names_the_file(tmp_path):
    old, new = "wrist_deg = [180.0, 180.0, 0.0]", "wrist_deg = [180.0, 180.0]"
    path = _copy(PROBLEMS_DIR / "energy-spatial-4dof.toml", tmp_path / "p.toml", old, new)
    with pytest.raises(PlannerError, match=rf"^{path}\.params\.wrist: 2 values for 3 wrist joints"):
        solve(load_problem(path), "cerr-map", Options(grid=3))


def test_a_travel_no_draw_can_reach_is_refused_at_once(tmp_path, capsys, monkeypatch):
    """min_travel_deg beyond every range: 100000 draws (a minute) before the refusal."""
    path = _small_suite(tmp_path, ("min_travel_deg = 30.0", "min_travel_deg = 1e6"))
    no_solve(monkeypatch)
    code = main(["suite", str(path), "--planner", "joint-interp", "--out", str(tmp_path / "out")])
    _one_line(capsys, code, f"{path}.generate.min_travel_deg: 1e+06 deg is not below the widest draw range")
    assert not (tmp_path / "out").exists()


def test_a_long_law_is_integrated_in_interruptible_calls(monkeypatch):
    """Signals run only between compiled calls: a 999 s law at 1 kHz ignored SIGTERM for
    minutes in one call. In calls of CHUNK_STEPS the nodes are the same RK4 nodes."""
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    law = ca.Function("law", [t, x], [ca.vertcat(-x[1] + ca.sin(t), x[0])])
    whole = trajectory.integrate_law(law, [1.0, 0.0], 0.0, 2.0, 0.01)
    monkeypatch.setattr(trajectory, "CHUNK_STEPS", 7)  # 200 steps: 28 calls and a remainder
    calls = []
    real = ca.Function.mapaccum
    monkeypatch.setattr(ca.Function, "mapaccum", lambda self, n: calls.append(n) or real(self, n))
    chunked = trajectory.integrate_law(law, [1.0, 0.0], 0.0, 2.0, 0.01)
    assert calls == [7, 4]  # one accumulator per chunk length
    ts = np.linspace(0.0, 2.0, 201)
    np.testing.assert_allclose(chunked.sample(ts)[0], whole.sample(ts)[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(chunked.sample(ts)[1], whole.sample(ts)[1], rtol=0, atol=1e-14)


def test_a_signal_ignored_at_start_stays_ignored(tmp_path):
    """`planner report &` in a script starts with SIGINT ignored; the CLI's handlers must
    not make the script's Ctrl-C end it."""
    script = """
import signal
from planner.terminate import sigterm_raises
signal.signal(signal.SIGINT, signal.SIG_IGN)
with sigterm_raises():
    print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN, callable(signal.getsignal(signal.SIGTERM)))
"""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert proc.stdout.split() == ["True", "True"], (proc.stdout, proc.stderr)


def test_urdf_parses_in_threads_leave_stderr_alone(tmp_path, monkeypatch):
    """Descriptor 2 is redirected in the main thread only: two threads' redirections could
    interleave and leave it on a deleted temporary file. A worker thread's parse makes no
    dup2 call, and its error is still one PlannerError."""
    path = _copy(ROBOTS_DIR / "ets7-7dof.urdf", tmp_path / "bad.urdf", 'type="revolute"', 'type="bogus"')
    calls, errors = [], []
    real = os.dup2
    monkeypatch.setattr(urdf_parse.os, "dup2", lambda *a: calls.append(threading.current_thread().name) or real(*a))

    def parse():
        try:
            urdf_parse.free_flyer_model(path)
        except PlannerError as exc:
            errors.append(str(exc))

    worker = threading.Thread(target=parse, name="worker")
    worker.start()
    worker.join()
    parse()  # the main thread captures urdfdom's lines: two dup2 calls
    assert calls == [threading.main_thread().name] * 2
    assert len(errors) == 2 and all(f"{path}: cannot parse URDF" in e for e in errors)


def test_a_frames_table_link_that_is_not_there_names_frames_key(tmp_path, capsys, monkeypatch):
    """It was reported as params.task_frame, a key the file does not have."""
    path = _copy(
        PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", "[params]", '[frames]\ntask = "nolink"\n\n[params]'
    )
    no_solve(monkeypatch)
    code = main(["solve", str(path), "--planner", "inverse-jacobian"])
    _one_line(capsys, code, f"{path}.frames.task: no frame 'nolink' in the robot")


def test_a_newline_in_a_path_stays_one_line(capsys):
    code = main(["solve", "/nonexistent/a\nb.toml"])
    _one_line(capsys, code, "/nonexistent/a\\nb.toml")


def test_a_base_without_inertial_is_refused(tmp_path, capsys):
    """Pinocchio made it a massless base: ets7-7dof weighed 240 kg instead of 2792 kg."""
    text = (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    start = text.index("<inertial>", text.index('<link name="base_link"'))
    end = text.index("</inertial>", start) + len("</inertial>")
    path = tmp_path / "r.urdf"
    path.write_text(text[:start] + text[end:])
    _one_line(capsys, main(["info", str(path)]), f"{path}: the root link and the links fixed to it have no <inertial>")


def test_a_massless_root_fixed_to_the_base_and_a_fixed_joints_zero_axis_are_accepted(tmp_path, capsys):
    """Valid URDFs a review found refused: the KDL-style dummy root link fixed to the real
    base, and the "0 0 0" axis exporters write on fixed joints (urdfdom ignores it)."""
    text = (ROBOTS_DIR / "ets7-7dof.urdf").read_text()
    start = text.index('<link name="base_link"')
    dummy = '<link name="dummy"/>\n<joint name="dummy_fixed" type="fixed"><parent link="dummy"/><child link="base_link"/></joint>\n'
    end = text.index("</joint>", text.index('<joint name="camera_fixed"'))
    for name, edited in (
        ("dummy.urdf", text[:start] + dummy + text[start:]),
        ("axis.urdf", text[:end] + '<axis xyz="0 0 0"/>' + text[end:]),
    ):
        (tmp_path / name).write_text(edited)
        assert main(["info", str(tmp_path / name)]) == 0, capsys.readouterr().err
        assert "total mass   2792.00 kg" in capsys.readouterr().out


def test_a_mimic_coupling_outside_the_arm_and_wheels_is_allowed(tmp_path):
    root = ET.fromstring(
        '<robot name="r"><joint name="finger2" type="prismatic"><mimic joint="finger1"/></joint></robot>'
    )
    check_mimic(tmp_path / "r.urdf", root, ["joint1", "rw_x"])
    with pytest.raises(PlannerError, match="joint 'finger2' <mimic joint=\"finger1\">: an arm or wheel joint"):
        check_mimic(tmp_path / "r.urdf", root, ["joint1", "finger1"])


def test_a_relative_base_is_taken_from_the_suite_files_directory(tmp_path, monkeypatch):
    """As a problem's robot URDF path is; it was taken from the working directory."""
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "mybase.toml").write_text((PROBLEMS_DIR / "ptp-3phase.toml").read_text())
    path = _copy(_small_suite(sub), sub / "s.toml", 'base = "ptp-3phase"', 'base = "mybase.toml"')
    monkeypatch.chdir(tmp_path)
    assert len(load_suite(path).cases) == 1


@pytest.mark.parametrize(
    "old, new, needle",
    [
        (
            "[params]",
            '[joints]\npositioning = ["joint1", "joint2", "joint4"]\n\n[params]',
            "joints.positioning: the fold",
        ),
        ("trace_step_deg = 0.05", "trace_step_deg = 6e-5", "params.rns.trace_step_deg: 6e-05 deg"),
    ],
)
def test_fold_path_errors_name_their_own_key(tmp_path, capsys, old, new, needle):
    """Both were blamed on params.q_i ('cofactor null vector needs an (m, m+1) matrix';
    '1 s at a 5e-07 s step')."""
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", old, new)
    _one_line(capsys, main(["solve", str(path), "--planner", "rns-3phase"]), f"{path}.{needle}")


def test_a_configuration_in_degrees_is_named_as_written(tmp_path, capsys):
    """`q_i_deg` of six values was reported as params.q_i, a key the file does not have."""
    old = "q_i_deg = [-20, -40, 0, -60, 180, 180, 0]"
    path = _copy(PROBLEMS_DIR / "ptp-3phase.toml", tmp_path / "p.toml", old, old.replace(", 0]", "]"))
    code = main(["solve", str(path), "--planner", "joint-interp"])
    _one_line(capsys, code, f"{path}.params.q_i_deg has shape (6,)")


def test_an_unusable_compile_cache_is_one_line_naming_it(tmp_path, capsys, monkeypatch):
    """A cache entry that is a directory or garbage was an OSError traceback from ctypes; a
    PLANNER_CACHE that is a file was a bare 'File exists'."""
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path / "cache"))
    make = "import casadi as ca\nx = ca.SX.sym('x', 2)\nfun = ca.Function('hostile_square', [x], [x * x])\n"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    # compiled in another process: this one must not have the library mapped when it is spoilt
    script = make + "from planner.model.codegen import BatchFunction\nBatchFunction(fun)\n"
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120, env=env)
    (lib,) = (tmp_path / "cache").glob("hostile_square_*.so")
    lib.write_bytes(b"garbage")
    x = ca.SX.sym("x", 2)
    with pytest.raises(CacheError, match=rf"^{lib}: the compile cache's library does not match the digest"):
        codegen.BatchFunction(ca.Function("hostile_square", [x], [x * x]))
    lib.with_name(lib.name + ".sha256").write_text(cache.file_digest(lib))  # garbage, but trusted
    with pytest.raises(CacheError, match=rf"^{lib}: the compile cache's entry cannot be loaded"):
        codegen.BatchFunction(ca.Function("hostile_square", [x], [x * x]))
    (tmp_path / "file").write_text("hi")
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path / "file"))
    code = main(["solve", "ptp-3phase", "--planner", "joint-interp", "--quiet"])
    _one_line(capsys, code, f"PLANNER_CACHE {tmp_path / 'file'}: expected a writable directory")


def test_compare_plot_of_analyses_is_refused_before_work(capsys, monkeypatch, tmp_path):
    """plot_compare overlays trajectories: on an analysis it was a ValueError traceback."""
    no_solve(monkeypatch)
    code = main(["compare", "energy-planar-2dof", "--grid", "3", "--plot", str(tmp_path / "p"), "--quiet"])
    _one_line(capsys, code, "compare --plot: energy-planar-2dof's planners are analyses")
    assert not (tmp_path / "p").exists()


def test_a_failed_plot_leaves_none_of_its_figures(capsys, tmp_path):
    """The first figures were left behind when a later one could not be written."""
    plot = tmp_path / "p"
    (plot / "inspection_compare_snapshots.png").mkdir(parents=True)
    code = main(["compare", "inspection", "--quiet", "--plot", str(plot)])
    _one_line(capsys, code, "inspection_compare_snapshots.png: is a directory")
    assert [p.name for p in plot.iterdir()] == ["inspection_compare_snapshots.png"]


def test_a_named_problem_is_named_as_its_file(tmp_path, monkeypatch):
    """problems/dup.toml with name = "deploy-full" wrote deploy-full's records (and the report
    would have written both problems to the same files)."""
    monkeypatch.setattr(problems, "PROBLEMS_DIR", tmp_path)
    (tmp_path / "dup.toml").write_text((PROBLEMS_DIR / "deploy-full.toml").read_text())
    (tmp_path / "deploy-full.toml").write_text((PROBLEMS_DIR / "deploy-full.toml").read_text())
    assert load_problem("deploy-full").name == "deploy-full"
    with pytest.raises(PlannerError, match=rf"^{tmp_path / 'dup.toml'}\.name: 'deploy-full' differs from the file's"):
        load_problem("dup")


def test_a_missing_configuration_mentions_its_degree_key(tmp_path):
    """The file's key is q_f_deg: 'missing key(s) q_f' did not say it is also accepted."""
    text = (PROBLEMS_DIR / "ptp-3phase.toml").read_text()
    path = tmp_path / "p.toml"
    path.write_text("\n".join(line for line in text.splitlines() if not line.startswith("q_f_deg")))
    with pytest.raises(PlannerError, match=rf"^{path}\.params: missing key\(s\) q_f \(or q_f_deg\)$"):
        load_problem(path)


@pytest.mark.parametrize(
    "cc, needle", [("/bin/true", "exited 0 but wrote no library"), ("/bin/false", "failed (exit 1): no output")]
)
def test_a_compiler_that_is_none_is_named(tmp_path, monkeypatch, cc, needle):
    """CC=/bin/true was a FileNotFoundError line naming a temporary; /bin/false ended 'failed (exit 1): '."""
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", cc)
    x = ca.SX.sym("x", 2)
    with pytest.raises(PlannerError, match=rf"the C compiler {cc} \(\$CC\) {re.escape(needle)}"):
        codegen.BatchFunction(ca.Function("hostile_cube", [x], [x * x * x]))
    # no temporary left behind (the library's lock file stays: removing it would race)
    assert [p.name for p in (tmp_path / "cache").iterdir() if p.suffix != ".lock"] == []
