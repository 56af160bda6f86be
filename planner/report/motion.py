"""The report's cross-problem table: every plan of one motion q_i -> q_f, side by side.

Problems of different kinds can plan the same motion: ptp-3phase (the 3-phase method and
its baselines in 30 s) and ptp-reactionless (the fully reactionless plan, 120 s) share
q_i and q_f on ets7-7dof. Their plans are compared here on what differs between the
methods: the peak base deviation, the duration, the joint travel, the energy T_sum (eq. 24)
and how close each ends to q_f. Duration, travel and end error are computed from each
record's samples, the same way for every planner, not taken from planner metrics.
"""

from __future__ import annotations

import numpy as np

from planner.model.validity import verdict
from planner.planners.nlp.pointtopoint import endpoint_metrics

# q_i and q_f [rad] of two problems that agree to this are the same motion
SAME_Q_RAD = 1e-9

HEAD = (
    "problem",
    "planner",
    "peak dev [deg]",
    "duration [s]",
    "joint travel [rad]",
    "T_sum [J s]",
    "end error to q_f [rad]",
    "valid",
)


def _motion(problem) -> tuple | None:
    """(robot, q_i, q_f) of a problem that moves from q_i to q_f; None for any other."""
    q_i, q_f = getattr(problem.params, "q_i", None), getattr(problem.params, "q_f", None)
    if q_i is None or q_f is None:
        return None
    return str(problem.robot), np.asarray(q_i, dtype=float), np.asarray(q_f, dtype=float)


def _same(a: tuple, b: tuple) -> bool:
    return (
        a[0] == b[0]
        and a[1].shape == b[1].shape
        and a[2].shape == b[2].shape
        and bool(np.all(np.abs(a[1] - b[1]) <= SAME_Q_RAD) and np.all(np.abs(a[2] - b[2]) <= SAME_Q_RAD))
    )


def motion_groups(sections: list) -> list[list]:
    """Sections whose problems plan the same motion, in report order; only groups of two or more.

    Parameters
    ----------
    sections : list of report sections (``.problem`` with ``params``, ``robot``)

    Returns
    -------
    list of lists of sections; each problem has the same robot and, within
    :data:`SAME_Q_RAD`, the same ``q_i`` and ``q_f`` as the others of its group.
    """
    groups: list[tuple[tuple, list]] = []
    for s in sections:
        motion = _motion(s.problem)
        if motion is None:
            continue
        for key, members in groups:
            if _same(key, motion):
                members.append(s)
                break
        else:
            groups.append((motion, [s]))
    return [members for _, members in groups if len(members) > 1]


def plan_figures(record: dict, q_f) -> dict[str, float]:
    """Duration [s], joint travel (sum over samples of |dq|_1) [rad] and end error
    (max_j |q_j(T) - q_f,j|) [rad] of a record's samples ``t`` (N,), ``q`` (N, n)."""
    t, q = np.asarray(record["t"], dtype=float), np.asarray(record["q"], dtype=float)
    ends = endpoint_metrics(q, np.asarray(q_f, dtype=float))
    return {
        "duration_s": float(t[-1] - t[0]),
        "joint_travel_rad": ends["joint_travel_rad"],
        "end_error_rad": ends["final_joint_error_rad"],
    }


def motion_rows(group: list) -> list[list]:
    """Rows of one group's table (:data:`HEAD`): a row per run with a trajectory record;
    numbers as floats (None where a record lacks one), validity as :func:`planner.model.validity.verdict`."""
    rows = []
    for s in group:
        q_f = s.problem.params.q_f
        for run in s.runs:
            rec = run.record
            if rec is None or len(rec.get("t") or ()) < 2:
                continue
            m = rec.get("metrics", {})
            dev = m.get("max_dev_deg")
            fig = plan_figures(rec, q_f)
            rows.append(
                [
                    s.problem.name,
                    run.label,
                    None if dev is None else max(abs(float(x)) for x in dev),
                    fig["duration_s"],
                    fig["joint_travel_rad"],
                    m.get("T_sum"),
                    fig["end_error_rad"],
                    verdict(rec.get("validity")),
                ]
            )
    return rows


def group_title(group: list) -> str:
    """Heading of a group's table: the problems it joins."""
    return "The same motion q_i -> q_f: " + ", ".join(s.problem.name for s in group)
