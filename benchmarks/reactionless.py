"""nlp-reactionless: which durations a fully reactionless q_i -> q_f reaches (issue 16's study).

Run: ``.venv/bin/python benchmarks/reactionless.py [--durations 120 90 60] [--cases N] [--json FILE]``

For ptp-3phase's q_i, q_f (tests/data/ptp-reactionless.toml) and, with ``--cases N``, the
first N cases of ``problems/suites/ptp-random.toml``, the planner runs once per duration
through the registry (``solve_time_s`` is the registry's span, as for every planner). A
duration counts as reached when IPOPT ends with Solve_Succeeded, the plan is valid and the
record ends within 1e-4 rad of q_f; the table gives per case the shortest duration
reached, and per run the status, end error (before and after the landing steps), joint
travel, T_sum and solve time. Each solve takes tens of minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

from planner.errors import PlannerError
from planner.problems import load_problem
from planner.registry import solve
from planner.suite import load_suite

PROBLEM = Path(__file__).resolve().parents[1] / "tests" / "data" / "ptp-reactionless.toml"
END_TOL_RAD = 1e-4


def _cases(n: int) -> list:
    """(name, q_i, q_f) of ptp-3phase's motion and of the first n ptp-random cases."""
    base = load_problem(PROBLEM)
    out = [("ptp-3phase", base.params.q_i, base.params.q_f)]
    if n:
        out += [(c.name, c.params.q_i, c.params.q_f) for c in load_suite("ptp-random").cases[:n]]
    return out


def _run(name: str, q_i, q_f, duration: float) -> dict:
    base = load_problem(PROBLEM)
    params = dataclasses.replace(base.params, q_i=tuple(q_i), q_f=tuple(q_f), duration=float(duration))
    row = {"case": name, "duration_s": duration}
    try:
        rec = solve(dataclasses.replace(base, params=params), "nlp-reactionless")
    except PlannerError as exc:  # a failed stage: IPOPT's status is in the message
        return {**row, "status": str(exc).splitlines()[0], "reached": False}
    m = rec["metrics"]
    row.update(
        status=rec["solver"]["return_status"],
        valid=rec["validity"]["valid"],
        final_joint_error_rad=m["final_joint_error_rad"],
        landing_error_before_rad=m["landing_error_before_rad"],
        joint_travel_rad=m["joint_travel_rad"],
        T_sum=m["T_sum"],
        peak_dev_deg=max(abs(x) for x in m["max_dev_deg"]),
        iterations=rec["solver"]["iterations"],
        solve_time_s=rec["solver"]["solve_time_s"],
    )
    row["reached"] = row["status"] == "Solve_Succeeded" and row["valid"] and row["final_joint_error_rad"] <= END_TOL_RAD
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[120.0], help="[s], tried in this order")
    ap.add_argument("--cases", type=int, default=0, help="also the first N ptp-random cases")
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args(argv)
    print(f"cores: {os.cpu_count()}  durations: {args.durations}")
    rows = []
    for name, q_i, q_f in _cases(args.cases):
        for duration in args.durations:
            rows.append(_run(name, q_i, q_f, duration))
            print(json.dumps(rows[-1]), flush=True)
    print(
        f"\n{'case':16s} {'T [s]':>6s} {'reached':>7s} {'end err [rad]':>13s} {'travel [rad]':>12s} {'solve [s]':>9s} status"
    )
    for r in rows:
        print(
            f"{r['case']:16s} {r['duration_s']:6.0f} {str(r['reached']):>7s} {r.get('final_joint_error_rad', float('nan')):13.3g} "
            f"{r.get('joint_travel_rad', float('nan')):12.1f} {r.get('solve_time_s', float('nan')):9.0f} {r['status']}"
        )
    print("\nshortest duration reached per case")
    for name in dict.fromkeys(r["case"] for r in rows):
        reached = [r["duration_s"] for r in rows if r["case"] == name and r["reached"]]
        print(f"{name:16s} {min(reached):.0f} s" if reached else f"{name:16s} none of {args.durations}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
