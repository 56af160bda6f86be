"""The problem kinds of the paper's maneuvers: their ``[params]`` schemas and record metrics.

Kinds (the schemas of ``problems/*.toml``, registered by :mod:`planner.planners.maneuvers`):

* ``inspection`` (4.1): hand-camera rotation by eq. (7) vs. the wrist-only inverse Jacobian;
* ``ptp`` (4.2): the 3-phase method vs. JS-C, IJ-C and TJ-C;
* ``deploy-full`` (4.3.1): fully reactionless deployment from the stowed configuration;
* ``deploy-partial`` (4.3.2): conventional phase, then reactionless phase.

Each params dataclass's ``extras(robot, sim)`` gives the kind's own record metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.errors import FieldError, PlannerError
from planner.model.attitude import deviation_deg
from planner.planners.controllers import axis_rotation_np
from planner.planners.frames import frame_positions

_POS = {"min": 0.0}
AXIS_MIN_NORM = 1e-12  # a rotation axis shorter than this has no direction
INTERNAL = {"internal": True}  # a field the planners fill in, not a [params] key (config.build)
PTP_NOMINAL_DURATIONS = (5.0, 20.0, 5.0)  # [s] phases I, II, III without rate or acceleration limits
DEPLOY_NOMINAL_DURATIONS = (20.0, 10.0)  # [s] conventional, reactionless phase, likewise
DEPLOY_FULL_NOMINAL_DURATION = 60.0  # [s] a full reactionless deployment, likewise


@dataclass(frozen=True)
class RNSPathSettings:
    """``[params.rns]``: the reactionless fold path of eqs. (10)-(11).

    fold_joint : the elbow (default: last positioning joint)
    k_p : feedback gain of eq. (11) [1/s]
    min_singular_value : stop the path before sigma_min(M~_wm,P) falls below this [kg m^2]
    max_path_gain : stop the path before |dq_P / dtheta_fold| = |n| / |n_fold| exceeds this
    trace_step : fold-angle step of the geometric pre-trace [rad] (``trace_step_deg``)
    """

    fold_joint: str | None = None
    k_p: float = field(default=1.0, metadata=_POS)
    min_singular_value: float = field(default=1.0, metadata=_POS)
    max_path_gain: float = field(default=20.0, metadata={"min": 1.0})
    trace_step: float = field(default=math.radians(0.05), metadata={"min": 1e-6, "max": 0.1})


@dataclass(frozen=True)
class DLSSettings:
    """``[params.dls]``: damped least squares (damping switched on below the manipulability threshold)."""

    damping: float = field(default=0.05, metadata=_POS)
    threshold: float = field(default=0.01, metadata=_POS)


@dataclass(frozen=True)
class FoldPick:
    """What :mod:`planner.planners.fold_scan` picked for a problem that left the fold angle
    or the durations out.

    fold_angle : the picked fold angle [rad], None when the problem gave it
    durations : the picked phase durations [s], None when the problem gave them
    candidates, feasible : fold angles scanned, and those collision-free within the limits
    peak_deg : the joint-interpolation phase's base rotation at the fold angle, estimated on
        the scan's samples [deg]; None for a motion without one (``deploy-full``)
    fraction : the rates and accelerations of the picked durations are within this
        fraction of their limits; None when no such limit is given (nominal durations)
    """

    fold_angle: float | None
    durations: tuple[float, ...] | None
    candidates: int
    feasible: int
    peak_deg: float | None
    fraction: float | None

    def info(self) -> dict:
        """Record metrics of the pick."""
        out = {} if self.peak_deg is None else {"picked_peak_estimate_deg": self.peak_deg}
        if self.fold_angle is not None:
            out |= {"picked_fold_angle_rad": self.fold_angle, "fold_scan_candidates": self.candidates}
            out |= {"fold_scan_feasible": self.feasible}
        if self.durations is not None:
            out |= {"picked_durations_s": list(self.durations), "picked_durations_limit_fraction": self.fraction}
        return out


PICKED_KEYS = ("picked_peak_estimate_deg", "picked_fold_angle_rad", "fold_scan_candidates", "fold_scan_feasible")
PICKED_KEYS += ("picked_durations_s", "picked_durations_limit_fraction")  # every key FoldPick.info gives


def picked_metrics(metrics: dict) -> dict:
    """The metrics of ``metrics`` that say what was picked (:meth:`FoldPick.info`)."""
    return {k: metrics[k] for k in PICKED_KEYS if k in metrics}


def picked_text(metrics: dict) -> str | None:
    """What a record's planner picked for its problem (:meth:`FoldPick.info`), in words; None if nothing."""
    said = []
    if (theta := metrics.get("picked_fold_angle_rad")) is not None:
        said.append(
            f"fold angle {math.degrees(theta):.1f} deg ({metrics['fold_scan_feasible']} of "
            f"{metrics['fold_scan_candidates']} scanned fold angles clear; joint-interpolation base rotation "
            f"about {metrics['picked_peak_estimate_deg']:.3g} deg)"
        )
    if (durations := metrics.get("picked_durations_s")) is not None:
        fraction = metrics.get("picked_durations_limit_fraction")
        how = (
            "the nominal ones: no rate or acceleration limit given"
            if fraction is None
            else f"rates and accelerations within {fraction:.0%} of their limits"
        )
        word = "duration" if len(durations) == 1 else "durations"
        said.append(f"{word} {'/'.join(f'{d:.2f}' for d in durations)} s ({how})")
    return f"picked {' and '.join(said)}; give them in [params] to fix them" if said else None


