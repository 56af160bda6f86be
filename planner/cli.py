"""Command line: ``planner info|list|solve|compare|suite|report|animate|plot|export|reference``.

Errors caused by input or by a failed solve print one line on stderr and exit with
status 2; bad input leaves no output file behind, and a failed NLP solve writes, with
``--out``, only the record of its best iterate (``solver.success`` false).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import sys
from pathlib import Path

import numpy as np

from planner import solving
from planner import suite as st
from planner.animate import animate
from planner.arguments import PROG, OneLineParser, refuse_empty
from planner.errors import PlannerError, SolverError
from planner.exit_status import flush_stdout, run_command
from planner.figures import check_plot_dir, write_figures
from planner.info import generic_rank, limit_lines, mwm_rank, regular_configuration
from planner.ipopt_options import parse_pair
from planner.model.robot import load_robot
from planner.model.validity import check_joint_limits, not_checked_note
from planner.options import FLAGS, Options, given_options
from planner.planners.nlp.failure import invalid_advice
from planner.planners.nlp.settings import ARM_OBJECTIVES
from planner.problems import list_problems, load_problem
from planner.record import check_output_file, refuse_protected, write_record
from planner.record_commands import add_record_commands, animate_records
from planner.registry import ANALYSES, APPLICABLE, restrict, takers
from planner.report.build import run_report
from planner.report.plots import plot_compare, plot_record
from planner.report.reference_update import update_reference
from planner.report.tables import print_table


def _options(args):
    return Options(
        wheels=getattr(args, "wheels", False),
        objective=getattr(args, "objective", None),
        grid=getattr(args, "grid", None),
        scheduler=getattr(args, "scheduler", None),
        ipopt=tuple(parse_pair(text) for text in getattr(args, "ipopt", None) or ()),
        warm_start=getattr(args, "warm_start", None),
        verbose=getattr(args, "verbose", False),
        progress=not getattr(args, "quiet", False) and sys.stderr.isatty(),  # progress bars: on a terminal only
        # a progress line of each IPOPT solve: on a terminal in place, else every few seconds
        solver_progress=getattr(args, "solver_progress", False) and not getattr(args, "quiet", False),
    )


def cmd_info(args) -> int:
    robot = load_robot(args.robot)
    if args.q is not None and args.q_deg is not None:
        raise PlannerError("give either --q or --q-deg, not both")
    given = args.q is not None or args.q_deg is not None
    generic = generic_rank(robot)
    if args.q is not None:
        q = robot.check_q(args.q, "--q")
    elif args.q_deg is not None:
        q = np.deg2rad(robot.check_q(args.q_deg, "--q-deg"))
    else:
        q = regular_configuration(robot, generic)
    if given:
        check_joint_limits(robot, robot.lower, robot.upper, q, "--q" if args.q is not None else "--q-deg", ".6g")
    mw, mwm = robot.momentum_matrices(q)
    sv = np.linalg.svd(mwm, compute_uv=False)
    if mwm_rank(sv) < generic:
        print(
            f"planner: warning: M~_wm is singular at q = {np.round(np.rad2deg(q), 3).tolist()} deg "
            f"(singular values {np.array2string(sv, precision=3)} kg m^2): the RNS dimension there is not "
            f"the generic n - {generic}",
            file=sys.stderr,
        )
    svp = np.linalg.svd(mwm[:, robot.positioning_index], compute_uv=False)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    print(f"robot        {robot.name}  ({robot.urdf})")
    print(f"total mass   {robot.mass:.2f} kg")
    print(
        "bodies       "
        + ", ".join(f"{robot.model.names[j]}:{robot.model.inertias[j].mass:g}" for j in range(1, robot.model.njoints))
    )
    print(f"arm joints   {', '.join(robot.arm_joints)}  (n = {robot.n})")
    print(f"positioning  {', '.join(robot.positioning_joints)}")
    print(f"wrist        {', '.join(robot.wrist_joints) or '-'}")
    print(
        f"wheels       {', '.join(robot.wheel_joints) or '-'}  spin inertia {np.round(robot.wheel_spin_inertia, 4).tolist() if robot.nr else '-'} kg m^2"
    )
    print(f"frames       {', '.join(robot.frames) or '-'}  (every link; end effector {robot.end_effector})")
    print("\n".join(limit_lines(robot)))
    note = "" if given else "  (default: the first non-singular of q = 0 and seeded configurations within the limits)"
    print(f"q [deg]      {np.round(np.rad2deg(q), 3).tolist()}{note}")
    print(
        f"RNS dim      {robot.n - rank} (arm), {len(robot.positioning_joints) - int(np.sum(svp > 1e-10 * svp[0]))} (positioning)"
    )
    print(f"sv(M~_wm)    {np.array2string(sv, precision=4)} kg m^2")
    print(f"sv(M~_wm,P)  {np.array2string(svp, precision=4)} kg m^2")
    print(f"M~_w diag    {np.array2string(np.diag(mw), precision=2)} kg m^2")
    return 0


def cmd_list(args) -> int:
    for name in list_problems():
        prob = load_problem(name)
        planners = ", ".join(f"{p}*" if p == prob.default_planner else p for p in prob.planners)
        print(f"{name:24s} {planners}")
        if prob.description:
            print(f"{'':24s} {prob.description}")
    print("(* default planner)")
    return 0


def cmd_solve(args) -> int:

    prob = load_problem(args.problem)
    options = _options(args)
    if args.out:
        check_output_file(args.out)
        refuse_protected(args.out, "--out")
        if Path(args.out).resolve() in prob.input_files():
            raise PlannerError(f"--out {args.out}: is an input of {prob.name}; expected another path for the record")
        if args.plot and Path(args.out).resolve() == Path(args.plot).resolve():
            raise PlannerError(f"--out {args.out}: is also the --plot directory; expected a file path for the record")
    check_plot_dir(args.plot)
    try:
        record = solving.solve(prob, args.planner, options, warn=functools.partial(print, file=sys.stderr))
    except SolverError as exc:
        _write_failed(exc, args.out)
        raise
    print_table([record])
    flush_stdout()  # before any file: a stdout that cannot take the table leaves none behind
    paths = []
    if args.plot:  # the figures first: a failed plot must leave an earlier --out file as it was
        paths = write_figures(plot_record, args.plot, record, prob)
    if args.out:
        try:
            write_record(record, args.out)
        except BaseException:
            for path in paths:  # no figures without their record
                Path(path).unlink(missing_ok=True)
            raise
    for path in [*paths, *([args.out] if args.out else [])]:
        print(f"wrote {path}")
    return _validity_status([record], args.strict)


def _write_failed(exc: SolverError, out) -> None:
    """With ``--out``, the record of a failed solve's best iterate (``solver.success`` false,
    with its validity block), when the planner made one; the error line then says so."""
    record = exc.record
    if not out or record is None:
        return
    write_record(record, out)
    valid = ("valid" if record["validity"].get("valid") else "not valid") + not_checked_note(record["validity"])
    exc.args = (f"{exc.args[0]}; wrote its best iterate to {out} (solver.success false, {valid})",)


def _validity_status(records, strict: bool) -> int:
    """One stderr line per physically invalid plan; exit status 3 under ``--strict``, else 0."""
    invalid = [r for r in records if r.get("validity", {}).get("valid") is False]
    for r in invalid:
        lines = r["validity"]["violations"]
        advice = invalid_advice(r)
        print(
            f"planner: warning: {r['planner']} on {r['problem']} is not physically valid "
            f"({len(lines)} violation(s)): {'; '.join(lines)}{f' ({advice})' if advice else ''}",
            file=sys.stderr,
        )
    return 3 if strict and invalid else 0


def _refuse_unused(options, planners, what: str) -> None:
    """Refuse a run option that none of ``planners`` takes (``what`` names the problem or suite)."""
    for name in given_options(options):
        if not any(name in APPLICABLE[p] for p in planners):
            raise PlannerError(
                f"{FLAGS[name]} applies to none of {what}'s planners ({', '.join(planners)}); "
                f"it applies to: {', '.join(takers(name)) or 'none'}"
            )


def _compared(prob, planners, skip) -> list[str]:
    """The planners ``compare`` runs: ``--planner`` ones (default every planner of the
    problem) but the ``--skip`` ones; each name must be one of the problem's."""
    for flag, names in (("--planner", planners), ("--skip", skip)):
        for name in names or ():
            if name not in prob.planners:
                raise PlannerError(
                    f"{flag} {name}: not a planner of {prob.name}; its planners: {', '.join(prob.planners)}"
                )
    chosen = [n for n in (planners or prob.planners) if n not in (skip or ())]
    if not chosen:
        raise PlannerError(f"--skip: leaves none of {prob.name}'s planners to compare")
    return list(dict.fromkeys(chosen))


