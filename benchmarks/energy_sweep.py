"""Benchmark: C_err over the positioning subchain of ets7-7dof, full grid of eqs. (20)-(21).

Times (median of ``--repeats``) the whole ``energy-spatial-4dof`` planner at 50 points
per joint (6.25e6 configurations; SPEC target <= 30 s on 2 cores), and a naive loop
(``robot.reduced_inertia`` + numpy per point) on a random sub-grid, extrapolated to the
full grid for the speed ratio. Also checks that both give the same C_err on the sub-grid.

    .venv/bin/python benchmarks/energy_sweep.py [--grid 50] [--repeats 3] [--naive 3000]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from planner import solving
from planner.analysis.analyses import spatial_task
from planner.analysis.energy import cerr, lambda_batch, reactionless_direction
from planner.analysis.sweep import Grid, axis_values, cerr_chunk
from planner.options import Options
from planner.problems import load_problem


def naive_cerr(robot, q_fixed, joints, points: np.ndarray) -> np.ndarray:
    """C_err point by point: one reduced inertia per configuration, numpy SVDs (eq. 16)."""
    out = np.empty(len(points))
    for k, x in enumerate(points):
        q = q_fixed.copy()
        q[joints] = x
        A = robot.reduced_inertia(q)
        lam = lambda_batch(A[None], robot.n, robot.nr)[0][np.ix_(joints, joints)]
        _, _, vt = np.linalg.svd(lam)
        mwm = A[:3, 3 : 3 + robot.n][:, joints]
        v_rlm, _ = reactionless_direction(mwm[None])
        out[k] = cerr(vt[-1][None], v_rlm)[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=50, help="points per joint (50: 6.25e6 configurations)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--naive", type=int, default=3000, help="sub-grid size of the naive loop")
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args()

    prob = load_problem("energy-spatial-4dof")
    robot = prob.load_robot()
    opts = Options(grid=args.grid, progress=args.progress)
    solving.solve(prob, options=Options(grid=4))  # build and load the compiled map once
    times, rec = [], None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        rec = solving.solve(prob, options=opts)
        times.append(time.perf_counter() - t0)
    m = rec["metrics"]

    p = prob.params
    axes = tuple(axis_values(lo, hi, args.grid, per) for lo, hi, per in zip(p.lower, p.upper, p.periodic))
    grid = Grid(axes)
    rng = np.random.default_rng(0)
    idx = np.sort(rng.choice(grid.size, size=min(args.naive, grid.size), replace=False))
    pts = np.vstack([grid.points(i, i + 1) for i in idx])
    task = spatial_task(robot, p)
    q_fixed = np.asarray(task.q_fixed)
    joints = np.asarray(task.joints)
    t0 = time.perf_counter()
    slow = naive_cerr(robot, q_fixed, joints, pts)
    naive_s = time.perf_counter() - t0
    fast = np.concatenate([cerr_chunk(task, grid, i, i + 1)["cerr"] for i in idx[:200]])
    naive_full = naive_s / len(pts) * grid.size
    sweep_s = statistics.median(times)
    # the ratio is per point: naive loop rate over the whole planner's rate (which also draws its maps)
    result = {
        "grid_points_per_joint": args.grid,
        "configurations": m["points"],
        "mean_cerr": m["mean_cerr"],
        "min_cerr": m["min_cerr"],
        "fraction_below": m["fraction_below"],
        "planner_times_s": times,
        "planner_median_s": sweep_s,
        "configs_per_s": m["points"] / sweep_s,
        "cpus": os.cpu_count(),
        "naive_points": len(pts),
        "naive_s": naive_s,
        "naive_extrapolated_full_s": naive_full,
        "speedup": naive_full / sweep_s,
        "naive_vs_sweep_max_abs_diff": float(np.abs(slow[:200] - fast).max()),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