def finite_q(q: tuple, what: str) -> tuple:
    """``q`` (a params configuration), refused (naming ``what``) when a value is not finite."""
    if any(not math.isfinite(v) for v in q):
        raise PlannerError(f"{what}: configuration is not finite")
    return q


def final_joint_error(q: np.ndarray, q_f) -> float:
    """Largest final joint error to ``q_f`` (n,) [rad] of the samples ``q`` (N, n): max_j |q_N,j - q_f,j|."""
    return float(np.abs(q[-1] - np.asarray(q_f)).max())


@dataclass(frozen=True)
class InitialMomentum:
    """``momentum``: the system's angular momentum at the start [N m s], in the start attitude's
    base frame (a capture or a tumble leaves some; default none). Free-floating mode only:
    the base drifts, and its deviation is measured from that drift (:mod:`planner.model.drift`)."""

    momentum: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), kw_only=True)

    def __post_init__(self):
        if not all(math.isfinite(v) for v in self.momentum):
            raise FieldError("momentum", f"expected three finite numbers [N m s], got {list(self.momentum)}")


def carries_momentum(params) -> bool:
    """Whether a problem's params start with angular momentum (kinds without ``momentum`` start at rest)."""
    return any(getattr(params, "momentum", ()))


@dataclass(frozen=True)
class InspectionParams(InitialMomentum):
    """Kind ``inspection`` (paper 4.1).

    q0 : initial configuration (n,) [rad] (``q0_deg``)
    duration : rotation time [s]
    angle : camera rotation [rad] (``angle_deg``) about ``axis`` (base frame)
    k_g : gradient gain of eq. (7) [1/(m^2 s)]; weight : diagonal of A (eq. 8)
    k_o : orientation feedback gain [1/s] (0 = the paper's pure feed-forward)
    camera_frame : the link that turns ("": the arm's end effector; ``[frames] task``)
    wrist_frame : the wrist centre of eq. (7) (``[frames] wrist``)
    """

    q0: tuple[float, ...]
    duration: float = field(default=20.0, metadata={"min": 1e-3})
    angle: float = math.pi
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    k_g: float = field(default=100.0, metadata=_POS)
    weight: tuple[float, float, float] = field(default=(1.0, 1.0, 1.0), metadata=_POS)
    k_o: float = field(default=1.0, metadata=_POS)
    camera_frame: str = ""
    wrist_frame: str = "wrist"
    dls: DLSSettings = field(default_factory=DLSSettings)

    def __post_init__(self):
        super().__post_init__()
        finite_q(self.q0, "q0")
        if not math.hypot(*self.axis) > AXIS_MIN_NORM:
            raise FieldError("axis", f"expected a non-zero rotation axis, got {list(self.axis)}")

    @property
    def total_time(self) -> float:
        return self.duration

    def extras(self, robot, sim) -> dict:
        """Wrist deflection max [mm] (Fig. 6) and final camera orientation error [rad]."""
        xw, _ = frame_positions(robot, self.wrist_frame, sim.q)
        _, rot = frame_positions(robot, self.camera_frame, sim.q[[0, -1]])
        r_des = axis_rotation_np(self.axis, self.angle) @ rot[0]
        err = r_des.T @ rot[1]
        vee = 0.5 * np.array([err[2, 1] - err[1, 2], err[0, 2] - err[2, 0], err[1, 0] - err[0, 1]])
        return {
            "wrist_deflection_max_mm": float(1e3 * np.linalg.norm(xw - xw[0], axis=1).max()),
            "camera_orientation_error_rad": float(np.arctan2(np.linalg.norm(vee), (np.trace(err) - 1) / 2)),
        }


class _EndpointMotion(InitialMomentum):
    """Shared by the kinds that move from ``q_i`` to ``q_f`` over consecutive ``durations``."""

    def __post_init__(self):
        super().__post_init__()
        finite_q(self.q_i, "q_i")
        finite_q(self.q_f, "q_f")

    @property
    def total_time(self) -> float | None:
        """The motion's time [s]; None until the durations are picked (none given)."""
        return None if self.durations is None else float(sum(self.durations))


