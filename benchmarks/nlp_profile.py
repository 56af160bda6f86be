"""Where one full-arm NLP solve's time goes: sizes, IPOPT's timing split, per-call costs, factorizations.

Run: ``.venv/bin/python benchmarks/nlp_profile.py [PROBLEM] [--repeats 5] [--probe 6]``

PROBLEM is a problem (``ptp-3phase``, ``deploy-partial``) or a suite case
(``ptp-random-05``); its NLP is built as ``nlp-3phase`` / ``nlp-deploy`` build it (the
problem's ``[nlp]`` table, the RNS warm start) and solved once with IPOPT's timing
statistics. At the optimum it counts the rows of each group and how many of the inequality
rows lie near a bound (those that bind or could; the rest only cost), and times each
derivative piece on its own (median of
``repeats`` calls): the constraint Jacobian from a fresh iterate, its SX part alone (the
point functions' memos hit), the Hessian of the Lagrangian at the Jacobian's iterate (as
IPOPT calls it), and each compiled point function's value, Jacobian and curvature maps.
Then ``probe`` iterations from the start again, with IPOPT's detailed output, count the
trial factorizations per iteration (inertia corrections) and MUMPS's factor size, beside
the fill of a symbolic LDL^T of the same KKT pattern in an AMD order without pivoting.
With ``--limiters`` a third solve keeps every iterate and says which bounds cut IPOPT's
steps: a step that the fraction-to-the-boundary rule shortens takes some bound's
distance to 1 - tau (about 1 %) of what it was, so each iteration's smallest ratio of
new to old distance, over the variable bounds and the inequality rows (their values
standing in for IPOPT's slacks), names the bound that stopped it.
The warm compile cache is used (``PLANNER_CACHE``); nothing is written outside a
temporary directory.
"""

from __future__ import annotations  # noqa: I001 (planner first, below)

import planner as _pins_numpy  # noqa: F401 -- first: it pins numpy's kernels before casadi loads numpy

import argparse
import re
import statistics
import tempfile
import time
from collections import Counter
from pathlib import Path

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.collision import CollisionModel
from planner.options import Options
from planner.planners.nlp.fullarm import driven_joints, make_builder
from planner.planners.nlp.monitor import iterate_callback
from planner.planners.nlp.settings import ipopt_options, mesh_intervals
from planner.planners.nlp.solver import solve_nlp
from planner.planners.nlp.warm_start import choose
from planner.problems import load_problem
from planner.suite import load_suite

WARM = {"nlp-3phase": "rns-3phase", "nlp-deploy": "rns-deploy-partial"}
TIMING_ROWS = ("OverallAlgorithm", "Function Evaluations", "PDSystemSolverTotal", "LinearSystemBackSolve")
SUITE_CASE = re.compile(r"^(?P<suite>.+)-\d+$")
NEAR = (1e-3, 1e-2, 5e-2)  # distances to a bound of the row census (the rows' own units)
# a step that leaves a bound less than this fraction of its distance was cut by that bound
# (IPOPT's fraction to the boundary, tau = max(0.99, 1 - mu), leaves 1 %)
CUT_RATIO = 0.05


def load_case(name: str):
    """A problem by name, or a suite case (``SUITE-NN``)."""
    match = SUITE_CASE.match(name)
    if match:
        try:
            cases = load_suite(match["suite"]).cases
        except PlannerError:  # not a suite: a problem whose name ends in digits
            cases = ()
        for case in cases:
            if case.name == name:
                return case
    return load_problem(name)


def build(problem):
    """The problem's NLP (a Builder's ``Built``) as its nlp planner builds it, and the builder."""
    planner = next(p for p in problem.planners if p in WARM)
    robot = problem.load_robot()
    settings, limits = problem.nlp, problem.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    driven = driven_joints(robot, settings, str(problem.path))
    ws = choose(problem, robot, Options(), WARM[planner], driven, cmodel, limits.clearance_m)
    builder = make_builder(problem, robot, settings, ws, cmodel)
    t0 = time.perf_counter()
    built = builder.build(mesh_intervals(settings, ws.phases))
    return built, builder, time.perf_counter() - t0


