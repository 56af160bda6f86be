"""Integrate a joint-velocity law at the 1 ms step, compiled and interpreted, median of 5 runs.

The law is the inspection problem's eq. (7) camera turn (20 s, ets7-7dof): the largest
law the planners integrate. The span timed is ``planner.model.trajectory.integrate_law``
alone; the compiled run's library is built (or loaded) before the timing, and the time
of that first call, with the compile on an empty cache, is printed as well.

    python benchmarks/law_integration.py [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

from planner.model import trajectory
from planner.planners import maneuvers
from planner.problems import load_problem

DT = 1e-3


def _law():
    problem = load_problem("inspection")
    law = maneuvers.rns_inspection_law(problem.params, problem.load_robot())
    return law, problem.params.q0, problem.params.duration


def _time(law, q0, duration, repeats):
    times, traj = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        traj = trajectory.integrate_law(law, q0, 0.0, duration, DT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), traj


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    law, q0, duration = _law()
    first, _ = _time(law, q0, duration, 1)
    compiled, a = _time(law, q0, duration, args.repeats)
    trajectory.COMPILED_MIN_STEPS = np.inf  # every integration interpreted from here on
    interpreted, b = _time(law, q0, duration, args.repeats)
    ts = np.linspace(0.0, duration, round(duration / DT) + 1)
    (qa, va), (qb, vb) = a.sample(ts), b.sample(ts)
    print(f"{law.name()}: {len(ts) - 1} RK4 steps, {law.n_instructions()} operations a rate")
    print(f"compiled: {compiled:.3f} s (median of {args.repeats}); first call {first:.3f} s")
    print(f"interpreted: {interpreted:.3f} s (median of {args.repeats})")
    print(f"largest difference: {max(np.abs(qa - qb).max(), np.abs(va - vb).max()):.2e}")


if __name__ == "__main__":
    main()
