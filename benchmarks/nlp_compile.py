"""Compile a named NLP plan's point functions on an empty compile cache, median of repeats.

The span timed is ``planner.planners.nlp.problem.compile_points`` of the specs the plan's
builder compiles (``planner.planners.nlp.fullarm.make_builder``: the momentum balance,
the clearance, the torques, the energy where the objective needs it), each repeat on a
new empty cache. ``--sequential`` compiles them one after another instead of together,
as every compile ran before (one library at a time), for a comparison on the same box.

    python benchmarks/nlp_compile.py [--problem ptp-3phase] [--repeats 3] [--sequential]
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from planner.model.collision import CollisionModel
from planner.options import Options
from planner.planners.nlp import fullarm
from planner.planners.nlp.problem import compile_points
from planner.planners.nlp.warm_start import rns_plan
from planner.problems import load_problem

WARM = {"ptp-3phase": "rns-3phase", "deploy-partial": "rns-deploy-partial"}


def _specs(problem, robot) -> dict:
    """The point-function specs the plan's builder compiles (captured from make_builder)."""
    captured = {}
    real = fullarm.compile_points

    def capture(specs):
        captured.update(specs)
        return real(specs)

    fullarm.compile_points = capture
    try:
        ws = rns_plan(problem, robot, Options(), WARM[problem.name])
        cmodel = CollisionModel(robot, problem.resolved_limits(robot).exclude_pairs)
        fullarm.make_builder(problem, robot, problem.nlp, ws, cmodel)
    finally:
        fullarm.compile_points = real
    return captured


def _compile_once(specs: dict, sequential: bool) -> tuple[float, dict]:
    """Seconds to compile ``specs`` on a new empty cache, and the shared libraries' sizes [MB]."""
    with tempfile.TemporaryDirectory(prefix="nlp_compile_") as cache:
        os.environ["PLANNER_CACHE"] = cache
        t0 = time.perf_counter()
        if sequential:
            for name, spec in specs.items():
                compile_points({name: spec})
        else:
            compile_points(specs)
        wall = time.perf_counter() - t0
        sizes = {p.name.rsplit("_", 1)[0]: round(p.stat().st_size / 1e6, 2) for p in Path(cache).glob("*.so")}
    return wall, sizes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="ptp-3phase", choices=sorted(WARM))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sequential", action="store_true", help="one library after another")
    args = ap.parse_args()
    problem = load_problem(args.problem)
    specs = _specs(problem, problem.load_robot())
    walls = []
    for k in range(args.repeats):
        wall, sizes = _compile_once(specs, args.sequential)
        walls.append(wall)
        print(f"run {k + 1}: {wall:.1f} s", flush=True)
    mode = "one after another" if args.sequential else "at once"
    print(f"{args.problem}: {len(specs)} point functions ({', '.join(specs)}), compiled {mode} on an empty cache")
    print(f"median of {args.repeats}: {statistics.median(walls):.1f} s; shared libraries [MB] {sizes}")


if __name__ == "__main__":
    main()
