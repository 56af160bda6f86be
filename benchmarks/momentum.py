"""Batch throughput of the momentum map (M~_w, M~_wm) on ets7-7dof.

Compiled CasADi batch evaluator (planner.model.codegen) against Pinocchio CRBA + numpy
block elimination on the same random configurations. Median of 5 runs each.

    python benchmarks/momentum.py [--n 1000000] [--n-ref 20000]
"""

import argparse
import os
import statistics
import time

import numpy as np
import pinocchio as pin

import planner


def crba_reduce(robot, data, q):
    M = pin.crba(robot.model, data, robot.pin_configuration(q))
    M = np.triu(M) + np.triu(M, 1).T
    idx = robot.velocity_index()
    M = M[np.ix_(idx, idx)]
    red = M[3:, 3:] - M[3:, :3] @ np.linalg.solve(M[:3, :3], M[:3, 3:])
    return red[:3, :3], red[:3, 3 : 3 + robot.n]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=1_000_000, help="configurations for the batch evaluator")
    ap.add_argument("--n-ref", type=int, default=20_000, help="configurations for the Pinocchio loop")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    robot = planner.load_robot("ets7-7dof")
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (args.n, robot.n))
    bf = robot.momentum_batch
    bf(Q[:1000])  # compile / load once, outside the timing
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        bf(Q)
        times.append(time.perf_counter() - t0)
    t_batch = statistics.median(times)
    data = robot.model.createData()
    ref_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        for q in Q[: args.n_ref]:
            crba_reduce(robot, data, q)
        ref_times.append(time.perf_counter() - t0)
    t_ref = statistics.median(ref_times)
    rate, rate_ref = args.n / t_batch, args.n_ref / t_ref
    print(f"machine: {os.cpu_count()} CPUs; compiled={bf.compiled}, threads={bf.threads}")
    print(f"batch (M~_w, M~_wm): {args.n} configs in {t_batch:.3f} s (median of {args.repeat}) = {rate:.3e} configs/s")
    print(f"Pinocchio CRBA + numpy loop: {args.n_ref} configs in {t_ref:.3f} s = {rate_ref:.3e} configs/s")
    print(f"speed-up: {rate / rate_ref:.0f}x; target >= 2e6 configs/s: {'met' if rate >= 2e6 else 'NOT met'}")


if __name__ == "__main__":
    main()