def median_ms(fun, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def timing_statistics(path: Path) -> dict:
    """IPOPT's timing rows (CPU and wall seconds) and iteration count from its output file."""
    text = path.read_text()
    rows = {}
    for name in TIMING_ROWS:
        m = re.search(rf"^\s*{re.escape(name)}\.*:\s*([\d.]+) \(sys:\s*([\d.]+) wall:\s*([\d.]+)\)", text, re.M)
        if m:
            rows[name] = (float(m[1]), float(m[3]))
    iters = re.search(r"Number of Iterations\.*:\s*(\d+)", text)
    return {"rows": rows, "iterations": int(iters[1]) if iters else -1}


def piece_times(built, builder, x: np.ndarray, repeats: int) -> list[tuple[str, float]]:
    """Per-call wall times [ms] of the derivative pieces at ``x``."""
    jac, hess = built.functions["jac_g"], built.functions["hess_lag"]
    p = built.bounds["p"]
    lam = np.random.default_rng(0).normal(scale=1e-2, size=built.nlp["g"].shape[0])
    rng = np.random.default_rng(1)
    out = [("jac_g, fresh iterate", median_ms(lambda: jac(x * (1 + 1e-12 * rng.random()), p), repeats))]
    jac(x, p)
    out.append(("jac_g, SX part (memos hit)", median_ms(lambda: jac(x, p), repeats)))
    out.append(("hess_lag after jac_g", median_ms(lambda: hess(x, p, 1.0, lam), repeats)))
    for memo in jac._memos:
        z = memo.last[0]
        out.append((f"{memo.name()} ({z[0].shape[1]} points)", median_ms(lambda m=memo, z=z: m.fun(*z), repeats)))
    for pf in builder.functions.values():
        memo = next((m for m in jac._memos if m.name() == f"{pf.value.name()}_value"), None)
        if pf.hessian is None or memo is None:
            continue
        z = memo.last[0][0]
        mu = np.ones((pf.size, z.shape[1]))
        curvature = pf.hessian.map(z.shape[1])
        ms = median_ms(lambda f=curvature, z=z, mu=mu: f(z, mu), repeats)
        out.append((f"{pf.value.name()}_curvature ({z.shape[1]} points)", ms))
    return out


def row_group(label: str) -> str:
    """A constraint label without its phase or pair: 'clearance', 'RK4 step', ..."""
    if label.startswith("clearance"):
        return "clearance"
    return label.split(": ", 1)[-1] or "unlabelled"


def row_census(built, x: np.ndarray) -> list[tuple[str, int, int, list[int]]]:
    """Per row group: rows, equality rows, and the inequality rows within each of
    ``NEAR`` of a bound at ``x`` (in the rows' own units: metres for clearance): the rows
    that bind or could, against those that are far from their bounds."""
    g = np.array(ca.Function("g", [built.nlp["x"], built.nlp["p"]], [built.nlp["g"]])(x, built.bounds["p"])).ravel()
    lo, hi = built.bounds["lbg"], built.bounds["ubg"]
    slack = np.minimum(g - lo, hi - g)
    groups = np.array([row_group(label) for label in built.labels])
    out = []
    for name in sorted(set(groups), key=lambda n: -np.sum(groups == n)):
        rows = groups == name
        eq = rows & (lo == hi)
        ineq = rows & (lo != hi)
        out.append((name, int(rows.sum()), int(eq.sum()), [int(np.sum(ineq & (slack <= d))) for d in NEAR]))
    return out


def factorizations(path: Path) -> tuple[list[int], list[int]]:
    """Trial factorizations per iteration and MUMPS's factor sizes (INFO(9), doubles)."""
    text = path.read_text()
    trials = [int(v) for v in re.findall(r"Number of trial factorizations performed: (\d+)", text)]
    sizes = [int(v) for v in re.findall(r"INFO\(9\)\) = (\d+)", text)]
    return trials, sizes


def amd_fill(built) -> tuple[int, int]:
    """Order and nnz of L of a symbolic LDL^T of the KKT pattern, AMD order, no pivoting."""
    J = built.functions["jac_g"].sparsity_out(1)
    H = built.functions["hess_lag"].sparsity_out(0)
    nx, ng = J.size2(), J.size1()
    Hs = H + H.T + ca.Sparsity.diag(nx)
    K = ca.vertcat(ca.horzcat(Hs, J.T), ca.horzcat(J, ca.Sparsity.diag(ng)))
    L, _ = K.ldl(True)
    return K.size1(), L.nnz()


class _Iterates:
    """Every iterate's x and g, as :func:`planner.planners.nlp.monitor.iterate_callback` offers them."""

    def __init__(self):
        self.xs, self.gs = [], []

    def offer(self, x: np.ndarray, f: float, g: np.ndarray) -> None:
        self.xs.append(x)
        self.gs.append(g)


def variable_groups(builder) -> np.ndarray:
    """Per NLP variable, the name of its symbol without the element index ('rk0_I', ...)."""
    names = [e.name() for vec in builder.nlp.x for e in ca.vertsplit(vec)]
    return np.array([re.sub(r"_\d+$", "", n) for n in names])


def _smallest_ratio(old, new, lo, hi, names) -> tuple[float, str]:
    """The bound whose distance the step from ``old`` to ``new`` shrank most, and the ratio."""
    best = (np.inf, "")
    for bound, sign, side in ((lo, 1.0, "lower"), (hi, -1.0, "upper")):
        d0, d1 = sign * (old - bound), sign * (new - bound)
        ok = np.isfinite(bound) & (lo != hi) & (d0 > 0)
        if not ok.any():
            continue
        ratio = np.where(ok, d1 / np.where(ok, d0, 1.0), np.inf)
        i = int(np.argmin(ratio))
        if ratio[i] < best[0]:
            best = (float(ratio[i]), f"{names[i]} ({side})")
    return best


def step_limiters(built, builder, opts: dict) -> tuple[int, Counter]:
    """Iterations of a solve, and per bound group how many of its steps that group cut."""
    nx, ng = built.nlp["x"].numel(), built.nlp["g"].numel()
    keep = _Iterates()
    callback = iterate_callback(keep, nx, ng)  # referenced here for the solve's length
    solver = ca.nlpsol(
        "limiters", "ipopt", built.nlp, {**built.functions, "iteration_callback": callback, "ipopt": opts}
    )
    solver(**built.bounds)
    b = built.bounds
    var_names, row_names = variable_groups(builder), np.array([row_group(label) for label in built.labels])
    counts = Counter()
    for k in range(len(keep.xs) - 1):
        cut = min(
            _smallest_ratio(keep.xs[k], keep.xs[k + 1], b["lbx"], b["ubx"], var_names),
            _smallest_ratio(keep.gs[k], keep.gs[k + 1], b["lbg"], b["ubg"], row_names),
        )
        if cut[0] < CUT_RATIO:
            counts[cut[1]] += 1
    return len(keep.xs) - 1, counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem", nargs="?", default="ptp-random-05")
    ap.add_argument("--repeats", type=int, default=5, help="calls per timed piece (median)")
    ap.add_argument("--probe", type=int, default=6, help="iterations of the factorization probe")
    ap.add_argument("--limiters", action="store_true", help="a third solve: which bounds cut the steps")
    args = ap.parse_args(argv)
    problem = load_case(args.problem)
    built, builder, t_build = build(problem)
    jac_sp = built.functions["jac_g"].sparsity_out(1)
    hess_sp = built.functions["hess_lag"].sparsity_out(0)
    print(f"{args.problem}: build {t_build:.1f} s; {jac_sp.size2()} variables, {jac_sp.size1()} constraints,")
    print(f"  Jacobian nnz {jac_sp.nnz()}, Hessian nnz {hess_sp.nnz()} (upper triangle)")
    opts = ipopt_options(problem.nlp, Options())
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp, "ipopt.txt")
        timed = {**opts, "output_file": str(log), "file_print_level": 5, "print_timing_statistics": "yes"}
        res = solve_nlp(built, timed)
        stats = timing_statistics(log)
        print(f"IPOPT: {res.status}, {res.iterations} iterations, cost {res.cost:.10g}, {res.ipopt_time_s:.1f} s wall")
        for name, (cpu, wall) in stats["rows"].items():
            per = 1e3 * wall / max(res.iterations, 1)
            print(f"  {name:22s} {cpu:8.1f} s CPU {wall:8.1f} s wall  {per:7.1f} ms/iteration")
        print("rows at the optimum: group, rows, equalities, inequalities within " + ", ".join(f"{d:g}" for d in NEAR))
        for name, rows, eq, near in row_census(built, res.x):
            print(f"  {name:36s} {rows:6d} {eq:6d}  " + " ".join(f"{n:6d}" for n in near))
        print("per call at the optimum (median of", args.repeats, "calls):")
        for name, ms in piece_times(built, builder, res.x, args.repeats):
            print(f"  {name:44s} {ms:8.2f} ms")
        probe = Path(tmp, "probe.txt")
        solve_nlp(built, {**opts, "max_iter": args.probe, "output_file": str(probe), "file_print_level": 8})
        trials, sizes = factorizations(probe)
    order, nnz_l = amd_fill(built)
    print(f"trial factorizations in the first {args.probe} iterations: {trials}")
    print(f"KKT order {order}: MUMPS factor {max(sizes, default=0)} doubles; AMD LDL^T without pivoting nnz(L) {nnz_l}")
    if args.limiters:
        steps, counts = step_limiters(built, builder, opts)
        print(f"steps cut by a bound (to < {CUT_RATIO:g} of its distance): {sum(counts.values())} of {steps}")
        for name, n in counts.most_common():
            print(f"  {n:5d}  {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
