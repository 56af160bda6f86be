"""Hostile input found by a hostile CLI test (2026-12-22): each case is one stderr line and
exit status 2 before any expensive work, or a refusal that names the file and the key.

The CLI runs in-process (``planner.cli.main``) except for the signal test; see
tests/test_hostile.py for the earlier cases.
"""

import dataclasses
import os
import signal
import subprocess
import sys
from pathlib import Path

import casadi as ca
import distributed
import pytest
from conftest import no_solve, one_line

from planner import ipopt_options
from planner.analysis.sweep import dask_client
from planner.cli import main
from planner.errors import PlannerError
from planner.model.robot import ROBOTS_DIR, load_robot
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
    _one_line(capsys, code, f"--warm-start {record}", "not a result record")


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
        "[params]",
        f"[limits]\nexclude_pairs = [{pair}]\n\n[params]",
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
