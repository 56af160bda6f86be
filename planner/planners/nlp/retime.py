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

import json
from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.model.simulate import Trajectory
from planner.record import read_record

# [rad] the record must start this close to the problem's q_i: a plan of the same motion
START_TOL_RAD = 1e-6


def _array(rec: dict, key: str, where: str, ndim: int) -> np.ndarray:
    try:
        a = np.asarray(rec[key], dtype=float)
    except KeyError:
        raise PlannerError(f"{where}: no '{key}'; expected a result record (planner solve --out)") from None
    except (TypeError, ValueError, OverflowError):
        raise PlannerError(f"{where}.{key}: expected an array of numbers (each within +-1.8e308)") from None
    if a.ndim != ndim:
        raise PlannerError(f"{where}.{key}: expected a {ndim}-D array of numbers, got shape {a.shape}")
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        raise PlannerError(
            f"{where}.{key}[{', '.join(map(str, bad[0]))}]: expected a finite number (null, NaN or inf found)"
        )
    return a


def _read(path: str) -> dict:
    if Path(path).exists() and not Path(path).is_file():  # a FIFO would block the read for ever
        raise PlannerError(f"--warm-start {path}: not a regular file; expected a JSON result record")
    try:
        rec = read_record(path)
    except OSError as exc:
        raise PlannerError(f"--warm-start {path}: cannot read the record: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlannerError(f"--warm-start {path}: not a JSON result record ({exc})") from None
    except RecursionError:
        raise PlannerError(f"--warm-start {path}: not a result record (JSON nested too deep)") from None
    except ValueError as exc:  # an integer of more than 4300 digits (Python's int() limit)
        raise PlannerError(f"--warm-start {path}: not a result record ({str(exc).splitlines()[0]})") from None
    if not isinstance(rec, dict):
        raise PlannerError(f"--warm-start {path}: expected a JSON object (a result record), got {type(rec).__name__}")
    return rec


def retimed_plan(path: str, joint_names: list[str], q_i, q_f, duration: float) -> tuple[Trajectory, str]:
    """The joint path of the record at ``path``, re-timed to last ``duration``.

    Parameters
    ----------
    path : a result record (JSON) with ``joint_names``, ``t`` (N,) [s], ``q``, ``qdot`` (N, n)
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
    rec = _read(path)
    where = str(path)
    if rec.get("joint_names") != list(joint_names):
        raise PlannerError(
            f"{where}.joint_names: expected the robot's arm joints {list(joint_names)}, got {rec.get('joint_names')!r}"
        )
    t = _array(rec, "t", where, 1)
    q, qdot = _array(rec, "q", where, 2), _array(rec, "qdot", where, 2)
    n = len(joint_names)
    if len(t) < 2 or np.any(np.diff(t) <= 0) or q.shape != (len(t), n) or qdot.shape != q.shape:
        raise PlannerError(
            f"{where}: expected t (N,) increasing with N >= 2 and q, qdot (N, {n}); "
            f"got t {t.shape}, q {q.shape}, qdot {qdot.shape}"
        )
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
