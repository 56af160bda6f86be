"""Limit repairs: a plan whose executed samples exceed a rate, acceleration or torque limit
is solved again with that limit's margin tightened by the excess.

The NLP checks its limits at its evaluation points, tightened by the ``[nlp]`` margins;
the executed samples lie between the points (and, on reactionless phases, on the exact
integration of the control rather than the NLP's RK4 steps), where a plan can exceed a
limit by a few per cent. A repair divides the bound of each exceeded limit by the excess
(and :data:`REPAIR_SLACK` more) and re-solves; the planners keep the last solve when it
is within the limits, else the one that exceeds them least (:func:`least_excess`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from planner.model.validity import accelerations, record_dynamics

MAX_REPAIRS = 2  # re-solves with tightened margins per plan
MAX_MARGIN = 0.5  # the settings' largest rate_margin / accel_margin / torque_margin
REPAIR_SLACK = 0.02  # a repair aims this fraction below the limit the samples exceeded
MARGIN_KEYS = ("rate_margin", "accel_margin", "torque_margin")  # in the order of limit_ratios
# IPOPT from the last optimum (primal values only): a small barrier and a small push off
# the bounds keep it near that optimum (the defaults, mu 1e-3 and a 1e-2 push, start the
# search again); --ipopt pairs still override these
WARM_IPOPT = {"mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}


def warm_ipopt(ipopt: dict, user_ipopt=()) -> dict:
    """IPOPT options ``ipopt`` for a solve from an earlier optimum: :data:`WARM_IPOPT`
    over them, the run's ``--ipopt`` pairs (``user_ipopt``, (key, value) pairs) over both."""
    return {**ipopt, **WARM_IPOPT, **dict(user_ipopt)}


def limit_ratios(record: dict, limits, robot=None) -> tuple[float, ...]:
    """Largest |qdot| / rate limit and |qddot| / acceleration limit over the record's samples
    (accelerations as the validity check differences them) and, with ``robot``, the largest
    |tau| / torque limit of the arm joints (:func:`planner.model.validity.record_dynamics`,
    as the validity check computes them)."""
    t, qdot = np.asarray(record["t"], dtype=float), np.asarray(record["qdot"], dtype=float)
    qddot = accelerations(t, qdot)
    out = [
        float((np.abs(qdot) / np.asarray(limits.velocity, dtype=float)).max()),
        float((np.abs(qddot) / np.asarray(limits.acceleration, dtype=float)).max()),
    ]
    if robot is not None:
        tau = record_dynamics(record, robot)[2][:, : robot.n]
        out.append(float((np.abs(tau) / np.asarray(limits.effort, dtype=float)).max()))
    return tuple(out)


def tightened_margins(settings, *ratios: float):
    """Settings whose bounds are those of ``settings`` divided by the samples' excess over
    each limit (ratio > 1; ``ratios`` in :data:`MARGIN_KEYS` order) times
    1 / (1 - :data:`REPAIR_SLACK`); None when no limit is exceeded or every exceeded
    limit's margin is already at :data:`MAX_MARGIN`."""
    changes = {}
    for key, ratio in zip(MARGIN_KEYS, ratios):
        if ratio > 1.0:
            kept = (1.0 - getattr(settings, key)) / ratio * (1.0 - REPAIR_SLACK)
            changes[key] = min(1.0 - kept, MAX_MARGIN)
    if not changes or all(getattr(settings, k) >= MAX_MARGIN for k in changes):
        return None
    return dataclasses.replace(settings, **changes)


def least_excess(ratios: list[tuple[float, ...]]) -> int:
    """Index of the solve to keep, from each solve's limit ratios: the last one when it is
    within every limit, else the one that exceeds them least (a repair's re-solve can land
    further beyond a limit than the plan it repaired)."""
    if max(ratios[-1]) <= 1.0:
        return len(ratios) - 1
    return min(range(len(ratios)), key=lambda k: max(ratios[k]))


def entry(ratios: tuple[float, ...], iterations: int, tightened) -> dict:
    """One ``limit_repairs`` entry of a record: the ratios it repaired, the IPOPT iterations
    of the plan it repaired and the new margins."""
    names = ("max_rate_ratio", "max_accel_ratio", "max_torque_ratio")
    out = dict(zip(names, ratios))
    out["iterations"] = iterations
    out.update({k: getattr(tightened, k) for k in MARGIN_KEYS[: len(ratios)]})
    return out
