"""Integrate one reactionless phase at the record's 1 ms step, compiled and in Python, median of 5 runs.

The phase is 15 s of ets7-7dof's null-space motion qdot = P(q) u(t) from ptp-3phase's
start, under a piecewise-linear control of 12 intervals (seeded, 0.2 rad/s, at rest at
both ends): the size of deploy-partial's reactionless phase. The span timed is
``planner.planners.nlp.reactionless.integrate`` alone, with the stepper's library
compiled (or loaded) before the timing; the Python run takes the same RK4 steps with the
CasADi rate function one stage at a time, as the record's integration did before.

    python benchmarks/reactionless_integration.py [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

import planner
from planner.model.stepper import RK4Stepper
from planner.planners.nlp import reactionless

DURATION_S, INTERVALS, DT = 15.0, 12, 1e-3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    robot = planner.load_robot("ets7-7dof")
    q0 = np.deg2rad([-20, -40, 0, -60, 180, 180, 0])
    ns = reactionless.NullSpace(robot, np.arange(robot.n), q0)
    U = 0.2 * np.random.default_rng(0).normal(size=(INTERVALS + 1, robot.n))
    U[[0, -1]] = 0.0
    t_nodes = np.linspace(0.0, DURATION_S, INTERVALS + 1)
    python = RK4Stepper(ns.stepper.f, compile=False)
    results = {}
    for name, stepper in (("compiled", ns.stepper), ("python", python)):
        ns.__dict__["stepper"] = stepper  # the cached property, set to the stepper timed
        times = []
        for _ in range(args.repeats if name == "compiled" else 1):
            t0 = time.perf_counter()
            _, q, _ = reactionless.integrate(ns, t_nodes, U, q0, DT, backward=False)
            times.append(time.perf_counter() - t0)
        results[name] = q
        print(f"{name}: {statistics.median(times):.3f} s (median of {len(times)}), {len(q) - 1} RK4 steps")
    print(f"largest difference: {np.abs(results['compiled'] - results['python']).max():.2e} rad")


if __name__ == "__main__":
    main()
