"""Problem suites: many point-to-point or deployment cases from a seeded generator, solved and tabled.

A suite file ``problems/suites/NAME.toml`` names a base problem (its robot, params,
``[nlp]`` and ``[limits]``) and how to draw the cases' start and end configurations::

    name = "ptp-random"
    base = "ptp-3phase"              # a problem of kind ptp or deploy-partial (a name, or a
                                     # .toml path from the suite file's directory)
    planners = ["joint-interp", "rns-3phase", "nlp-3phase"]
    description = "..."
    [generate]
    seed = 20261217
    cases = 24
    range_deg = [[-180, 180], ...]   # per arm joint: the interval q_i and q_f are drawn from
    min_clearance_m = 0.05           # coal clearance of q_i and q_f (the validity check's pairs)
    min_singular_value = 1.0         # sigma_min(M~_wm,P) at q_i and q_f [kg m^2]
    min_travel_deg = 30.0            # max_j |q_f,j - q_i,j| at least this
    [nlp]                            # optional: the cases' NLP settings, replacing the base's

A suite's ``[nlp]`` table replaces the base problem's as a whole (a key it leaves out
takes its default, as in a problem file): a base tuned to its own q_i, q_f (ptp-3phase's
minimax table) need not be the table that solves random cases best.

Configurations are drawn uniformly from the ranges with ``numpy.random.default_rng(seed)``
and kept when they are within the URDF limits, collision-free by the margin and away from
the singular configurations of the positioning subchain's M~_wm (the guard of the RNS
paths); a case is a pair of kept configurations far enough apart. The same file gives the
same cases on every machine. :func:`run_suite` solves every case with every planner
(locally or on a ``dask.distributed`` cluster), keeps going past a failed solve, and
returns the records and the failures; :func:`summary` tables them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.analysis.sweep import check_scheduler, dask_client
from planner.config import build, read_toml
from planner.errors import PlannerError
from planner.model.collision import CollisionModel
from planner.model.validity import not_checked_note
from planner.options import Options
from planner.planners.frames import frame_positions
from planner.problems import NAME_PATTERN, PROBLEMS_DIR, Problem, load_problem, named_file, nlp_settings, problem_path
from planner.record import check_output_file, refuse_protected, write_record, write_text_atomic
from planner.registry import restrict
from planner.solving import solve

SUITES_DIR = PROBLEMS_DIR / "suites"
BASELINE = "joint-interp"  # every planner's peak deviation is compared with this one's on the same case


@dataclass(frozen=True)
class Generate:
    """The ``[generate]`` table: how a suite's cases are drawn (see the module docstring)."""

    seed: int = field(metadata={"min": 0})  # numpy seeds are non-negative
    cases: int = field(metadata={"min": 1, "max": 1000})
    range: tuple[tuple[float, float], ...] = ()
    min_clearance_m: float = field(default=0.05, metadata={"min": 0.0})
    min_singular_value: float = field(default=1.0, metadata={"min": 0.0})
    min_travel: float = field(default=math.radians(30.0), metadata={"min": 0.0})
    # a draw costs up to about 0.7 ms (20000 draws, most reaching coal: 14 s): at most about 12 min
    max_draws: int = field(default=100_000, metadata={"min": 1, "max": 1_000_000})


@dataclass(frozen=True)
class SuiteFile:
    name: str
    base: str
    planners: tuple[str, ...]
    generate: Generate
    description: str = ""


@dataclass(frozen=True)
class Suite:
    """A loaded suite: its cases are the base problem (ptp or deploy-partial) with other q_i, q_f."""

    name: str
    description: str
    planners: tuple[str, ...]
    cases: tuple[Problem, ...]
    path: Path


def suite_path(name_or_path: str | Path) -> Path:
    """File of a named suite (``problems/suites/NAME.toml``) or a given path."""
    return named_file(name_or_path, SUITES_DIR, "suite")


