"""The fold angle and phase durations a problem leaves out, picked by a scan.

A ``ptp`` or ``deploy-partial`` problem without ``fold_angle_deg`` gets the fold angle whose
plan is collision-free and within the joint limits along its reactionless paths and its
joint-interpolation phase, and whose joint-interpolation phase turns the base least: the
candidates are every :data:`FOLD_SCAN_STEP` of the fold joint's range, each checked on the
geometric paths (the RNS path of eqs. 10-11 depends on the fold angle only, so one trace per
direction from each end serves every candidate).

A problem without ``durations`` gets, per phase, the shortest duration at which the phase's
quintic time law keeps every joint rate and acceleration within :data:`RETIME_FRACTION` of
its limit. A path keeps its shape at any speed: a reactionless path stays reactionless
(M~_wm qdot = 0 is linear in qdot) and, at zero momentum, the base rotation a path causes
does not depend on its timing, so the durations change neither the deviation nor the
clearance of a free-floating plan. Without rate and acceleration limits the kind's nominal
durations are kept.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from planner.errors import FieldError
from planner.model.attitude import cumulative_product, quat_exp, rotation_angle_deg
from planner.planners.controllers import quintic_profile
from planner.planners.kinds import (
    DEPLOY_FULL_NOMINAL_DURATION,
    DEPLOY_NOMINAL_DURATIONS,
    PTP_NOMINAL_DURATIONS,
    DeployFullParams,
    FoldPick,
    PTPParams,
)
from planner.planners.rns_path import FoldTrace, fold_index, path_from, trace_fold

FOLD_SCAN_STEP = math.radians(5.0)  # [rad] candidate fold angles this far apart
MIN_FOLD_TRAVEL = math.radians(1.0)  # [rad] a candidate's fold travel from either path's start, at least
CLEARANCE_STRIDE = math.radians(1.0)  # [rad] a traced path's clearance sampled this often in the fold angle
INTERP_SAMPLES = 60  # samples of a joint-interpolation phase in the scan
SCAN_CLEARANCE_MARGIN = 0.005  # [m] beyond the problem's clearance: the scan's samples are sparser than a record's
RETIME_FRACTION = 0.8  # picked durations keep rates and accelerations within this fraction of their limits
GIVEN_FRACTION = 0.95  # a candidate in given durations keeps within this fraction (eq. 11's feedback adds a little)
MIN_DURATION = 1.0  # [s] the shortest picked phase
TIMING_SAMPLES = 400  # samples of the quintic time law in the retime
IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


def phase_duration(q: np.ndarray, velocity, acceleration, fraction: float = RETIME_FRACTION) -> float:
    """Shortest duration [s] at which the path ``q`` (N, n), uniform in its parameter s in
    [0, 1] and played with the quintic time law s(t / T), keeps |qdot| <= ``fraction`` x
    ``velocity`` and |qddot| <= ``fraction`` x ``acceleration`` (n,) [rad/s, rad/s^2];
    0 when no limit is finite.

    qdot = q_s s' / T and qddot = (q_ss s'^2 + q_s s'') / T^2, with q_s and q_ss the
    path's finite-difference derivatives in s.
    """
    s_grid = np.linspace(0.0, 1.0, len(q))
    q_s = np.gradient(q, s_grid, axis=0)
    q_ss = np.gradient(q_s, s_grid, axis=0)
    s, ds, dds = quintic_profile(np.linspace(0.0, 1.0, TIMING_SAMPLES))
    at = np.stack([np.interp(s, s_grid, col) for col in q_s.T], axis=1)
    at2 = np.stack([np.interp(s, s_grid, col) for col in q_ss.T], axis=1)
    rate = np.abs(at * ds[:, None]).max(axis=0)  # x 1/T
    acc = np.abs(at2 * ds[:, None] ** 2 + at * dds[:, None]).max(axis=0)  # x 1/T^2
    v, a = np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float)
    t_v = np.where(np.isfinite(v), rate / (fraction * v), 0.0).max()
    t_a = np.sqrt(np.where(np.isfinite(a), acc / (fraction * a), 0.0).max())
    return float(max(t_v, t_a))


def interp_path(a: np.ndarray, b: np.ndarray, samples: int = INTERP_SAMPLES) -> np.ndarray:
    """The straight joint-space path a -> b as (samples, n)."""
    return a + (b - a) * np.linspace(0.0, 1.0, samples)[:, None]


def base_rotation_deg(robot, q: np.ndarray) -> np.ndarray:
    """Base rotation angle (N,) [deg] along the path ``q`` (N, n) at zero momentum:
    M~_w omega = -M~_wm qdot integrated over each step at its midpoint (timing-free)."""
    mid = 0.5 * (q[1:] + q[:-1])
    mw, mwm = robot.momentum_batch(mid)
    step = -np.linalg.solve(mw, np.einsum("kij,kj->ki", mwm, np.diff(q, axis=0))[..., None])[..., 0]
    return rotation_angle_deg(cumulative_product(IDENTITY_QUAT, quat_exp(step)))


class _Leg:
    """One end's reactionless paths toward both ends of the scanned ``window`` of fold
    angles [rad], each usable up to its first node that leaves the joint limits or the
    clearance (sampled)."""

    def __init__(self, robot, q0, limits, cmodel, rns, need: float, window: tuple[float, float]):
        self.q0 = np.asarray(q0, dtype=float)
        self.rns = rns
        self.fold, _ = fold_index(robot, rns.fold_joint)
        self.theta0 = float(self.q0[self.fold])
        self.traces = {}
        for end in window:
            if abs(end - self.theta0) >= MIN_FOLD_TRAVEL:
                trace = trace_fold(robot, self.q0, end, rns)
                self.traces[end] = (trace, self._usable(trace, limits, cmodel, need))

    def _usable(self, trace: FoldTrace, limits, cmodel, need: float) -> int:
        """The last node of ``trace`` within the guards, the joint limits and the clearance."""
        q = trace.q[: trace.last + 1]
        out = np.flatnonzero(((q < limits.lower - 1e-9) | (q > limits.upper + 1e-9)).any(axis=1))
        last = trace.last if not out.size else int(out[0]) - 1
        stride = max(1, round(CLEARANCE_STRIDE / self.rns.trace_step))
        idx = np.unique(np.r_[np.arange(0, last + 1, stride), last])
        if not len(cmodel.pairs) or last < 0:
            return last
        low = np.flatnonzero(cmodel.clearance(q[idx])[0] < need)
        return last if not low.size else int(idx[low[0]]) - 1

    def path_to(self, theta: float) -> np.ndarray | None:
        """The path's nodes from the start to fold angle ``theta``, None where it cannot go."""
        if abs(theta - self.theta0) < MIN_FOLD_TRAVEL:
            return None
        for end, (trace, usable) in self.traces.items():
            if (end - self.theta0) * (theta - self.theta0) > 0:
                j = round(abs(theta - self.theta0) / abs(end - self.theta0) * (len(trace.q) - 1))
                return trace.q[: j + 1] if j <= usable else None
        return None


