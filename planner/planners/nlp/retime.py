"""A solved plan, re-timed, as the warm start of another duration (``--warm-start RECORD``).

The reactionless condition M~_wm(q) qdot = 0 is linear in qdot: a path that is
reactionless at one speed is reactionless at every speed. A record of a fully reactionless
plan q_i -> q_f (``nlp-reactionless``) played over another duration T is therefore a
guess that satisfies the exact null-space dynamics from the start; only its rates and
accelerations change (by T_rec / T and its square). From such a guess the NLP needs no
coupling continuation, so a study of shorter durations (long duration first, then
shorter) re-solves each from the previous plan instead of from joint interpolation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.model.trajectory import Trajectory

# [rad] the record must start this close to the problem's q_i: a plan of the same motion
START_TOL_RAD = 1e-6


def retimed_plan(rec: dict, path: str, joint_names: list[str], q_i, q_f, duration: float) -> tuple[Trajectory, str]:
    """The joint path of a record, re-timed to last ``duration``.

    Parameters
    ----------
    rec : a result record (:func:`planner.record_file.load_record`: ``joint_names``, ``t``
        (N,) [s], ``q``, ``qdot`` (N, n), checked), whose times must moreover increase
    path : the record's file, named in errors and in the warm start's name
    joint_names : the robot's arm joints, which the record's must equal
    q_i : (n,) the problem's start [rad]; the record must start within :data:`START_TOL_RAD`
    q_f : (n,) the problem's end [rad]; a record that ends elsewhere (a solve that did not
        land, restarted) is taken, and the name says how far from q_f it ends
    duration : [s] the new duration

    Returns
    -------
    (trajectory on [0, duration], the warm start's name for the record, which the result
    record keeps as its ``warm_start``)
    """
    where = str(path)
    if rec.get("joint_names") != list(joint_names):
        raise PlannerError(
            f"{where}.joint_names: expected the robot's arm joints {list(joint_names)}, got {rec.get('joint_names')!r}"
        )
    t, q, qdot = (np.asarray(rec[key], dtype=float) for key in ("t", "q", "qdot"))
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise PlannerError(f"{where}.t[{k + 1}]: {t[k + 1]:g} s after {t[k]:g} s; expected increasing times")
    off = float(np.abs(q[0] - np.asarray(q_i, dtype=float)).max())
    if off > START_TOL_RAD:
        raise PlannerError(
            f"{where}.q: starts {off:.3g} rad from the problem's q_i; expected a plan of this motion "
            f"(within {START_TOL_RAD:g} rad)"
        )
    span = float(t[-1] - t[0])
    scale = span / float(duration)  # new rates are the record's times this
    traj = Trajectory.from_samples((t - t[0]) / scale, q, qdot * scale)
    label = f"record {Path(path).name} re-timed {span:g} s -> {float(duration):g} s"
    miss = float(np.abs(q[-1] - np.asarray(q_f, dtype=float)).max())
    return traj, label if miss <= START_TOL_RAD else f"{label}, ending {miss:.3g} rad from q_f"