def _ranges(gen: Generate, robot, where: str) -> np.ndarray:
    """(n, 2) draw intervals [rad]: the file's, else the URDF limits within +-pi."""
    if not gen.range:
        return np.column_stack([np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)])
    r = np.array(gen.range, dtype=float)
    if r.shape != (robot.n, 2):
        raise PlannerError(f"{where}.generate.range_deg: expected {robot.n} [low, high] pairs, got {len(gen.range)}")
    for j, (lo, hi) in enumerate(r):
        if not (robot.lower[j] <= lo < hi <= robot.upper[j]):
            raise PlannerError(
                f"{where}.generate.range_deg[{j}]: expected low < high within {robot.arm_joints[j]}'s limits "
                f"[{math.degrees(robot.lower[j]):.6g}, {math.degrees(robot.upper[j]):.6g}] deg, "
                f"got [{math.degrees(lo):.6g}, {math.degrees(hi):.6g}]"
            )
    return r


def admissible(robot, cmodel: CollisionModel, q: np.ndarray, gen: Generate) -> bool:
    """q within the limits, clear of collision by ``min_clearance_m`` and of the positioning
    subchain's singular configurations by ``min_singular_value``."""
    if np.any(q < robot.lower) or np.any(q > robot.upper):
        return False
    mwm = robot.momentum_matrices(q)[1][:, robot.positioning_index]
    if np.linalg.svd(mwm, compute_uv=False)[-1] < gen.min_singular_value:
        return False
    return bool(cmodel.clearance(q[None, :])[0][0] >= gen.min_clearance_m)


