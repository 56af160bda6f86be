"""What a running NLP solve shows and keeps (planner.planners.nlp.monitor): the progress line
and IPOPT's log on stderr (never stdout), the best iterate of a failed solve, and the same
answer whatever else the machine runs."""

import io
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from conftest import CHAIN_SCRIPT, one_line, small_nlp_problem

from planner import cli
from planner.planners.nlp.monitor import PROGRESS_EVERY_S, BestIterate, Iteration, Monitor
from planner.planners.nlp.problem import NLPProblem
from planner.planners.nlp.solver import solve_nlp
from planner.problems import load_problem
from planner.report import build as report_build
from planner.report.sections import plan_sections

# an iteration line as IPOPT 3.14 prints it (print_level 5), and one of its restoration phase
LINE = "  12  3.2047517e-01 1.20e-03 4.51e+01  -1.0 2.68e-01    -  9.88e-01 1.00e+00h  1"
RESTORATION = "  40r 5.0000000e+00 8.00e-01 9.99e+02   0.5 0.00e+00    -  0.00e+00 0.00e+00R  1"


class _Stream(io.StringIO):
    """A stderr that is no terminal."""

    def isatty(self):
        return False


def _rosenbrock():
    """Rosenbrock's function inside the disc |x| <= 1 (optimum near (0.786, 0.618), on the
    boundary): a small NLP for solve_nlp, with the ``w_jerk`` parameter solve_nlp continues."""
    nlp = NLPProblem({})
    x = ca.SX.sym("x", 2)
    nlp.var(x, [[-1.2], [0.5]], -5.0, 5.0)
    w = nlp.param("w_jerk", 1.0)
    nlp.con(ca.sumsqr(x), 0.0, 1.0, label="disc")
    problem, bounds, functions = nlp.assemble(w * (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2)
    return SimpleNamespace(nlp=problem, bounds=bounds, functions=functions, param_names=("w_jerk",))


def test_iteration_lines_are_read_as_ipopt_prints_them():
    it = Iteration.parse(LINE)
    assert (it.index, it.objective, it.inf_pr, it.inf_du, it.restoration) == (12, 0.32047517, 1.2e-3, 45.1, False)
    assert Iteration.parse(RESTORATION).restoration
    for other in ("iter    objective    inf_pr   inf_du lg(mu)", "Number of Iterations....: 12", ""):
        assert Iteration.parse(other) is None


def test_progress_off_a_terminal_is_one_line_every_few_seconds(monkeypatch):
    """Off a terminal the progress line is printed at most every PROGRESS_EVERY_S (plus the
    stage notes and the final status), each a full line with iteration, objective, both
    infeasibilities and the elapsed time."""
    clock = [0.0]
    monkeypatch.setattr("planner.planners.nlp.monitor.time.perf_counter", lambda: clock[0])
    stream = _Stream()
    mon = Monitor("nlp-3phase on p", progress=True, stream=stream, start=0.0)
    for k in range(100):  # 100 iterations over 20 s
        clock[0] = 0.2 * k
        mon.line(LINE.replace("  12 ", f"{k:4d} ", 1))
    mon.finish("Solve_Succeeded")
    lines = stream.getvalue().splitlines()
    assert 20 / PROGRESS_EVERY_S <= len(lines) <= 20 / PROGRESS_EVERY_S + 2, lines
    assert all(line.startswith("planner: nlp-3phase on p") for line in lines)
    assert "iteration 0 " in lines[0] and "inf_pr 1.20e-03" in lines[0] and "inf_du 4.51e+01" in lines[0]
    assert "Solve_Succeeded" in lines[-1] and "iteration 99 " in lines[-1] and lines[-1].endswith(" 20 s")


def test_progress_on_a_terminal_rewrites_one_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    mon = Monitor("x", progress=True, stream=stream)
    for k in range(3):
        mon.line(LINE)
        mon.shown_at = -1.0  # as if time had passed
    mon.finish("Solve_Succeeded")
    text = stream.getvalue()
    assert text.count("\n") == 1 and text.count("\r\033[K") >= 3 and text.endswith("\n")


def test_a_solve_shows_progress_and_log_on_stderr_never_on_stdout(capsys):
    """The same small NLP solved quiet, with the progress line and verbose: stdout stays
    empty each time; the progress shows IPOPT's iterations and status; verbose carries
    IPOPT's own log; the iterates are the same in all three."""
    built = _rosenbrock()
    runs = {}
    for mode in ("quiet", "progress", "verbose"):
        stream = _Stream()
        mon = Monitor("test", progress=mode == "progress", verbose=mode == "verbose", stream=stream)
        runs[mode] = (solve_nlp(built, {"print_level": 0, "sb": "yes"}, monitor=mon), stream.getvalue())
        assert capsys.readouterr().out == "", mode
    (quiet, q_err), (prog, p_err), (verb, v_err) = runs.values()
    assert quiet.success and q_err == ""
    assert "iteration" in p_err and "Solve_Succeeded" in p_err
    assert "Number of Iterations" in v_err and "EXIT: Optimal Solution Found." in v_err
    assert quiet.iterations == prog.iterations == verb.iterations
    assert np.array_equal(quiet.x, prog.x) and np.array_equal(quiet.x, verb.x)
    assert np.allclose(quiet.x, [0.7864, 0.6177], atol=1e-3)


def test_a_failed_solve_keeps_its_best_iterate():
    """Stopped after a few iterations, the result holds the best iterate IPOPT visited: one
    of its iterates, no more infeasible than the last, with its own cost."""
    built = _rosenbrock()
    res = solve_nlp(built, {"print_level": 0, "sb": "yes", "max_iter": 4})
    assert not res.success and res.status == "Maximum_Iterations_Exceeded"
    best = res.best
    assert best.x is not None and best.seen == 5  # iterations 0..4
    g = ca.Function("g", [built.nlp["x"], built.nlp["p"]], [built.nlp["g"], built.nlp["f"]])
    g_best, f_best = (float(v) for v in g(best.x, built.bounds["p"]))
    g_last = float(g(res.x, built.bounds["p"])[0])
    assert np.isclose(f_best, best.cost) and max(g_best - 1.0, 0.0) == pytest.approx(best.violation)
    assert best.violation <= max(g_last - 1.0, 0.0) + 1e-15


def test_best_iterate_prefers_feasible_then_lowest_cost():
    keeper = BestIterate(np.array([0.0]), np.array([1.0]), tol=1e-6)
    keeper.offer(np.array([1.0]), 5.0, np.array([3.0]))  # 2 outside
    keeper.offer(np.array([2.0]), 9.0, np.array([1.5]))  # 0.5 outside: less infeasible
    assert keeper.x[0] == 2.0
    keeper.offer(np.array([3.0]), 7.0, np.array([0.5]))  # feasible
    keeper.offer(np.array([4.0]), 1.0, np.array([1.2]))  # cheaper, infeasible: not taken
    keeper.offer(np.array([5.0]), 6.0, np.array([0.9]))  # feasible and cheaper
    assert (keeper.x[0], keeper.cost, keeper.violation, keeper.iteration) == (5.0, 6.0, 0.0, 4)


def test_verbose_is_refused_for_a_planner_without_ipopt(capsys):
    code = cli.main(["solve", "ptp-3phase", "--planner", "joint-interp", "--verbose"])
    one_line(code, capsys.readouterr().err, "does not take --verbose", "nlp-3phase")


def test_a_failed_solve_writes_its_best_iterate_with_out(tmp_path, capsys):
    """A rate limit too low to reach q_f in time: exit 2, one error line with IPOPT's status,
    the most violated row group and what to change, after progress lines; with --out the
    best iterate's record, solver.success false, with its validity block."""
    problem = small_nlp_problem(tmp_path, "ptp-infeasible", 30, limits="velocity = 0.02\n")
    out = tmp_path / "rec.json"
    code = cli.main(["solve", problem, "--planner", "nlp-3phase", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith("planner: error: ") and "solver status:" in err[-1]
    assert "most violated:" in err[-1] and "to change:" in err[-1] and f"wrote its best iterate to {out}" in err[-1]
    assert all(line.startswith("planner: nlp-3phase on ptp-infeasible") for line in err[:-1]) and len(err) >= 3
    record = json.loads(out.read_text())
    assert record["solver"]["success"] is False and record["solver"]["status"] == "failed"
    assert record["solver"]["return_status"] in err[-1]
    assert record["validity"]["valid"] is False  # 0.02 rad/s cannot reach q_f in 30 s
    assert any("rate" in v for v in record["validity"]["violations"])


def test_the_same_nlp_run_twice_at_the_same_time_gives_the_same_answer(tmp_path):
    """Two processes run the same NLP at once, each slowed by the other, for the same number
    of iterations: the same iterates (the best iterate's cost to rtol 1e-9, its plan to the
    last bit), since nothing in a solve depends on a clock. (A converged solve on this mesh
    takes minutes; the iteration limit makes both stop at the same point.)"""
    problem = small_nlp_problem(tmp_path, "ptp-twice", 40)
    outs = [tmp_path / f"r{k}.json" for k in range(2)]
    cmd = [sys.executable, "-m", "planner.cli", "solve", problem, "--planner", "nlp-3phase", "--quiet", "--out"]
    procs = [subprocess.Popen([*cmd, str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for out in outs]
    errs = [p.communicate(timeout=600)[1].decode() for p in procs]
    # --quiet: the error line alone
    assert all(p.returncode == 2 and len(e.strip().splitlines()) == 1 for p, e in zip(procs, errs)), errs
    assert all("Maximum_Iterations_Exceeded" in e for e in errs)
    a, b = (json.loads(out.read_text()) for out in outs)
    assert a["solver"]["iterations"] == b["solver"]["iterations"] == 40
    assert a["solver"]["cost"] == pytest.approx(b["solver"]["cost"], rel=1e-9, abs=0.0)
    untimed = [
        [{k: v for k, v in h.items() if k != "ipopt_time_s"} for h in r["metrics"]["mesh_history"]] for r in (a, b)
    ]
    assert a["q"] == b["q"] and untimed[0] == untimed[1]


def test_a_restoration_line_with_a_wide_objective_is_read():
    """IPOPT writes restoration lines as "%4dr%14.7e": a negative or very large objective
    follows the r without a space."""
    it = Iteration.parse("  40r-5.0000000e+00 8.00e-01 9.99e+02   0.5 0.00e+00    -  0.00e+00 0.00e+00R  1")
    assert (it.index, it.objective, it.restoration) == (40, -5.0, True)
    assert Iteration.parse(" 123-4.0e+00 1.0e-01 1.0e+00  -1.0 1.0e-01    -  1.0e+00 1.0e+00f  1") is None


def test_the_log_follows_verbose_or_a_print_level_above_zero():
    """``print_level = 0`` asks for no log (only the progress line's level is raised, and its
    text stays hidden); a level above 0, from a TOML table or --ipopt, shows IPOPT's log on
    stderr as ``--verbose`` does."""
    mon = Monitor("x", progress=True)
    assert mon.ipopt_options({"print_level": 0})["print_level"] == 5 and not mon.log
    assert mon.ipopt_options({"print_level": 3})["print_level"] == 5 and mon.log
    quiet_one = Monitor("x")
    assert quiet_one.ipopt_options({"print_level": 0}) == {"print_level": 0} and not quiet_one.active
    assert Monitor("x", verbose=True).ipopt_options({})["print_level"] == 5


def test_ctrl_c_during_a_watched_solve_interrupts_it(tmp_path):
    """With the progress line on, a Ctrl-C that lands in the monitor's writer is not lost
    (CasADi's writer drops an exception raised there): the callback stops IPOPT at the next
    iteration and the solve raises KeyboardInterrupt; nothing reaches stdout. A 2000-variable
    Rosenbrock chain takes about 3000 iterations (6 s); the signal comes after 1 s."""
    script = (
        CHAIN_SCRIPT
        + """
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
mon = Monitor("chain", progress=True, verbose=True, stream=io.StringIO())
try:
    with sigterm_raises():
        res = solve_nlp(built, {"max_iter": 100000, "tol": 1e-14, "sb": "yes"}, monitor=mon)
    os.write(2, ("returned " + res.status).encode())
except KeyboardInterrupt:
    os.write(2, b"interrupted")
"""
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert proc.stderr.strip().endswith("interrupted"), proc.stderr[-2000:]
    assert proc.stdout == ""


def test_a_default_report_keeps_the_records_of_full_only_runs(tmp_path):
    """A plain report after a --full one does not delete the full-only runs' records (each
    tens of minutes of solving); it only leaves them out of its pages."""
    prob = load_problem("ptp-reactionless")
    names = report_build._record_names(tmp_path, plan_sections([prob], full=False))
    assert "ptp-reactionless__nlp-reactionless.json" in names and "ptp-reactionless__joint-interp.json" in names


def test_nlp_3phase_starts_from_a_users_record(tmp_path, capsys):
    """``--warm-start RECORD`` for nlp-3phase (as for nlp-reactionless): the record's plan
    re-timed to the problem's total time is the NLP's start (the record names it, not the
    RNS plan); a record of another motion is refused in one line before any NLP is built."""
    problem = small_nlp_problem(tmp_path, "ptp-warm", 1)
    source = tmp_path / "rns.json"
    assert cli.main(["solve", problem, "--planner", "rns-3phase", "--quiet", "--out", str(source)]) == 0
    out = tmp_path / "warm.json"
    code = cli.main(
        ["solve", problem, "--planner", "nlp-3phase", "--quiet", "--warm-start", str(source), "--out", str(out)]
    )
    capsys.readouterr()
    assert code == 2  # one iteration: the best iterate's record, written for inspection
    record = json.loads(out.read_text())
    assert record["metrics"]["warm_start"] == "record rns.json re-timed 30 s -> 30 s"
    phases = json.loads(source.read_text())["phases"]
    assert [p["reactionless"] for p in record["phases"]] == [p["reactionless"] for p in phases]
    other = json.loads(source.read_text())
    other["q"] = [[x + 0.5 for x in row] for row in other["q"]]
    (tmp_path / "other.json").write_text(json.dumps(other))
    code = cli.main(["solve", problem, "--planner", "nlp-3phase", "--warm-start", str(tmp_path / "other.json")])
    one_line(code, capsys.readouterr().err, "other.json.q: starts 0.5 rad from the problem's q_i")
