"""Validity check of a 30 s record sampled at 1 kHz (SPEC target <= 1 s), median of 5 runs.

The records are ptp-3phase's rns-3phase and joint-interp plans (30 s), simulated at
1 kHz and recorded at every step (30001 samples, 7 joints). The span timed is
``validity.check`` alone, collision model construction included: clearance over the
checked pairs by coal (with the Lipschitz windows of ``validity.clearance``), limit
margins and ratios, accelerations and free-floating inverse dynamics at every sample.
A dense clearance evaluation at every sample is timed once for comparison.

    python benchmarks/validity.py [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

from planner.model import validity
from planner.model.collision import CollisionModel
from planner.model.simulate import simulate
from planner.options import Options
from planner.planners.maneuvers import make_plan
from planner.problems import load_problem
from planner.record import make_record, solver_info

TARGET_S = 1.0
DT = 1e-3


def record_at_1khz(problem, robot, planner_name: str) -> dict:
    plan = make_plan(problem, robot, Options(), planner_name)
    sim = simulate(robot, plan.traj, dt=DT)
    return make_record(problem.name, planner_name, robot, sim, plan.phases, solver_info(), record_dt=DT)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    lim = problem.resolved_limits(robot)
    for name in ("rns-3phase", "joint-interp"):
        rec = record_at_1khz(problem, robot, name)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            block = validity.check(rec, robot, lim)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        q = np.asarray(rec["q"])
        t0 = time.perf_counter()
        dense, _ = CollisionModel(robot, lim.exclude_pairs).clearance(q)
        dense_s = time.perf_counter() - t0
        print(
            f"{name}: {len(rec['t'])} samples, validity {med:.3f} s (median of {args.repeats}; "
            f"target <= {TARGET_S:g} s: {'met' if med <= TARGET_S else 'NOT met'}); valid {block['valid']}, "
            f"clearance {block['min_clearance_m']:.4f} m (dense evaluation {dense.min():.4f} m in {dense_s:.2f} s)"
        )


if __name__ == "__main__":
    main()