def cmd_compare(args) -> int:

    prob = load_problem(args.problem)
    names = _compared(prob, args.planner, args.skip)
    options = _options(args)
    check_plot_dir(args.plot)
    if args.out:
        check_plot_dir(args.out, "--out")
    if args.plot and set(names) & ANALYSES:  # its figures overlay trajectories
        raise PlannerError(f"compare --plot: {prob.name}'s planners are analyses; their figures: planner solve --plot")
    _refuse_unused(options, names, prob.name)
    robot = prob.load_robot()
    solving.check_wheels(prob, robot, options)
    if warning := solving.limits_warning(prob, robot, names, options):
        print(warning, file=sys.stderr)
    records, failed = [], {}
    for name in names:
        try:
            records.append(solving.solve(prob, name, restrict(options, name)))
        except PlannerError as exc:  # the other planners' rows are still shown
            failed[name] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            records.append(_failed_row(name, failed[name]))
    if said := dict.fromkeys(filter(None, (solving.picked_line(prob, r) for r in records))):
        print(*said, sep="\n", file=sys.stderr)  # what the planners picked, once
    print(f"problem {prob.name}")
    print_table(records)
    flush_stdout()
    records = [r for r in records if r["planner"] not in failed]
    for rec in records if args.out else ():
        name = f"{prob.name}__{rec['planner']}{'__rw' if rec.get('mode') == 'rw' else ''}.json"
        print(f"wrote {write_record(rec, Path(args.out) / name)}")
    if args.plot and records:
        for path in write_figures(plot_compare, args.plot, records, prob):
            print(f"wrote {path}")
    status = _validity_status(records, args.strict)
    if failed:
        causes = "; ".join(c if c.startswith(f"{n}:") else f"{n}: {c}" for n, c in failed.items())
        raise PlannerError(f"compare {prob.name}: {len(failed)} planner(s) failed: {causes}")
    return status


