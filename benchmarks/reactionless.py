"""nlp-reactionless: which durations a fully reactionless q_i -> q_f reaches (issue 16's study).

Run: ``.venv/bin/python benchmarks/reactionless.py [--durations 120 90 60] [--cases N]
[--only CASE ...] [--start RECORD] [--json FILE] [--records DIR]``

For ptp-3phase's q_i, q_f (problems/ptp-reactionless.toml) and, with ``--cases N``, the
first N cases of ``problems/suites/ptp-random.toml``, the planner runs through the
registry (``solve_time_s`` is the registry's span, as for every planner) once per
duration, longest first: the first duration from joint interpolation (the coupling
continuation), each shorter one from the last plan that reached a duration, re-timed
(``--warm-start``, planner.planners.nlp.retime). A duration counts as reached when IPOPT ends with
Solve_Succeeded, the plan is valid and the record ends within 1e-4 rad of q_f; a case
stops at its first duration not reached. ``--start RECORD``: a saved record of the first
case at the first duration (e.g. the named problem's plan), used instead of solving it
again (its row says so). The first solve of a case takes about 40 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

from planner.errors import PlannerError
from planner.options import Options
from planner.planners.nlp.pointtopoint import END_TOL_RAD
from planner.problems import load_problem
from planner.record import read_record, write_record
from planner.solving import solve
from planner.suite import load_suite

PROBLEM = "ptp-reactionless"


def _cases(n: int) -> list:
    """(name, q_i, q_f) of ptp-3phase's motion and of the first n ptp-random cases."""
    base = load_problem(PROBLEM)
    out = [("ptp-3phase", base.params.q_i, base.params.q_f)]
    if n:
        out += [(c.name, c.params.q_i, c.params.q_f) for c in load_suite("ptp-random").cases[:n]]
    return out


def _row(name: str, duration: float, rec: dict, source: str) -> dict:
    m, s = rec["metrics"], rec["solver"]
    row = {
        "case": name,
        "duration_s": duration,
        "from": source,
        "status": s["return_status"],
        "valid": rec["validity"]["valid"],
        "violations": rec["validity"]["violations"][:3],
        "final_joint_error_rad": m["final_joint_error_rad"],
        "landing_error_before_rad": m["landing_error_before_rad"],
        "joint_travel_rad": m["joint_travel_rad"],
        "T_sum": m["T_sum"],
        "peak_dev_deg": max(abs(x) for x in m["max_dev_deg"]),
        "max_reactionless_residual": m["max_reactionless_residual"],
        "iterations": s["iterations"],
        "solve_time_s": s["solve_time_s"],
    }
    row["reached"] = row["status"] == "Solve_Succeeded" and row["valid"] and row["final_joint_error_rad"] <= END_TOL_RAD
    return row


def _run(name: str, q_i, q_f, duration: float, warm: str | None) -> tuple[dict, dict | None]:
    base = load_problem(PROBLEM)
    params = dataclasses.replace(base.params, q_i=tuple(q_i), q_f=tuple(q_f), duration=float(duration))
    start = time.perf_counter()
    try:
        rec = solve(dataclasses.replace(base, params=params), "nlp-reactionless", Options(warm_start=warm))
    except PlannerError as exc:  # a failed solve: IPOPT's status is in the message
        row = {"case": name, "duration_s": duration, "from": warm or "joint interpolation"}
        return {
            **row,
            "status": str(exc).splitlines()[0],
            "reached": False,
            "wall_s": time.perf_counter() - start,
        }, None
    return _row(name, duration, rec, warm or "joint interpolation"), rec


def _table(rows: list[dict], durations) -> None:
    print(
        f"\n{'case':16s} {'T [s]':>6s} {'reached':>7s} {'end err [rad]':>13s} {'travel [rad]':>12s} "
        f"{'iters':>6s} {'solve [s]':>9s} status"
    )
    for r in rows:
        print(
            f"{r['case']:16s} {r['duration_s']:6.0f} {str(r['reached']):>7s} "
            f"{r.get('final_joint_error_rad', float('nan')):13.3g} {r.get('joint_travel_rad', float('nan')):12.1f} "
            f"{r.get('iterations', -1):6d} {r.get('solve_time_s', float('nan')):9.0f} {r['status']}"
        )
    print("\nshortest duration reached per case")
    for name in dict.fromkeys(r["case"] for r in rows):
        reached = [r["duration_s"] for r in rows if r["case"] == name and r["reached"]]
        print(f"{name:16s} {min(reached):.0f} s" if reached else f"{name:16s} none of {list(durations)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[120.0], help="[s], longest first")
    ap.add_argument("--cases", type=int, default=0, help="also the first N ptp-random cases")
    ap.add_argument("--only", nargs="+", help="run only these cases (names as in the table)")
    ap.add_argument("--start", help="a record of the first case at the first duration (not solved again)")
    ap.add_argument("--json", help="write the rows to this file")
    ap.add_argument("--records", help="keep every plan's record in this directory")
    args = ap.parse_args(argv)
    durations = sorted(args.durations, reverse=True)
    keep = Path(args.records or tempfile.mkdtemp(prefix="reactionless-study-"))
    keep.mkdir(parents=True, exist_ok=True)
    print(f"cores: {os.cpu_count()}  durations: {durations}  records: {keep}", flush=True)
    rows = []
    cases = [c for c in _cases(args.cases) if not args.only or c[0] in args.only]
    for k, (name, q_i, q_f) in enumerate(cases):
        warm = None
        for j, duration in enumerate(durations):
            if k == 0 and j == 0 and args.start:
                row, rec = _row(name, duration, read_record(args.start), f"saved record {args.start}"), None
                path = Path(args.start)
            else:
                row, rec = _run(name, q_i, q_f, duration, warm)
                path = keep / f"{name}_{duration:g}s.json"
                if rec is not None:
                    write_record(rec, path)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if not row["reached"]:
                break
            warm = str(path)
    _table(rows, durations)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
