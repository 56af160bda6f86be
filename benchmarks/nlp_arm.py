"""The full-arm NLP (planner.nlp.fullarm) on ptp-3phase / deploy-partial: time, validity, deviation.

Run: ``.venv/bin/python benchmarks/nlp_arm.py [--only ptp-3phase] [--repeats 1] [--cold]``

Each run is the planner function itself (warm start, NLP build, IPOPT over the clearance
continuation, exact integration, 1 kHz re-simulation) timed from outside,
then the record's validity block (coal and the limits on the executed samples) and its
reactionless residual. ``--cold`` uses an empty compile cache, so that the first run
includes compiling the point functions. Issue 11's targets: ptp-3phase valid with a peak
deviation <= 0.10 deg; deploy-partial valid with <= 0.3 x rns-deploy-partial's peak; solve
<= 3 s warm, <= 60 s cold.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time

from planner.errors import PlannerError
from planner.nlp.fullarm import plan
from planner.problems import load_problem
from planner.registry import Options, solve
from planner.validity import check

CASES = (("ptp-3phase", "rns-3phase"), ("deploy-partial", "rns-deploy-partial"))


def peak(rec) -> float:
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--only", choices=[c[0] for c in CASES])
    ap.add_argument("--cold", action="store_true", help="start from an empty compile cache")
    ap.add_argument("--json", help="write the numbers to this file")
    args = ap.parse_args(argv)
    if args.cold:
        os.environ["PLANNER_CACHE"] = tempfile.mkdtemp(prefix="planner-cold-")
    print(f"cores: {os.cpu_count()}  repeats: {args.repeats}")
    rows = []
    for prob, warm in (c for c in CASES if args.only in (None, c[0])):
        problem = load_problem(prob)
        robot = problem.load_robot()
        base = solve(problem, warm)
        times, rec, error = [], None, None
        for _ in range(args.repeats):
            start = time.perf_counter()
            try:
                rec = plan(problem, robot, Options(), name="nlp-arm", warm=warm)
            except PlannerError as exc:
                error = str(exc)
                break
            times.append(time.perf_counter() - start)
        row = {"problem": prob, "warm_start": warm, "rns_peak_dev_deg": peak(base)}
        if error:
            row["error"] = error
        else:
            block = check(rec, robot, problem.resolved_limits(robot))
            row.update(
                wall_median_s=statistics.median(times),
                wall_s=times,
                ipopt_time_s=rec["solver"]["ipopt_time_s"],
                iterations=rec["solver"]["iterations"],
                return_status=rec["solver"]["return_status"],
                clearance_rows=rec["metrics"]["clearance_rows"],
                peak_dev_deg=peak(rec),
                dev_ratio_vs_rns=peak(rec) / peak(base),
                max_reactionless_residual=rec["metrics"]["max_reactionless_residual"],
                valid=block["valid"],
                violations=block["violations"],
                min_clearance_m=block["min_clearance_m"],
                durations_s=[p["t1"] - p["t0"] for p in rec["phases"]],
            )
        rows.append(row)
        print(json.dumps(row, indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
