"""Command line: ``planner info|list|solve|compare|report|reference``.

Errors caused by input or by a failed solve print one line on stderr and exit with
status 2; no output file is left behind.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .errors import PlannerError
from .validity import clearance_text, verdict


def _ipopt_pair(text: str):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--ipopt expects KEY=VALUE, got '{text}'")
    key, val = text.split("=", 1)
    for cast in (int, float):
        try:
            return key, cast(val)
        except ValueError:
            pass
    return key, val


def _options(args):
    from .registry import Options

    return Options(
        wheels=getattr(args, "wheels", False),
        objective=getattr(args, "objective", None),
        grid=getattr(args, "grid", None),
        scheduler=getattr(args, "scheduler", None),
        ipopt=tuple(getattr(args, "ipopt", None) or ()),
        progress=not getattr(args, "quiet", False),
    )


def cmd_info(args) -> int:
    from .robot import load_robot

    robot = load_robot(args.robot)
    if args.q is not None and args.q_deg is not None:
        raise PlannerError("give either --q or --q-deg, not both")
    q = np.zeros(robot.n)
    if args.q is not None:
        q = robot.check_q(args.q, "--q")
    elif args.q_deg is not None:
        q = np.deg2rad(robot.check_q(args.q_deg, "--q-deg"))
    mw, mwm = robot.momentum_matrices(q)
    sv = np.linalg.svd(mwm, compute_uv=False)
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
    print(f"frames       {', '.join(robot.frames) or '-'}")
    print(f"q [deg]      {np.round(np.rad2deg(q), 3).tolist()}")
    print(
        f"RNS dim      {robot.n - rank} (arm), {len(robot.positioning_joints) - int(np.sum(svp > 1e-10 * svp[0]))} (positioning)"
    )
    print(f"sv(M~_wm)    {np.array2string(sv, precision=4)} kg m^2")
    print(f"sv(M~_wm,P)  {np.array2string(svp, precision=4)} kg m^2")
    print(f"M~_w diag    {np.array2string(np.diag(mw), precision=2)} kg m^2")
    return 0


def cmd_list(args) -> int:
    from .problems import list_problems, load_problem

    for name in list_problems():
        prob = load_problem(name)
        planners = ", ".join(f"{p}*" if p == prob.default_planner else p for p in prob.planners)
        print(f"{name:24s} {planners}")
        if prob.description:
            print(f"{'':24s} {prob.description}")
    print("(* default planner)")
    return 0


def cmd_solve(args) -> int:
    from .problems import load_problem
    from .record import write_record
    from .registry import solve

    prob = load_problem(args.problem)
    record = solve(prob, args.planner, _options(args))
    if args.out:
        write_record(record, args.out)
    if args.plot:
        from .plots import plot_record

        for path in plot_record(record, prob, args.plot):
            print(f"wrote {path}")
    _print_table([record])
    if args.out:
        print(f"wrote {args.out}")
    return _validity_status([record], args.strict)


def _validity_status(records, strict: bool) -> int:
    """One stderr line per physically invalid plan; exit status 3 under ``--strict``, else 0."""
    invalid = [r for r in records if r.get("validity", {}).get("valid") is False]
    for r in invalid:
        lines = r["validity"]["violations"]
        print(
            f"planner: warning: {r['planner']} on {r['problem']} is not physically valid "
            f"({len(lines)} violation(s)): {'; '.join(lines)}",
            file=sys.stderr,
        )
    return 3 if strict and invalid else 0


def _fmt(v, spec=".4g"):
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return "/".join(_fmt(x, ".3g") for x in v)
    return format(v, spec)


def _print_analysis(record) -> None:
    """Scalar figures of an analysis record (sweeps and energy tables carry no trajectory)."""
    print(f"{record['problem']} / {record['planner']}")
    for key, val in record["metrics"].items():
        if val is not None and not isinstance(val, (list, dict)):
            print(f"  {key:28s} {_fmt(val, '.6g')}")
    print(f"  {'solve_time_s':28s} {_fmt(record['solver'].get('solve_time_s'), '.3f')}")


def _print_table(records) -> None:
    analyses = [r for r in records if r.get("mode") == "analysis"]
    for r in analyses:
        _print_analysis(r)
    records = [r for r in records if r.get("mode") != "analysis"]
    if not records:
        return
    head = [
        "planner",
        "mode",
        "max dev r/p/y [deg]",
        "final dev r/p/y [deg]",
        "T_sum",
        "T_max",
        "max RW tau",
        "RL resid",
        "time [s]",
        "status",
        "valid",
        "clearance",
    ]
    rows = []
    for r in records:
        m, s = r["metrics"], r["solver"]
        rows.append(
            [
                r["planner"],
                r.get("mode", "-"),
                _fmt(m.get("max_dev_deg")),
                _fmt(m.get("final_dev_deg")),
                _fmt(m.get("T_sum")),
                _fmt(m.get("T_max")),
                _fmt(m.get("max_rw_torque")),
                _fmt(m.get("max_reactionless_residual"), ".2e"),
                _fmt(s.get("solve_time_s"), ".3f"),
                s.get("status", "-"),
                verdict(r.get("validity")),
                clearance_text(r.get("validity")),
            ]
        )
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for row in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)))


def cmd_compare(args) -> int:
    from .problems import load_problem
    from .registry import solve

    prob = load_problem(args.problem)
    records = [solve(prob, name, _options(args)) for name in prob.planners]
    print(f"problem {prob.name}")
    _print_table(records)
    if args.plot:
        from .plots import plot_compare

        for path in plot_compare(records, prob, args.plot):
            print(f"wrote {path}")
    return _validity_status(records, args.strict)


def cmd_report(args) -> int:
    from .report import run_report

    run_report(Path(args.out), full=args.full, progress=not args.quiet)
    return 0


def cmd_reference(args) -> int:
    from .reference import update_reference

    update_reference(only=args.only, progress=not args.quiet)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="planner", description="Reactionless motion planning for free-floating space robots."
    )
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("info", help="robot masses, joint groups, RNS dimension, M~_wm singular values")
    s.add_argument("robot", nargs="?", default="ets7-7dof", help="robot name under problems/robots/ or URDF path")
    s.add_argument("--q", type=float, nargs="+", help="arm angles [rad]")
    s.add_argument("--q-deg", type=float, nargs="+", help="arm angles [deg]")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("list", help="named problems and the planners that apply")
    s.set_defaults(func=cmd_list)

    def run_flags(s):
        s.add_argument("--wheels", action="store_true", help="RW mode: wheels hold the base (eq. 26)")
        s.add_argument("--objective", choices=["attitude", "energy"], help="NLP objective")
        s.add_argument("--grid", type=int, help="sweep points per joint (small runs)")
        s.add_argument("--scheduler", help="dask.distributed scheduler address for sweeps")
        s.add_argument("--ipopt", type=_ipopt_pair, action="append", help="IPOPT option KEY=VALUE (repeatable)")
        s.add_argument("--plot", metavar="DIR", help="write PNG figures to DIR")
        s.add_argument("--quiet", action="store_true", help="no progress output")
        s.add_argument("--strict", action="store_true", help="exit with status 3 when a plan is not physically valid")

    s = sub.add_parser("solve", help="solve a named problem with one planner")
    s.add_argument("problem", help="problem name or TOML path")
    s.add_argument("--planner", help="planner name (default: the problem's default planner)")
    s.add_argument("--out", help="write the result record (JSON)")
    run_flags(s)
    s.set_defaults(func=cmd_solve)

    s = sub.add_parser("compare", help="run every applicable planner and print one table")
    s.add_argument("problem")
    run_flags(s)
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("report", help="run every problem and planner; write an HTML and Markdown report")
    s.add_argument("--out", default="results/report", help="output directory")
    s.add_argument("--full", action="store_true", help="full-size sweeps (6.25e6 configurations)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("reference", help="regression reference data")
    rs = s.add_subparsers(dest="action", required=True)
    u = rs.add_parser("update", help="re-solve and rewrite results/reference/")
    u.add_argument("--only", nargs="*", help="problem/planner entries to update")
    u.add_argument("--quiet", action="store_true")
    u.set_defaults(func=cmd_reference)
    return p


def main(argv=None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PlannerError as exc:
        print(f"planner: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("planner: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: stop quietly
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