def _failed_row(planner: str, error: str) -> dict:
    """A table row of a planner that failed: its name and its one-line error."""
    return {"planner": planner, "mode": "-", "metrics": {}, "solver": {"status": f"error: {error}"}}


def cmd_suite(args) -> int:
    suite = st.load_suite(args.suite)
    out = Path(args.out or f"results/suites/{suite.name}")
    planners = st.select_planners(suite, args.planner)
    # --scheduler distributes the cases here; it is no run option of the planners
    options = dataclasses.replace(_options(args), scheduler=None)
    _refuse_unused(options, planners, f"suite {suite.name}")
    if args.scheduler is not None:
        st.check_scheduler(args.scheduler)
    if args.cases is not None and not 1 <= args.cases <= len(suite.cases):
        raise PlannerError(f"--cases: expected 1 to {len(suite.cases)} (the suite's cases), got {args.cases}")
    st.check_output_dir(out, [(case.name, p) for case in suite.cases[: args.cases] for p in planners])

    def show(*result):
        if not args.quiet:
            print(st.progress_line(*result), file=sys.stderr, flush=True)

    results = st.run_suite(suite, planners, options, args.scheduler, args.cases, show)
    print(f"suite {suite.name}: {len(results) // len(planners)} cases")
    print("\n".join(st.summary_table(st.summary(results))))
    paths = st.write_suite(suite, results, out)
    print(f"wrote {len(paths) - 1} records and {paths[-1]}")
    status = _validity_status([r for _, _, r, _ in results if r is not None], args.strict)
    return 3 if args.strict and any(err is not None for *_, err in results) else status


def cmd_report(args) -> int:
    run_report(Path(args.out), full=args.full, progress=not args.quiet)
    return 0


def cmd_animate(args) -> int:
    if args.record:
        given = [f for f, v in (("PROBLEM", args.problem), ("--planner", args.planner), ("--wheels", args.wheels)) if v]
        if given:
            raise PlannerError(f"animate --record: shows saved records as they are; {given[0]} does not apply")
        path = animate_records(args.record, args.out)
    elif args.problem is None:
        raise PlannerError("animate: expected a PROBLEM to solve, or saved records with --record RECORD")
    else:
        path = animate(args.problem, args.planner, args.out, wheels=args.wheels, progress=not args.quiet)
    print(f"wrote {path}")
    return 0


def cmd_reference(args) -> int:
    update_reference(only=args.only, progress=not args.quiet)
    return 0