@dataclass(frozen=True)
class PTPParams(_EndpointMotion):
    """Kind ``ptp`` (paper 4.2).

    q_i, q_f : initial and final configurations [rad] (``*_deg``)
    target : task-space target of IJ-C / TJ-C [m] (``task_frame`` position, base frame)
    task_frame : the link IJ-C / TJ-C steer ("": the arm's end effector; ``[frames] task``)
    durations : phases I, II, III [s] (JS-C, IJ-C and TJ-C run over their sum); None:
        picked from the rate and acceleration limits (:mod:`planner.planners.fold_scan`)
    fold_angle : theta_fold of FA-1 and FA-2 [rad] (``fold_angle_deg``); None: picked by a scan
    picked : what was picked (filled in by :func:`planner.planners.maneuvers.validate_params`)
    ij_gain : IJ-C position feedback [1/s]; tj_gain : TJ-C gain [1/(m^2 s)]
    """

    q_i: tuple[float, ...]
    q_f: tuple[float, ...]
    target: tuple[float, float, float]
    durations: tuple[float, float, float] | None = field(default=None, metadata={"min": 1e-3})
    fold_angle: float | None = None
    task_frame: str = ""
    ij_gain: float = field(default=1.0, metadata=_POS)
    tj_gain: float = field(default=20.0, metadata=_POS)
    rns: RNSPathSettings = field(default_factory=RNSPathSettings)
    dls: DLSSettings = field(default_factory=DLSSettings)
    picked: FoldPick | None = field(default=None, metadata=INTERNAL)

    def extras(self, robot, sim) -> dict:
        """Final joint error to q_f [rad] (max over joints) and final task-space error [m]."""
        x, _ = frame_positions(robot, self.task_frame, sim.q[-1:])
        return {
            "final_joint_error_rad": final_joint_error(sim.q, self.q_f),
            "final_task_error_m": float(np.linalg.norm(x[0] - np.asarray(self.target))),
        }


@dataclass(frozen=True)
class DeployFullParams(InitialMomentum):
    """Kind ``deploy-full`` (paper 4.3.1).

    q0 : stowed configuration [rad]; fold_target : fold angle to unfold toward [rad]
    duration : motion time [s]; None: the shortest within the rate and acceleration limits
        (:mod:`planner.planners.fold_scan`)
    report_time : time of the reported configuration [s] (Fig. 10); None: the motion's midpoint
    picked : what was picked (as :class:`PTPParams`'s)
    """

    q0: tuple[float, ...]
    fold_target: float
    duration: float | None = field(default=None, metadata={"min": 1e-3})
    report_time: float | None = field(default=None, metadata=_POS)
    rns: RNSPathSettings = field(default_factory=RNSPathSettings)
    picked: FoldPick | None = field(default=None, metadata=INTERNAL)

    def __post_init__(self):
        super().__post_init__()
        finite_q(self.q0, "q0")
        if None not in (self.report_time, self.duration) and self.report_time > self.duration:
            raise FieldError("report_time", f"{self.report_time} s is after the end of the motion ({self.duration} s)")

    @property
    def total_time(self) -> float | None:
        """The motion's time [s]; None until the duration is picked (none given)."""
        return self.duration

    def extras(self, robot, sim) -> dict:
        when = self.duration / 2 if self.report_time is None else self.report_time
        k = int(np.argmin(np.abs(sim.t - when)))
        return {"report_time_s": float(sim.t[k]), "q_at_report_rad": sim.q[k].tolist()}


@dataclass(frozen=True)
class DeployPartialParams(_EndpointMotion):
    """Kind ``deploy-partial`` (paper 4.3.2).

    q_i : stowed configuration [rad]; q_f : final configuration [rad]
    durations : conventional phase, reactionless phase [s] (joint-interp runs over their sum);
        None: picked from the rate and acceleration limits
    fold_angle : fold angle of the switch configuration [rad], reached from q_f along the RNS
        path; None: picked by a scan
    picked : what was picked (as :class:`PTPParams`'s)
    """

    q_i: tuple[float, ...]
    q_f: tuple[float, ...]
    durations: tuple[float, float] | None = field(default=None, metadata={"min": 1e-3})
    fold_angle: float | None = None
    rns: RNSPathSettings = field(default_factory=RNSPathSettings)
    picked: FoldPick | None = field(default=None, metadata=INTERNAL)

    def extras(self, robot, sim) -> dict:
        """Pitch deviation (max |pitch| [deg], the paper's figure of merit) and final joint error [rad]."""
        return {
            "max_pitch_dev_deg": float(np.abs(deviation_deg(sim.quat, sim.drift_quat)[:, 1]).max()),
            "final_joint_error_rad": final_joint_error(sim.q, self.q_f),
        }