def draw_cases(robot, cmodel: CollisionModel, gen: Generate, where: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """``gen.cases`` pairs (q_i, q_f) [rad] of admissible configurations, seeded."""
    rng = np.random.default_rng(gen.seed)
    r = _ranges(gen, robot, where)
    widest = float((r[:, 1] - r[:, 0]).max())
    if gen.min_travel >= widest:  # no draw can travel that far: refused before minutes of draws
        raise PlannerError(
            f"{where}.generate.min_travel_deg: {math.degrees(gen.min_travel):.6g} deg is not below the widest "
            f"draw range ({math.degrees(widest):.6g} deg); widen range_deg or lower min_travel_deg"
        )
    out, start = [], None
    for _ in range(gen.max_draws):
        q = rng.uniform(r[:, 0], r[:, 1])
        if not admissible(robot, cmodel, q, gen):
            continue
        if start is None:
            start = q
        elif np.max(np.abs(q - start)) >= gen.min_travel:
            out.append((start, q))
            start = None
            if len(out) == gen.cases:
                return out
    raise PlannerError(
        f"{where}.generate: {gen.max_draws} draws gave {len(out)} of {gen.cases} cases; "
        "widen range_deg or relax min_clearance_m / min_singular_value / min_travel_deg"
    )


SUITE_KINDS = ("ptp", "deploy-partial")  # the kinds whose params are a motion q_i -> q_f


def _case(base: Problem, robot, name: str, q_i: np.ndarray, q_f: np.ndarray, nlp) -> Problem:
    """The base problem with q_i, q_f, a ptp problem's task target at q_f's task frame and
    the ``[nlp]`` settings ``nlp`` (None: the base's)."""
    ends = {"q_i": tuple(map(float, q_i)), "q_f": tuple(map(float, q_f))}
    if hasattr(base.params, "target"):
        frame = robot.resolve_frame(base.params.task_frame, f"{base.path}.params.task_frame")
        ends["target"] = tuple(map(float, frame_positions(robot, frame, q_f[None, :])[0][0]))
    params = dataclasses.replace(base.params, **ends)
    return dataclasses.replace(
        base, name=name, params=params, description=f"{base.name} with drawn q_i, q_f", nlp=nlp or base.nlp
    )


def load_suite(name_or_path: str | Path) -> Suite:
    """Load a suite file and draw its cases; every error names the file and the key."""
    path = suite_path(name_or_path)
    where = str(path)
    data = read_toml(path)
    nlp = nlp_settings(data.pop("nlp", None), where)
    spec = build(SuiteFile, data, where)
    if not NAME_PATTERN.fullmatch(spec.name):
        raise PlannerError(f"{where}.name: {spec.name!r} is not a valid suite name (it names output files)")
    try:
        base = load_problem(problem_path(spec.base, path))
    except PlannerError as exc:
        raise PlannerError(f"{where}.base: {exc}") from None
    if base.kind not in SUITE_KINDS:
        raise PlannerError(
            f"{where}.base: '{spec.base}' is of kind '{base.kind}'; a suite needs a problem of kind "
            f"{' or '.join(SUITE_KINDS)}"
        )
    if not spec.planners:
        raise PlannerError(f"{where}.planners: expected at least one planner")
    twice = sorted({p for p in spec.planners if spec.planners.count(p) > 1})
    if twice:  # its records would overwrite each other and its rows count twice
        raise PlannerError(f"{where}.planners: '{twice[0]}' is listed twice")
    for p in spec.planners:
        if p not in base.planners:
            raise PlannerError(
                f"{where}.planners: '{p}' does not apply to {base.name}; applicable: {', '.join(base.planners)}"
            )
    robot = base.load_robot()
    cmodel = CollisionModel(robot, base.resolved_limits(robot).exclude_pairs)
    pairs = draw_cases(robot, cmodel, spec.generate, where)
    width = len(str(len(pairs)))
    cases = tuple(
        _case(base, robot, f"{spec.name}-{i:0{width}d}", qi, qf, nlp) for i, (qi, qf) in enumerate(pairs, start=1)
    )
    return Suite(spec.name, spec.description, spec.planners, cases, path)


def select_planners(suite: Suite, planners) -> tuple[str, ...]:
    """The suite's planners, or the given subset of them (``--planner``)."""
    if not planners:
        return suite.planners
    twice = sorted({p for p in planners if list(planners).count(p) > 1})
    if twice:
        raise PlannerError(f"--planner {twice[0]} given more than once")
    unknown = [p for p in planners if p not in suite.planners]
    if unknown:
        raise PlannerError(
            f"--planner {unknown[0]}: not a planner of suite {suite.name}; its planners: {', '.join(suite.planners)}"
        )
    return tuple(planners)


def _solve_one(case: Problem, planner: str, options: Options):
    """(record, None) or (None, one-line error) for one case and planner (runs on a worker too)."""
    try:
        return solve(case, planner, restrict(options, planner)), None
    except PlannerError as exc:
        return None, (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)


def run_suite(
    suite: Suite,
    planners: tuple[str, ...],
    options: Options,
    scheduler=None,
    cases: int | None = None,
    on_result: Callable | None = None,
):
    """Solve the first ``cases`` cases (all: None) with each planner.

    scheduler : ``dask.distributed`` scheduler address or Client; None runs in this process
    on_result : called with each (case name, planner, record or None, error or None) as it
        arrives (progress lines)
    Returns a list of (case name, planner, record or None, error or None), case-major.
    """
    chosen = suite.cases if cases is None else suite.cases[:cases]
    jobs = [(case, p) for case in chosen for p in planners]
    report = on_result or (lambda *_: None)
    if scheduler is None:
        results = []
        for case, p in jobs:
            results.append(_solve_one(case, p, options))
            report(case.name, p, *results[-1])
    else:
        results = _run_dask(jobs, options, scheduler, report)
    return [(case.name, p, rec, err) for (case, p), (rec, err) in zip(jobs, results)]


def result_text(record, error) -> str:
    """One solve's result: peak deviation, verdict and time, or its error."""
    if record is None:
        return f"error: {error}"
    block = record["validity"]
    ok = {True: "valid", False: "invalid"}.get(block.get("valid"), "-")
    ok += not_checked_note(block) if block.get("valid") is not None else ""
    return f"{peak_deg(record):.3f} deg, {ok}, {record['solver']['solve_time_s']:.1f} s"


def progress_line(case: str, planner: str, record, error) -> str:
    """One line per solved case and planner (:func:`result_text`)."""
    return f"{case} {planner}: {result_text(record, error)}"


def _run_dask(jobs, options: Options, scheduler, report: Callable) -> list:
    from distributed import as_completed

    check_scheduler(scheduler)
    with dask_client(scheduler) as client:
        futures = [client.submit(_solve_one, case, p, options, pure=False) for case, p in jobs]
        index = {fut.key: i for i, fut in enumerate(futures)}
        results = [None] * len(jobs)
        for fut in as_completed(futures):
            i = index[fut.key]
            results[i] = fut.result()
            report(jobs[i][0].name, jobs[i][1], *results[i])
        return results


def peak_deg(record: dict) -> float:
    """Peak roll/pitch/yaw deviation of a record [deg]."""
    return float(max(abs(x) for x in record["metrics"]["max_dev_deg"]))


def _median_worst(values) -> tuple[float | None, float | None]:
    return (float(np.median(values)), float(np.max(values))) if values else (None, None)


def summary(results) -> list[dict]:
    """Per planner: cases, solved (status success), valid, peak deviation [deg] and solve
    time [s] (median and worst over the solved cases), and on how many cases its peak is
    below :data:`BASELINE`'s (when the baseline ran)."""
    base = {case: peak_deg(rec) for case, p, rec, _ in results if p == BASELINE and rec is not None}
    rows = []
    for planner in dict.fromkeys(p for _, p, _, _ in results):
        mine = [(case, rec) for case, p, rec, _ in results if p == planner]
        solved = [(case, rec) for case, rec in mine if rec is not None and rec["solver"].get("status") == "success"]
        peaks = [peak_deg(rec) for _, rec in solved]
        times = [float(rec["solver"]["solve_time_s"]) for _, rec in solved]
        compared = [(case, rec) for case, rec in solved if case in base] if planner != BASELINE else []
        rows.append(
            {
                "planner": planner,
                "cases": len(mine),
                "solved": len(solved),
                "valid": sum(rec["validity"].get("valid") is True for _, rec in solved),
                "below_baseline": sum(peak_deg(rec) < base[case] for case, rec in compared) if compared else None,
                "compared": len(compared),
                "peak_deg": _median_worst(peaks),
                "solve_time_s": _median_worst(times),
            }
        )
    return rows


def _pair(v, spec) -> str:
    return "-" if v[0] is None else f"{v[0]:{spec}} / {v[1]:{spec}}"


def summary_table(rows) -> list[str]:
    """Markdown lines of :func:`summary`'s rows."""
    out = [
        f"| planner | solved | valid | below {BASELINE} | peak dev median / worst [deg] | solve time median / worst [s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        below = "-" if r["below_baseline"] is None else f"{r['below_baseline']}/{r['compared']}"
        out.append(
            f"| {r['planner']} | {r['solved']}/{r['cases']} | {r['valid']}/{r['cases']} | {below} | "
            f"{_pair(r['peak_deg'], '.3f')} | {_pair(r['solve_time_s'], '.2f')} |"
        )
    return out


def case_table(suite: Suite, results) -> list[str]:
    """Markdown lines: per case its q_i, q_f [deg] and per planner peak deviation and verdict, or its error."""
    planners = list(dict.fromkeys(p for _, p, _, _ in results))
    by = {(case, p): (rec, err) for case, p, rec, err in results}
    out = ["| case | q_i [deg] | q_f [deg] | " + " | ".join(planners) + " |", "|---" * (3 + len(planners)) + "|"]
    for case in suite.cases:
        if (case.name, planners[0]) not in by:
            continue
        cells = [result_text(*by[(case.name, p)]) for p in planners]
        qi, qf = (np.round(np.rad2deg(q), 1).tolist() for q in (case.params.q_i, case.params.q_f))
        out.append(f"| {case.name} | {qi} | {qf} | " + " | ".join(cells) + " |")
    return out


def check_output_dir(out: Path, runs=()) -> None:
    """Refuse, before any work, an output directory that is a symlink or not a directory,
    or a place where its summary or the records of ``runs`` ((case, planner) pairs) cannot
    be written."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise PlannerError(f"--out {out}: exists and is not a directory")
    refuse_protected(out, "--out")
    check_output_file(out / "summary.md")
    if (out / "records").is_symlink():
        raise PlannerError(f"--out {out}: {out / 'records'} is a symlink; expected a directory (never written through)")
    for case, planner in runs:
        check_output_file(record_path(out, case, planner))


def record_path(out: Path, case: str, planner: str) -> Path:
    return out / "records" / f"{case}__{planner}.json"


def write_suite(suite: Suite, results, out: Path) -> list[Path]:
    """Every record under ``out/records/`` and ``out/summary.md`` (the summary and case tables)."""
    paths = [write_record(rec, record_path(out, case, p)) for case, p, rec, _ in results if rec is not None]
    text = "\n".join(
        [
            f"# Suite {suite.name}",
            "",
            suite.description,
            "",
            *summary_table(summary(results)),
            "",
            *case_table(suite, results),
            "",
        ]
    )
    paths.append(write_text_atomic(out / "summary.md", text))
    return paths