def _run_flags(s) -> None:
    """The run options of solve and compare."""
    s.add_argument("--wheels", action="store_true", help="RW mode: wheels hold the base (eq. 26)")
    s.add_argument("--objective", choices=ARM_OBJECTIVES, help="NLP objective")
    s.add_argument("--grid", type=int, help="sweep points per joint (small runs)")
    s.add_argument("--scheduler", help="dask.distributed scheduler address for sweeps")
    s.add_argument("--ipopt", metavar="KEY=VALUE", action="append", help="IPOPT option (repeatable)")
    s.add_argument(
        "--warm-start",
        metavar="RECORD",
        help="NLP planners: start from this record's plan of the same motion, re-timed to the problem's duration",
    )
    s.add_argument("--plot", metavar="DIR", help="write PNG figures to DIR")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.add_argument("--verbose", action="store_true", help="NLP planners: IPOPT's own log, on stderr")
    s.add_argument("--strict", action="store_true", help="exit with status 3 when a plan is not physically valid")
    s.set_defaults(solver_progress=True)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=PROG, description="Reactionless motion planning for free-floating space robots.")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("info", help="robot masses, joint groups, RNS dimension, M~_wm singular values")
    s.add_argument("robot", nargs="?", default="ets7-7dof", help="robot name under problems/robots/ or URDF path")
    s.add_argument("--q", type=float, nargs="+", help="arm angles [rad]")
    s.add_argument("--q-deg", type=float, nargs="+", help="arm angles [deg]")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("list", help="named problems and the planners that apply")
    s.set_defaults(func=cmd_list)

    s = sub.add_parser("solve", help="solve a named problem with one planner")
    s.add_argument("problem", help="problem name or TOML path")
    s.add_argument("--planner", help="planner name (default: the problem's default planner)")
    s.add_argument("--out", help="write the result record (JSON)")
    _run_flags(s)
    s.set_defaults(func=cmd_solve)

    s = sub.add_parser("compare", help="run every applicable planner and print one table")
    s.add_argument("problem")
    s.add_argument("--planner", action="append", help="only this planner (repeatable; default: every planner)")
    s.add_argument("--skip", action="append", metavar="PLANNER", help="leave this planner out (repeatable)")
    s.add_argument("--out", metavar="DIR", help="write one record a planner: DIR/PROBLEM__PLANNER.json")
    _run_flags(s)
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("suite", help="solve every case of a problem suite (problems/suites/) and table them")
    s.add_argument("suite", help="suite name or TOML path")
    s.add_argument("--planner", action="append", help="planner name (repeatable; default: the suite's planners)")
    s.add_argument("--cases", type=int, help="solve only the first N cases (small runs)")
    s.add_argument("--scheduler", help="dask.distributed scheduler address: solve the cases on its workers")
    s.add_argument("--objective", choices=ARM_OBJECTIVES, help="NLP objective")
    s.add_argument("--ipopt", metavar="KEY=VALUE", action="append", help="IPOPT option (repeatable)")
    s.add_argument("--out", help="output directory (default results/suites/NAME)")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.add_argument(
        "--strict", action="store_true", help="exit with status 3 when a plan is not physically valid or a solve failed"
    )
    s.set_defaults(func=cmd_suite)

    s = sub.add_parser("report", help="run every problem and planner; write an HTML and Markdown report")
    s.add_argument("--out", default="results/report", help="output directory")
    s.add_argument("--full", action="store_true", help="full-size sweeps (6.25e6 configurations)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("animate", help="solve planners of a problem (or read records); write a 3D view (one HTML file)")
    s.add_argument("problem", nargs="?", help="problem name or TOML path")
    s.add_argument("--record", action="append", metavar="RECORD", help="show this saved record (repeatable; no solve)")
    s.add_argument(
        "--planner", action="append", help="planner name (repeatable: side by side; default: the default planner)"
    )
    s.add_argument("--out", required=True, metavar="FILE.html", help="the view to write")
    s.add_argument("--wheels", action="store_true", help="RW mode: wheels hold the base (eq. 26)")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=cmd_animate)

    add_record_commands(sub)

    s = sub.add_parser("reference", help="regression reference data")
    rs = s.add_subparsers(dest="action", required=True)
    u = rs.add_parser("update", help="re-solve and rewrite results/reference/")
    u.add_argument("--only", nargs="+", metavar="ENTRY", help="problem[/planner[[variant]]] entries to update")
    u.add_argument("--quiet", action="store_true")
    u.set_defaults(func=cmd_reference)
    return p


def main(argv=None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    args = build_parser().parse_args(argv)

    def command() -> int:
        refuse_empty(args)
        return args.func(args)

    return run_command(command)


if __name__ == "__main__":
    sys.exit(main())