def _clear(cmodel, path: np.ndarray, need: float) -> bool:
    """Whether every configuration of ``path`` (N, n) is ``need`` [m] clear."""
    return not len(cmodel.pairs) or bool(cmodel.clearance(path)[0].min() >= need)


def scan_window(robot, limits, rns, ends) -> tuple[float, float]:
    """The fold angles scanned [rad]: the fold joint's range; where a side is unbounded (a
    continuous joint), half a turn beyond the ends' fold angles on that side."""
    fold, _ = fold_index(robot, rns.fold_joint)
    thetas = [float(q[fold]) for q in ends]
    lo, hi = float(limits.lower[fold]), float(limits.upper[fold])
    return (lo if math.isfinite(lo) else min(thetas) - math.pi), (hi if math.isfinite(hi) else max(thetas) + math.pi)


def _phases(paths: list[np.ndarray], start) -> list[np.ndarray]:
    """The plan's phases as geometric paths: the reactionless paths (the last one played
    backwards) around the joint interpolation from ``start`` (None: the first path's end)."""
    a = paths[0][-1] if start is None else np.asarray(start, dtype=float)
    middle = interp_path(a, paths[-1][-1])
    return [paths[0], middle, paths[-1]] if start is None else [middle, paths[-1]]


def _in_time(phases, durations, limits) -> bool:
    """Whether each phase's path meets the rate and acceleration limits within its given duration [s]."""
    return durations is None or all(
        phase_duration(p, limits.velocity, limits.acceleration, GIVEN_FRACTION) <= d for p, d in zip(phases, durations)
    )


