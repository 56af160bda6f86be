"""How far the NLP's collision geometry lies inside the validity check's: the gap per body pair.

Run: ``.venv/bin/python benchmarks/capsule_gap.py [ROBOT ...] [--samples 4000] [--near 0.1]``

ROBOT is a name under ``problems/robots/`` or a URDF path (default: ets7-7dof and
orbiter-7dof); ``--flat-ends`` and ``--tight-base`` measure the NLP's geometry with
``[nlp] flat_ends`` and ``tight_base``. For seeded configurations within the joint limits (continuous joints
within +-pi) it compares, per checked body pair, coal's distance of the collision
geometry (:meth:`planner.model.collision.CollisionModel.pair_distances`, what the
validity check measures) with the NLP's
(:class:`planner.planners.nlp.clearance.ClearanceModel`: capsules around each element,
the base's own shape, a soft minimum over the capsule pairs; its clearance row plus the
margins it asks, i.e. its distance of the surfaces). The gap is coal's distance less the
NLP's: never below 0 if the capsules contain the geometry (a negative gap is printed as
a failure), and what a warm start that the validity check accepts with margin m may lose
in the NLP's rows. Only samples where coal's distance is between 0 and ``--near`` count: far
apart, a gap costs nothing, and inside each other coal's number is a penetration depth.
Nothing is written.
"""

from __future__ import annotations  # noqa: I001 (planner first, below)

import planner as _pins_numpy  # noqa: F401 -- first: it pins numpy's kernels before casadi loads numpy

import argparse

import numpy as np

from planner.model.collision import CollisionModel
from planner.model.robot import load_robot
from planner.planners.nlp.clearance import CONTACT_MARGIN_M, ClearanceModel

SEED = 0
CLEARANCE_M = 0.0  # the rows' own margin left out: the gap is of the geometry alone


def pair_gaps(
    robot, samples: int, near: float, flat_ends: bool = False, tight_base: bool = False
) -> list[tuple[str, int, float, float, float]]:
    """Per body pair with rows: (pair, samples near, median, largest and smallest gap [m]);
    ``flat_ends``, ``tight_base``: the NLP's ``[nlp]`` options of those names."""
    cmodel = CollisionModel(robot)
    cl = ClearanceModel(
        robot, cmodel, np.arange(robot.n), np.zeros(robot.n), CLEARANCE_M, flat_ends=flat_ends, tight_base=tight_base
    )
    rng = np.random.default_rng(SEED)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    Q = rng.uniform(lo, hi, (samples, robot.n))
    coal_d = cmodel.pair_distances(Q)[:, cl.pairs]
    nlp_d = cl.clearance(Q.T).T + CLEARANCE_M + CONTACT_MARGIN_M
    out = []
    for r, k in enumerate(cl.pairs):
        pair = cmodel.pairs[k]
        # apart (coal >= 0): inside each other coal gives a penetration depth, which no
        # distance of the capsules' axes bounds
        mask = (coal_d[:, r] >= 0.0) & (coal_d[:, r] < near)
        gap = coal_d[mask, r] - nlp_d[mask, r]
        if gap.size:
            out.append(
                (f"{pair.a}-{pair.b}", int(mask.sum()), float(np.median(gap)), float(gap.max()), float(gap.min()))
            )
        else:
            out.append((f"{pair.a}-{pair.b}", 0, np.nan, np.nan, np.nan))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=["ets7-7dof", "orbiter-7dof"])
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--near", type=float, default=0.1, help="coal distance below which a sample counts [m]")
    ap.add_argument("--flat-ends", action="store_true", help="the NLP's [nlp] flat_ends bound")
    ap.add_argument("--tight-base", action="store_true", help="the NLP's [nlp] tight_base bound")
    args = ap.parse_args(argv)
    failed = False
    for name in args.robots:
        robot = load_robot(name)
        rows = pair_gaps(robot, args.samples, args.near, args.flat_ends, args.tight_base)
        print(f"{robot.name} ({name}): {args.samples} configurations, gap where 0 <= coal's distance < {args.near} m")
        print(f"  {'pair':40s} {'near':>6s} {'median':>8s} {'max':>8s} {'min':>8s}  [m]")
        for pair, n, med, big, small in sorted(rows, key=lambda r: -np.nan_to_num(r[3], nan=-1)):
            print(f"  {pair:40s} {n:6d} {med:8.4f} {big:8.4f} {small:8.4f}")
            failed |= bool(n and small < -1e-9)
        worst = max((r for r in rows if r[1]), key=lambda r: r[3], default=None)
        if worst:
            print(f"  largest gap {worst[3]:.4f} m ({worst[0]})")
    if failed:
        print("FAILED: a negative gap: the NLP's geometry does not contain the validity check's")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
