"""nlp-3phase / nlp-deploy: solve time (median of 5), costs, deviations vs RNS, mesh doubling.

Run: ``.venv/bin/python benchmarks/nlp.py [--repeats 5] [--no-mesh] [--cold]``

For each problem and objective the planner runs ``repeats`` times through the registry;
``solve_time_s`` is the registry's span (warm start + NLP build + IPOPT + re-simulation),
the same span as every other planner's; ``ipopt_time_s`` is IPOPT's own wall time over
the continuation stages. The first run of a structure compiles the robot's point
function (cached afterwards, see planner.model.codegen); ``--cold`` uses an empty cache so
that the first run shows that cost. Then one table shows the trade-off between the
objectives against the RNS planner, and one the change of the optimal cost when every
phase's mesh is doubled in the same control space (``[nlp] refine = 1``: the
transcription's error; issue 11's target <= 1 %) and, with ``--controls``, when the
control grid is doubled too (``intervals`` x 2: a larger control space, whose optimum is
lower). Target (SPEC): solve <= 3 s warm on 2 cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import tempfile
import time

from planner.options import Options
from planner.problems import load_problem
from planner.solving import solve

CASES = (("ptp-3phase", "nlp-3phase", "rns-3phase"), ("deploy-partial", "nlp-deploy", "rns-deploy-partial"))


def peak(rec) -> float:
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-mesh", action="store_true", help="skip the mesh-doubling solves")
    ap.add_argument("--controls", action="store_true", help="also solve with the control grid doubled")
    ap.add_argument("--json", help="write the numbers to this file")
    ap.add_argument("--only", choices=[c[0] for c in CASES], help="one problem only")
    ap.add_argument("--objective", choices=["attitude", "energy"], help="one objective only")
    ap.add_argument("--cold", action="store_true", help="start from an empty compile cache")
    args = ap.parse_args(argv)
    if args.cold:
        os.environ["PLANNER_CACHE"] = tempfile.mkdtemp(prefix="planner-cold-")
    print(f"cores: {os.cpu_count()}  repeats: {args.repeats}")
    results = []
    cases = [c for c in CASES if args.only in (None, c[0])]
    for prob, planner, rns in cases:
        problem = load_problem(prob)
        base = solve(problem, rns)
        for objective in [o for o in ("attitude", "energy") if args.objective in (None, o)]:
            opts = Options(objective=objective)
            times, ipopt_times, rec = [], [], None
            for _ in range(args.repeats):
                rec = solve(problem, planner, opts)
                times.append(rec["solver"]["solve_time_s"])
                ipopt_times.append(rec["solver"]["ipopt_time_s"])
            row = {
                "problem": prob,
                "planner": planner,
                "objective": objective,
                "solve_time_median_s": statistics.median(times),
                "solve_time_first_s": times[0],
                "solve_times_s": times,
                "ipopt_time_median_s": statistics.median(ipopt_times),
                "iterations": rec["solver"]["iterations"],
                "return_status": rec["solver"]["return_status"],
                "cost": rec["solver"]["cost"],
                "max_dev_deg": rec["metrics"]["max_dev_deg"],
                "peak_dev_deg": peak(rec),
                "rns_peak_dev_deg": peak(base),
                "dev_ratio_vs_rns": peak(rec) / peak(base),
                "T_sum": rec["metrics"]["T_sum"],
                "rns_T_sum": base["metrics"]["T_sum"],
                "max_reactionless_residual": rec["metrics"]["max_reactionless_residual"],
                "variables": rec["solver"]["variables"],
                "constraints": rec["solver"]["constraints"],
            }
            if not args.no_mesh:
                t0 = time.perf_counter()
                rec2 = solve(
                    dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, refine=1)), planner, opts
                )
                history = rec2["metrics"]["mesh_history"]
                row["mesh2_intervals"] = history[-1]["intervals"]
                row["mesh2_cost"] = history[-1]["cost"]
                row["mesh2_change"] = rec2["metrics"]["mesh_change"]
                row["mesh2_time_s"] = time.perf_counter() - t0
                row["mesh2_status"] = rec2["solver"]["return_status"]
                row["mesh2_peak_dev_deg"] = peak(rec2)
            if args.controls:
                finer = tuple(2 * n for n in rec["metrics"]["mesh_history"][0]["intervals"])
                rec3 = solve(
                    dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, intervals=finer)), planner, opts
                )
                row["controls2_intervals"] = list(finer)
                row["controls2_cost"] = rec3["solver"]["cost"]
                row["controls2_change"] = abs(rec3["solver"]["cost"] - row["cost"]) / abs(rec3["solver"]["cost"])
                row["controls2_peak_dev_deg"] = peak(rec3)
                row["controls2_status"] = rec3["solver"]["return_status"]
            results.append(row)
            print(json.dumps(row), flush=True)

    print("\nsolve time (median of", args.repeats, ")")
    print(f"{'problem':16s} {'objective':9s} {'solve [s]':>9s} {'first [s]':>9s} {'ipopt [s]':>9s} {'iter':>5s} status")
    for r in results:
        print(
            f"{r['problem']:16s} {r['objective']:9s} {r['solve_time_median_s']:9.2f} {r['solve_time_first_s']:9.2f} "
            f"{r['ipopt_time_median_s']:9.2f} {r['iterations']:5d} {r['return_status']}"
        )
    print("\ntrade-off (peak = largest roll/pitch/yaw deviation)")
    print(f"{'problem':16s} {'plan':22s} {'peak [deg]':>10s} {'ratio':>7s} {'T_sum [J s]':>12s} {'cost':>10s}")
    for prob, planner, rns in cases:
        rows = [r for r in results if r["problem"] == prob]
        print(
            f"{prob:16s} {rns:22s} {rows[0]['rns_peak_dev_deg']:10.4f} {1.0:7.3f} {rows[0]['rns_T_sum']:12.1f} {'-':>10s}"
        )
        for r in rows:
            label = f"{planner} ({r['objective']})"
            print(
                f"{prob:16s} {label:22s} {r['peak_dev_deg']:10.4f} {r['dev_ratio_vs_rns']:7.3f} "
                f"{r['T_sum']:12.1f} {r['cost']:10.4g}"
            )
    if not args.no_mesh:
        print("\nmesh doubling")
        for r in results:
            print(
                f"{r['problem']:16s} {r['objective']:9s} mesh x2 {r['mesh2_intervals']}: cost {r['cost']:.6g} -> "
                f"{r['mesh2_cost']:.6g} ({100 * r['mesh2_change']:.3f} %), {r['mesh2_status']}, {r['mesh2_time_s']:.1f} s"
            )
    if args.controls:
        print("\ncontrol grid doubled (a larger control space)")
        for r in results:
            print(
                f"{r['problem']:16s} {r['objective']:9s} intervals {r['controls2_intervals']}: cost {r['cost']:.6g} -> "
                f"{r['controls2_cost']:.6g} ({100 * r['controls2_change']:.3f} %), peak {r['peak_dev_deg']:.4f} -> "
                f"{r['controls2_peak_dev_deg']:.4f} deg, {r['controls2_status']}"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