def scan_fold(
    robot, limits, cmodel, rns, ends, start=None, durations=None
) -> tuple[float, list[np.ndarray], float, int, int]:
    """The fold angle whose plan is clear and turns the base least in its joint-interpolation phase.

    ``ends``: the params keys and configurations (n,) the reactionless paths start from
    (q_i and q_f for the 3-phase method, q_f for a partial deployment); the joint-interpolation phase runs from
    ``start`` (None: the first path's fold configuration) to the last path's. With given
    ``durations`` [s], a candidate must also meet the rate and acceleration limits in them
    (:data:`GIVEN_FRACTION`); without, any speed can (the picked durations). Returns the
    fold angle [rad], the phases' geometric paths in the plan's order (:func:`_phases`), the
    joint interpolation's peak base rotation [deg] and the number of candidates and of
    feasible ones. Raises FieldError (``params.fold_angle_deg``)
    when none is clear.
    """
    need = limits.clearance_m + SCAN_CLEARANCE_MARGIN
    lo, hi = scan_window(robot, limits, rns, ends.values())
    legs = [path_from(key, rns, _Leg, robot, q, limits, cmodel, rns, need, (lo, hi)) for key, q in ends.items()]
    grid = np.arange(math.ceil(lo / FOLD_SCAN_STEP), math.floor(hi / FOLD_SCAN_STEP) + 1) * FOLD_SCAN_STEP
    best, feasible = None, 0
    for theta in grid:
        paths = [leg.path_to(float(theta)) for leg in legs]
        if any(p is None for p in paths):
            continue
        phases = _phases(paths, start)
        middle = phases[-2]
        if not (_in_time(phases, durations, limits) and _clear(cmodel, middle, need)):
            continue
        feasible += 1
        peak = float(base_rotation_deg(robot, middle).max())
        if best is None or peak < best[0]:
            best = (peak, float(theta), phases)
    if best is None:
        raise FieldError(
            "params.fold_angle_deg",
            f"not given, and no fold angle in [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg (every "
            f"{math.degrees(FOLD_SCAN_STEP):g} deg) gives reactionless paths and a joint interpolation "
            f"{limits.clearance_m:.3g} m clear within the joint limits{' and durations' if durations else ''} "
            "and the RNS guards; give fold_angle_deg",
        )
    peak, theta, phases = best
    return theta, phases, peak, len(grid), feasible


def given_paths(robot, rns, ends, theta: float, start=None) -> list[np.ndarray]:
    """The phases' geometric paths (as :func:`scan_fold`'s) at the given fold angle ``theta`` [rad]."""
    paths = []
    for key, q in ends.items():
        trace = path_from(key, rns, trace_fold, robot, q, theta, rns)
        paths.append(trace.q[: trace.last + 1])
    return _phases(paths, start)


def timed(paths, limits, nominal) -> tuple[tuple[float, ...], float | None]:
    """Each phase's duration [s] from its geometric path (:func:`phase_duration`, at least
    :data:`MIN_DURATION`) and :data:`RETIME_FRACTION`; ``nominal`` and None when no rate or
    acceleration limit is finite."""
    if not (np.isfinite(limits.velocity).any() or np.isfinite(limits.acceleration).any()):
        return tuple(nominal), None
    durations = (max(MIN_DURATION, phase_duration(p, limits.velocity, limits.acceleration)) for p in paths)
    return tuple(durations), RETIME_FRACTION


def _pick_full(params: DeployFullParams, robot, limits):
    """``params`` with the duration of its fold path to ``fold_target`` where it gave none."""
    if params.duration is not None:
        return params
    trace = path_from("q0", params.rns, trace_fold, robot, params.q0, params.fold_target, params.rns)
    (duration,), fraction = timed([trace.q[: trace.last + 1]], limits, (DEPLOY_FULL_NOMINAL_DURATION,))
    picked = FoldPick(None, (duration,), 0, 0, None, fraction)
    return replace(params, duration=duration, picked=picked)


def pick(params, robot, limits, cmodel):
    """``params`` (:class:`PTPParams`, ``DeployPartialParams`` or :class:`DeployFullParams`)
    with a fold angle and durations where it gave none, and ``picked`` saying what was
    picked; unchanged when it gave them. A value the scan cannot use raises FieldError
    naming its key from the file's top (``params.q_i``, ``joints.positioning``)."""
    if isinstance(params, DeployFullParams):
        return _pick_full(params, robot, limits)
    if params.fold_angle is not None and params.durations is not None:
        return params
    ptp = isinstance(params, PTPParams)
    ends = {"q_i": params.q_i, "q_f": params.q_f} if ptp else {"q_f": params.q_f}
    start = None if ptp else np.asarray(params.q_i, dtype=float)
    if params.fold_angle is None:
        scan = scan_fold(robot, limits, cmodel, params.rns, ends, start, params.durations)
        theta, phases, peak, candidates, feasible = scan
    else:
        theta, candidates, feasible = params.fold_angle, 0, 0
        phases = given_paths(robot, params.rns, ends, theta, start)
        peak = float(base_rotation_deg(robot, phases[-2]).max())
    nominal = PTP_NOMINAL_DURATIONS if ptp else DEPLOY_NOMINAL_DURATIONS
    durations, fraction = (params.durations, None) if params.durations is not None else timed(phases, limits, nominal)
    picked = FoldPick(
        fold_angle=None if params.fold_angle is not None else theta,
        durations=None if params.durations is not None else durations,
        candidates=candidates,
        feasible=feasible,
        peak_deg=peak,
        fraction=fraction,
    )
    return replace(params, fold_angle=theta, durations=durations, picked=picked)
