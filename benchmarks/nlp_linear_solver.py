"""MUMPS settings on one full-arm NLP: linear-algebra time, trial factorizations and factor size.

Run: ``.venv/bin/python benchmarks/nlp_linear_solver.py [PROBLEM] [--iterations 15]``

PROBLEM is a problem or a suite case, built as ``benchmarks/nlp_profile.py`` builds it. The
NLP is built once; then the first ``iterations`` IPOPT iterations are run with each of
the settings below (IPOPT's own options, on top of the problem's table), from the same
start, and IPOPT's timing statistics give the time of its linear systems
(``PDSystemSolverTotal``), its log the trial factorizations (inertia corrections) and
MUMPS's factor size (INFO(9), doubles). The last primal infeasibility shows whether the
settings took the same path. A setting that is faster here still has to be solved to
the end on the problems and the suite: another pivot order takes another path, and can
end at another local optimum.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from nlp_profile import build, factorizations, load_case, timing_statistics

from planner.options import Options
from planner.planners.nlp.settings import ipopt_options
from planner.planners.nlp.solver import solve_nlp

SETTINGS = (
    {},
    {"mumps_pivot_order": 0},  # AMD
    {"mumps_pivot_order": 2},  # AMF
    {"mumps_pivot_order": 4},  # PORD
    {"mumps_pivot_order": 5},  # METIS
    {"mumps_pivot_order": 6},  # QAMD
    {"mumps_permuting_scaling": 0, "mumps_scaling": 0},
    {"mumps_pivtol": 1e-4},
    {"mumps_pivot_order": 0, "min_refinement_steps": 0},
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem", nargs="?", default="ptp-3phase")
    ap.add_argument("--iterations", type=int, default=15, help="IPOPT iterations per setting")
    args = ap.parse_args(argv)
    problem = load_case(args.problem)
    built, _, t_build = build(problem)
    base = ipopt_options(problem.nlp, Options())
    print(f"{args.problem}: build {t_build:.1f} s; the first {args.iterations} iterations with each setting")
    print(f"{'setting':58s} {'wall [s]':>8s} {'linear [s]':>10s} {'trials':>6s} {'factor':>9s} {'inf_pr':>8s}")
    for setting in SETTINGS:
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp, "ipopt.txt")
            opts = {**base, **setting, "max_iter": args.iterations, "output_file": str(log)}
            opts.update(file_print_level=8, print_timing_statistics="yes")
            start = time.perf_counter()
            res = solve_nlp(built, opts)
            wall = time.perf_counter() - start
            linear = timing_statistics(log)["rows"]["PDSystemSolverTotal"][1]
            trials, sizes = factorizations(log)
        label = ", ".join(f"{k}={v}" for k, v in setting.items()) or "the problem's table"
        print(f"{label:58s} {wall:8.1f} {linear:10.2f} {sum(trials):6d} {max(sizes):9d} {res.inf_pr:8.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
