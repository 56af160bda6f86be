"""Robot models: a URDF with a free-flyer root, arm and wheel joint groups, momentum maps.

``load_robot`` is the entry point. Everything (Pinocchio numerics, CasADi symbolics,
plots) is built from the URDF alone.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.errors import JointGroupError, PlannerError
from planner.model.codegen import BatchFunction
from planner.model.momentum import build_symbolic, energy_inertia, motion_axis, reduced_blocks
from planner.model.paths import resolve_urdf
from planner.model.urdf_check import check_mimic, check_urdf_physics, refuse_declarations
from planner.model.urdf_parse import free_flyer_model

# a URDF rate or effort limit at or above this is a placeholder for "none": Pinocchio
# reads a joint without <limit> as 1e9, and many URDFs write 1e9 or 1e10 for "unlimited";
# no actuator of a robot arm turns at 1e6 rad/s or pushes 1e6 N m
PLACEHOLDER_LIMIT = 1e6


def _unspecified_is_inf(values) -> np.ndarray:
    """URDF rate and effort limits with "not given" as +inf: 0 (many URDFs write it; a 0
    limit would forbid all motion) and placeholders >= :data:`PLACEHOLDER_LIMIT`."""
    arr = np.array(values, dtype=float)
    arr[(arr == 0) | (arr >= PLACEHOLDER_LIMIT)] = np.inf
    return arr


def _acceleration_attributes(root) -> dict[str, float]:
    """Joint name -> the ``acceleration`` attribute of its ``<limit>`` [rad/s^2] (checked by urdf_check)."""
    out = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("acceleration") is not None:
            out[joint.get("name")] = float(limit.get("acceleration"))
    return out


def load_robot(
    name_or_path: str | Path,
    arm_joints: list[str] | None = None,
    wheel_joints: list[str] | None = None,
    positioning_joints: list[str] | None = None,
    wrist_joints: list[str] | None = None,
) -> Robot:
    """Load a free-floating robot from a URDF.

    Parameters
    ----------
    name_or_path : str or Path
        A robot name under ``problems/robots/`` (for example ``"ets7-7dof"``) or a URDF path.
    arm_joints, wheel_joints : list of str, optional
        Joint names of the arm and of the reaction wheels. Default: joints named
        ``rw_*`` are wheels, every other movable joint is arm, in tree order.
    positioning_joints, wrist_joints : list of str, optional
        Subchains of the arm (paper 3.2). Default: the first 4 arm joints and the rest.
    """
    return Robot(resolve_urdf(name_or_path), arm_joints, wheel_joints, positioning_joints, wrist_joints)


WHEEL_TYPE = "continuous"
ROTOR_TOL = 1e-6  # relative: a wheel's mass off its axis, or its inertia not symmetric about it


def _check_rotors(urdf: Path, root, model, wheels) -> None:
    """Refuse a wheel whose rotor is not balanced on its spin axis (centre of mass on the
    axis, inertia symmetric about it): eq. (26) and the NLP's wheel model take its inertia
    as independent of the wheel angle."""
    axes = {j.get("name"): j.find("axis") for j in root.iter("joint")}
    types = {j.get("name"): j.get("type") for j in root.iter("joint")}
    for name in wheels:
        if types.get(name) != WHEEL_TYPE:  # a revolute wheel's position limits would go unchecked
            raise JointGroupError(
                f'{urdf}: wheel joint {name}: expected type "{WHEEL_TYPE}" (a reaction wheel spins '
                f'without limit), got "{types.get(name)}"',
                "wheels",
            )
        el = axes.get(name)
        a = np.array([float(x) for x in el.get("xyz").split()]) if el is not None else np.array([1.0, 0.0, 0.0])
        a = a / np.linalg.norm(a)
        body = model.inertias[model.getJointId(name)]
        inertia, lever = np.asarray(body.inertia), np.asarray(body.lever)
        scale = max(np.trace(inertia), 1e-12)
        perp = np.linalg.svd(np.eye(3) - np.outer(a, a))[0][:, :2]  # a basis of the plane normal to the axis
        transverse = np.linalg.eigvalsh(perp.T @ inertia @ perp)
        off_axis = np.linalg.norm(np.cross(a, lever))
        coupled = np.linalg.norm(perp.T @ inertia @ a)
        if off_axis > ROTOR_TOL or (transverse[1] - transverse[0]) + coupled > ROTOR_TOL * scale:
            raise JointGroupError(
                f"{urdf}: wheel joint {name}: expected a rotor balanced on its spin axis (centre of mass "
                f"{off_axis:.3g} m off it, transverse inertias {transverse[0]:.4g} and {transverse[1]:.4g} kg m^2)",
                "wheels",
            )


def _check_groups(urdf: Path, arm, wheels, positioning, wrist) -> None:
    """Refuse a joint listed twice in a group or in two groups that must be disjoint."""
    groups = {"arm": arm, "wheel": wheels, "positioning": positioning, "wrist": wrist}
    for group, names in groups.items():
        names = list(names or ())
        twice = sorted({j for j in names if names.count(j) > 1})
        if twice:
            key = "wheels" if group == "wheel" else group  # the [joints] key that claims it
            raise JointGroupError(f"{urdf}: {group} joint(s) {', '.join(twice)} listed more than once", key)
    for a, b in (("arm", "wheel"), ("positioning", "wrist")):
        both = [j for j in groups[a] or () if j in (groups[b] or ())]
        if both:
            raise JointGroupError(f"{urdf}: joint(s) {', '.join(both)} are both {a} and {b} joints", a)


class Robot:
    """A free-floating robot: Pinocchio model, joint groups and compiled momentum maps.

    Angles in rad, rates in rad/s, every matrix in the base frame.
    """

    def __init__(self, urdf: Path, arm_joints=None, wheel_joints=None, positioning_joints=None, wrist_joints=None):
        self.urdf = Path(urdf)
        refuse_declarations(self.urdf)
        try:  # parse first: urdfdom would print its own multi-line XML error on stderr
            tree = ET.parse(self.urdf)
        except ET.ParseError as exc:
            raise PlannerError(f"{self.urdf}: malformed URDF XML: {exc}") from None
        if tree.getroot().tag != "robot":  # urdfdom would print its own error lines on stderr
            raise PlannerError(f"{self.urdf}: expected a <robot> root element, got <{tree.getroot().tag}>")
        check_urdf_physics(self.urdf, tree.getroot())
        self._urdf_acceleration = _acceleration_attributes(tree.getroot())
        self.model = free_flyer_model(self.urdf)
        self.name = self.model.name or self.urdf.stem
        movable = [self.model.names[j] for j in range(2, self.model.njoints)]
        if wheel_joints is None:
            wheel_joints = [j for j in movable if j.startswith("rw_")]
        if arm_joints is None:
            arm_joints = [j for j in movable if j not in wheel_joints]
        for group, names in (("arm", arm_joints), ("wheels", wheel_joints)):
            missing = [j for j in names if j not in movable]
            if missing:
                raise JointGroupError(
                    f"{self.urdf}: {group.rstrip('s')} joint(s) {', '.join(missing)} not found; movable joints: {', '.join(movable)}",
                    group,
                )
        if not arm_joints:
            raise JointGroupError(f"{self.urdf}: no arm joints", "arm")
        _check_groups(self.urdf, arm_joints, wheel_joints, positioning_joints, wrist_joints)
        for j in arm_joints:  # problems give arm angles in degrees, limits and rates per radian
            try:
                kind, _ = motion_axis(self.model, self.model.getJointId(j))
            except PlannerError as exc:
                raise PlannerError(f"{self.urdf}: {exc}") from None
            if kind != "revolute":
                raise PlannerError(f"{self.urdf}: arm joint {j} is {kind}; expected revolute or continuous arm joints")
        for j in wheel_joints:  # a wheel must spin on the base: one on the arm cannot hold it
            parent = self.model.names[self.model.parents[self.model.getJointId(j)]]
            if parent != self.model.names[1]:
                raise JointGroupError(
                    f"{self.urdf}: wheel joint {j} is not mounted on the base (it moves with joint {parent}); "
                    "expected a joint whose parent link is the root link or fixed to it",
                    "wheels",
                )
        _check_rotors(self.urdf, tree.getroot(), self.model, wheel_joints)
        check_mimic(self.urdf, tree.getroot(), [*arm_joints, *wheel_joints])
        self.arm_joints = tuple(arm_joints)
        self.wheel_joints = tuple(wheel_joints)
        self.positioning_joints = tuple(positioning_joints if positioning_joints is not None else arm_joints[:4])
        self.wrist_joints = tuple(
            wrist_joints if wrist_joints is not None else [j for j in arm_joints if j not in self.positioning_joints]
        )
        for group, names in (("positioning", self.positioning_joints), ("wrist", self.wrist_joints)):
            bad = [j for j in names if j not in self.arm_joints]
            if bad:
                raise JointGroupError(f"{self.urdf}: {group} joint(s) {', '.join(bad)} are not arm joints", group)
        self.n = len(self.arm_joints)
        self.nr = len(self.wheel_joints)
        self.arm_ids = [self.model.getJointId(j) for j in self.arm_joints]
        self.wheel_ids = [self.model.getJointId(j) for j in self.wheel_joints]
        # every link is a frame (Pinocchio's BODY frames, tree order): problems name any of them
        self.frames = tuple(dict.fromkeys(f.name for f in self.model.frames if f.type == pin.FrameType.BODY))
        self.sym = build_symbolic(self.model, self.arm_ids, self.wheel_ids, list(self.frames))
        self.positioning_index = np.array([self.arm_joints.index(j) for j in self.positioning_joints], dtype=int)
        self.wrist_index = np.array([self.arm_joints.index(j) for j in self.wrist_joints], dtype=int)

    # ------------------------------------------------------------------ data
    @property
    def end_effector(self) -> str:
        """The arm's last link: the deepest body frame moved by the last arm joint (e.g. ``camera``)."""
        last = self.arm_ids[-1]
        on_last = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY and f.parentJoint == last]
        return on_last[-1]

    def resolve_frame(self, name: str, what: str = "frame") -> str:
        """A frame (link) name of this robot; ``""`` is the end effector. PlannerError lists the frames."""
        if name == "":
            return self.end_effector
        if name not in self.frames:
            raise PlannerError(f"{what}: frame '{name}' not in the robot; frames (links): {', '.join(self.frames)}")
        return name

    @cached_property
    def arm_length(self) -> float:
        """The arm's length stretched out [m]: from joint origin to joint origin along the arm,
        then to the end effector's frame (fixed distances: the same in every configuration)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        points = [data.oMi[j].translation for j in self.arm_ids]
        points.append(data.oMf[self.model.getFrameId(self.end_effector)].translation)
        return float(np.linalg.norm(np.diff(np.array(points), axis=0), axis=1).sum())

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def lower(self) -> np.ndarray:
        """Arm joint lower limits (n,) [rad]; -inf for continuous joints."""
        return np.array([self._limit(j, upper=False) for j in self.arm_ids])

    @property
    def upper(self) -> np.ndarray:
        """Arm joint upper limits (n,) [rad]; +inf for continuous joints."""
        return np.array([self._limit(j, upper=True) for j in self.arm_ids])

    @property
    def velocity_limit(self) -> np.ndarray:
        """Arm joint rate limits (n,) [rad/s] from the URDF; +inf where it gives none (0, a placeholder)."""
        return _unspecified_is_inf([self.model.velocityLimit[self.model.joints[j].idx_v] for j in self.arm_ids])

    @property
    def effort_limit(self) -> np.ndarray:
        """Arm joint torque limits (n,) [N m] from the URDF ``<limit effort>``; +inf where it gives none."""
        return _unspecified_is_inf([self.model.effortLimit[self.model.joints[j].idx_v] for j in self.arm_ids])

    @property
    def acceleration_limit(self) -> np.ndarray:
        """Arm joint acceleration limits (n,) [rad/s^2]: the URDF ``<limit acceleration>`` attribute.

        URDF has no acceleration limit; this project reads an ``acceleration`` attribute
        on ``<limit>`` (Pinocchio and urdfdom ignore it). +inf where a joint has none or a
        placeholder >= :data:`PLACEHOLDER_LIMIT`.
        """
        return _unspecified_is_inf([self._urdf_acceleration.get(j, np.inf) for j in self.arm_joints])

    @property
    def wheel_effort_limit(self) -> np.ndarray:
        """Wheel torque limits (nr,) [N m] from the URDF ``<limit effort>`` of the wheel joints."""
        return _unspecified_is_inf([self.model.effortLimit[self.model.joints[j].idx_v] for j in self.wheel_ids])

    @property
    def wheel_velocity_limit(self) -> np.ndarray:
        """Wheel speed limits (nr,) [rad/s] from the URDF ``<limit velocity>`` of the wheel joints."""
        return _unspecified_is_inf([self.model.velocityLimit[self.model.joints[j].idx_v] for j in self.wheel_ids])

    def _limit(self, jid: int, upper: bool) -> float:
        jm = self.model.joints[jid]
        if jm.nq != 1:  # continuous joint: unbounded
            return float("inf") if upper else -float("inf")
        arr = self.model.upperPositionLimit if upper else self.model.lowerPositionLimit
        return float(arr[jm.idx_q])

    @property
    def wheel_spin_inertia(self) -> np.ndarray:
        """Spin inertia of each wheel about its axis (nr,) [kg m^2]."""
        return np.diag(self.reduced_inertia(np.zeros(self.n))[3 + self.n :, 3 + self.n :]).copy()

    def check_q(self, q, what: str = "q") -> np.ndarray:
        """Validate an arm configuration: length n, finite. Returns a float array."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.n,):
            raise PlannerError(
                f"{what} has shape {arr.shape}, expected ({self.n},) for arm joints {', '.join(self.arm_joints)}"
            )
        if not np.all(np.isfinite(arr)):
            bad = [self.arm_joints[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise PlannerError(f"{what} is not finite at joint(s) {', '.join(bad)}")
        return arr

    # --------------------------------------------------------- CasADi functions
    @cached_property
    def f_reduced(self) -> ca.Function:
        """q (n,) -> A (3+n+nr, 3+n+nr): reduced inertia over [omega_b, qdot, phidot]."""
        return ca.Function("reduced_inertia", [self.sym.q], [self.sym.A], ["q"], ["A"])

    @cached_property
    def f_full(self) -> ca.Function:
        """q (n,) -> M (6+n+nr square): locked-base-pose inertia (equals Pinocchio's CRBA)."""
        return ca.Function("full_inertia", [self.sym.q], [self.sym.M], ["q"], ["M"])

    @cached_property
    def f_momentum(self) -> ca.Function:
        """q (n,) -> (M~_w (3,3), M~_wm (3,n)), eq. (2)."""
        b = reduced_blocks(self.sym.A, self.n, self.nr)
        return ca.Function("momentum", [self.sym.q], [b["Mw"], b["Mwm"]], ["q"], ["Mw", "Mwm"]).expand()

    @cached_property
    def f_lambda(self) -> ca.Function:
        """q (n,) -> (Lambda_m, Lambda_r) (n,n) each, eq. (15)."""
        lam_m, lam_r = energy_inertia(self.sym.A, self.n, self.nr)
        return ca.Function("energy_inertia", [self.sym.q], [lam_m, lam_r], ["q"], ["Lm", "Lr"])

    def moved_by_arm(self, frame: str) -> bool:
        """Whether an arm joint moves ``frame`` (a link or frame of the URDF): False for one fixed
        to the base or carried by a wheel, whose Jacobian is zero at every configuration."""
        joint = self.model.frames[self.model.getFrameId(frame)].parentJoint
        while joint > 0:
            if joint in self.arm_ids:
                return True
            joint = self.model.parents[joint]
        return False

    def f_frame(self, frame: str) -> ca.Function:
        """q -> (position (3,), rotation (3,3), Jv (3,n), Jw (3,n)) of a frame, base frame."""
        if frame not in self.sym.frame_pos:
            raise PlannerError(f"frame '{frame}' not in {self.urdf.name}; frames: {', '.join(self.frames)}")
        s = self.sym
        return ca.Function(
            f"frame_{frame}", [s.q], [s.frame_pos[frame], s.frame_rot[frame], s.frame_jv[frame], s.frame_jw[frame]]
        )

    # ------------------------------------------------------------- numerics
    def momentum_matrices(self, q) -> tuple[np.ndarray, np.ndarray]:
        """M~_w (3,3) and M~_wm (3,n) of eq. (2) at arm angles ``q`` (n,) [rad].

        Base frame, wheels at rest, base linear motion eliminated (zero linear momentum).
        """
        mw, mwm = self.f_momentum(self.check_q(q))
        return np.array(mw), np.array(mwm)

    def reduced_inertia(self, q) -> np.ndarray:
        """Reduced inertia A (3+n+nr square) over [omega_b, qdot, phidot] at ``q``."""
        return np.array(self.f_reduced(self.check_q(q)))

    def blocks(self, q) -> dict:
        """Named blocks of the reduced inertia: Mw, Mwm, Mwr, Mm, Mr (numpy)."""
        return reduced_blocks(self.reduced_inertia(q), self.n, self.nr)

    def lambdas(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Lambda_m and Lambda_r (n, n) of eq. (15) at ``q``."""
        lm, lr = self.f_lambda(self.check_q(q))
        return np.array(lm), np.array(lr)

    def frame(self, q, name: str):
        """Position (3,), rotation (3,3), Jv (3,n), Jw (3,n) of frame ``name`` at ``q``."""
        pos, rot, jv, jw = (np.array(x) for x in self.f_frame(name)(self.check_q(q)))
        return pos.ravel(), rot, jv, jw

    # ---------------------------------------------------------------- batches
    @cached_property
    def momentum_batch(self) -> BatchFunction:
        """Compiled batch map Q (N, n) -> (M~_w (N,3,3), M~_wm (N,3,n))."""
        return BatchFunction(self.f_momentum)

    @cached_property
    def reduced_batch(self) -> BatchFunction:
        """Compiled batch map Q (N, n) -> A (N, 3+n+nr, 3+n+nr)."""
        return BatchFunction(self.f_reduced.expand())

    # -------------------------------------------------------------- Pinocchio
    def pin_configuration(self, q, base_quat=(0.0, 0.0, 0.0, 1.0), base_pos=(0.0, 0.0, 0.0), phi=None) -> np.ndarray:
        """Pinocchio configuration vector from arm angles, base pose and wheel angles."""
        qp = pin.neutral(self.model)
        qp[:3] = base_pos
        qp[3:7] = base_quat
        angles = list(zip(self.arm_ids, self.check_q(q)))
        angles += list(zip(self.wheel_ids, np.zeros(self.nr) if phi is None else phi))
        for jid, angle in angles:
            jm = self.model.joints[jid]
            if jm.nq == 2:  # continuous joints are stored as (cos, sin)
                qp[jm.idx_q : jm.idx_q + 2] = (np.cos(angle), np.sin(angle))
            else:
                qp[jm.idx_q] = angle
        return qp

    def pin_velocity(self, v_base, w_base, qdot, phidot=None) -> np.ndarray:
        """Pinocchio velocity vector: base linear and angular (base frame), arm and wheel rates."""
        v = np.zeros(self.model.nv)
        v[:3], v[3:6] = v_base, w_base
        rates = list(zip(self.arm_ids, qdot)) + list(
            zip(self.wheel_ids, np.zeros(self.nr) if phidot is None else phidot)
        )
        for jid, rate in rates:
            v[self.model.joints[jid].idx_v] = rate
        return v

    def velocity_index(self) -> np.ndarray:
        """Indices into Pinocchio's v of [base (6), arm (n), wheels (nr)]: our matrix order."""
        idx = list(range(6)) + [self.model.joints[j].idx_v for j in self.arm_ids]
        return np.array(idx + [self.model.joints[j].idx_v for j in self.wheel_ids])
