"""Named planning problems: ``problems/*.toml`` validated into frozen dataclasses.

A problem file has a common header and a ``[params]`` table whose schema is chosen
by ``kind``::

    name = "ptp-3phase"
    kind = "ptp"                 # selects the params dataclass
    robot = "ets7-7dof"          # a name under problems/robots/ or a path relative to the file
    default_planner = "rns-3phase"
    planners = ["rns-3phase", "joint-interp", ...]
    rw_planners = ["joint-interp", ...]   # optional: also run in RW mode by `planner report`
    full_only = ["nlp-reactionless"]      # optional: run by `planner report` with --full only
    description = "..."
    [joints]                     # optional: joint-name mapping for other URDFs
    [frames]                     # optional: task = "Link_EE", wrist = "..." (robot links)
    arm = [...]; wheels = [...]; positioning = [...]; wrist = [...]
    [params]
    ...
    [nlp]                        # optional: NLP settings (planner.planners.nlp.settings.ArmSettings)
    [limits]                     # optional: tighten the URDF's limits (planner.limits.LimitsTable)
"""

from __future__ import annotations

import copy
import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner.config import build, read_toml
from planner.errors import JointGroupError, PlannerError
from planner.ipopt_options import check_options
from planner.limits import Limits, LimitsTable, resolve
from planner.model.paths import PROBLEMS_DIR, resolve_urdf
from planner.model.robot import load_robot
from planner.planners.nlp.settings import ArmSettings
from planner.registry import check_kind, planner_names, problem_kinds, takers

DICT_NAME = "<dict>"  # how errors name a problem built by from_dict
# a problem name becomes part of file names (records, figures): one path component
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclass(frozen=True)
class JointMap:
    """Optional joint-name mapping (defaults as in :func:`planner.load_robot`)."""

    arm: tuple[str, ...] | None = None
    wheels: tuple[str, ...] | None = None
    positioning: tuple[str, ...] | None = None
    wrist: tuple[str, ...] | None = None

    def check(self, where: str) -> None:
        """Refuse a joint named twice in a group, or in both the arm and the wheels
        (or in both the positioning and the wrist subchain); ``where`` names the table."""
        for group in ("arm", "wheels", "positioning", "wrist"):
            names = getattr(self, group) or ()
            twice = sorted({j for j in names if names.count(j) > 1})
            if twice:
                raise PlannerError(f"{where}.{group}: joint(s) {', '.join(twice)} listed more than once")
        for a, b in (("arm", "wheels"), ("positioning", "wrist")):
            both = [j for j in getattr(self, a) or () if j in (getattr(self, b) or ())]
            if both:
                raise PlannerError(f"{where}.{b}: joint(s) {', '.join(both)} also in {a}; the groups must not overlap")


@dataclass(frozen=True)
class FrameMap:
    """Optional frame mapping: robot links (or frames) for the problem's task and wrist frames.

    task : the end effector that task-space planners steer (params ``task_frame`` /
        ``camera_frame``); wrist : the wrist centre of eq. (7) (params ``wrist_frame``)
    """

    task: str | None = None
    wrist: str | None = None


_FRAME_FIELDS = {"task": ("task_frame", "camera_frame"), "wrist": ("wrist_frame",)}


def apply_frames(params, frames: FrameMap, where: str):
    """The params with their frame fields set from the ``[frames]`` table (file and key named)."""
    names = {f.name for f in dataclasses.fields(params)}
    for key, targets in _FRAME_FIELDS.items():
        value = getattr(frames, key)
        if value is None:
            continue
        hit = [t for t in targets if t in names]
        if not hit:
            raise PlannerError(f"{where}.frames.{key}: this problem's kind has no {key} frame ({', '.join(targets)})")
        params = dataclasses.replace(params, **{hit[0]: value})
    return params


@dataclass(frozen=True)
class Header:
    name: str
    kind: str
    robot: str
    default_planner: str
    planners: tuple[str, ...]
    description: str = ""
    rw_planners: tuple[str, ...] = ()
    full_only: tuple[str, ...] = ()
    joints: JointMap = field(default_factory=JointMap)
    frames: FrameMap = field(default_factory=FrameMap)


@dataclass(frozen=True)
class Problem:
    """A loaded problem: header fields, kind-specific ``params`` and the source file."""

    name: str
    kind: str
    robot: str
    default_planner: str
    planners: tuple[str, ...]
    description: str
    joints: JointMap
    params: Any
    path: Path
    nlp: Any = None
    limits: LimitsTable = field(default_factory=LimitsTable)
    rw_planners: tuple[str, ...] = ()  # the planners `planner report` also runs in RW mode
    # the planners `planner report` runs only with --full (solves of tens of minutes): the
    # default report stays minutes long and says what it left out
    full_only: tuple[str, ...] = ()
    # params key -> the problem it names, for kinds whose planner runs other problems'
    # planners (``SUBPROBLEMS`` of the params class: energy-compare); loaded and checked here
    subproblems: dict = field(default_factory=dict)
    frames: FrameMap = field(default_factory=FrameMap)  # as written: errors name [frames] keys
    params_keys: frozenset = frozenset()  # the [params] keys as written (q_i or q_i_deg)

    def params_key(self, name: str) -> str:
        """The ``[params]`` key the file wrote for field ``name`` (``NAME_deg`` if in degrees)."""
        return f"{name}_deg" if f"{name}_deg" in self.params_keys else name

    def load_robot(self):
        """The problem's robot, with its joint mapping applied; its task and wrist frames
        must be moved by the arm (a frame fixed to the base gives a zero Jacobian)."""
        j = self.joints
        self.urdf()
        try:
            robot = load_robot(self.robot_path(), j.arm, j.wheels, j.positioning, j.wrist)
        except JointGroupError as exc:
            if getattr(j, exc.group) is None:  # the URDF's own default groups: not this file's
                raise
            raise PlannerError(f"{self.path}.joints.{exc.group}: {exc}") from None
        for key, fields in _FRAME_FIELDS.items():
            for field_name in fields:
                frame = getattr(self.params, field_name, "")
                # the key the file wrote: [frames] sets the params field
                where = f"{self.path}.frames.{key}" if getattr(self.frames, key) else f"{self.path}.params.{field_name}"
                if frame and frame not in robot.frames:
                    raise PlannerError(
                        f"{where}: no frame '{frame}' in the robot; frames (links): {', '.join(robot.frames)}"
                    )
                if frame and not robot.moved_by_arm(frame):
                    raise PlannerError(
                        f"{where}: '{frame}' is moved by no arm joint (fixed to the base or a wheel); "
                        "expected a link of the arm"
                    )
        return robot

    def resolved_limits(self, robot) -> Limits:
        """The robot's URDF limits tightened by this problem's ``[limits]`` table."""
        return resolve(robot, self.limits, f"{self.path}.limits")

    def robot_path(self) -> Path | str:
        cand = (self.path.parent / self.robot) if self.robot.endswith(".urdf") else None
        return cand if cand is not None else self.robot

    def urdf(self) -> Path:
        """The robot's URDF file; a robot that is not there is refused naming ``FILE.robot``."""
        try:
            return resolve_urdf(self.robot_path())
        except PlannerError as exc:
            raise PlannerError(f"{self.path}.robot: {exc}") from None

    def input_files(self) -> set[Path]:
        """Every file the problem reads (resolved): its own, its robot's URDF, its subproblems'."""
        files = {self.path.resolve(), self.urdf().resolve()}
        for sub in self.subproblems.values():
            files |= sub.input_files()
        return files


def _check_listed(header: Header, key: str, where: str, each=None) -> None:
    """Every planner of the header's list ``key`` is one of the problem's ``planners``,
    listed once; ``each(i, name)`` checks each entry further, in order."""
    names = getattr(header, key)
    for i, pname in enumerate(names):
        if pname not in header.planners:
            raise PlannerError(f"{where}.{key}[{i}]: '{pname}' is not listed in planners")
        if each is not None:
            each(i, pname)
    if len(set(names)) != len(names):
        raise PlannerError(f"{where}.{key}: a planner is listed twice")


def _check_rw_planners(header: Header, objective: str, where: str) -> None:
    """Every RW-mode planner of the report is one of the problem's and takes ``--wheels``; an
    NLP planner among them needs the attitude objective (``objective``: the ``[nlp]`` one)."""
    rw, nlp = takers("wheels"), takers("objective")

    def takes_wheels(i: int, pname: str) -> None:
        if pname not in rw:
            raise PlannerError(
                f"{where}.rw_planners[{i}]: planner '{pname}' has no RW mode; RW planners: {', '.join(rw)}"
            )
        if pname in nlp and objective != "attitude":  # --wheels plans the wheels for the attitude
            raise PlannerError(
                f'{where}.rw_planners[{i}]: \'{pname}\' in RW mode needs [nlp] objective = "attitude", got "{objective}"'
            )

    _check_listed(header, "rw_planners", where, takes_wheels)


def named_file(name_or_path: str | Path, directory: Path, what: str) -> Path:
    """A ``.toml`` path as given (it must exist), or ``directory/NAME.toml`` for a name;
    ``what`` ('problem', 'suite') names the kind in the one-line error."""
    p = Path(name_or_path)
    if p.suffix.lower() == ".toml":  # UP.TOML is a path too, not a name
        if p.exists() and not p.is_file():
            raise PlannerError(f"{p}: not a regular file; expected a {what} TOML file")
        if not p.is_file():
            raise PlannerError(f"{p}: {what} file not found")
        return p
    if not NAME_PATTERN.fullmatch(str(name_or_path)):
        raise PlannerError(
            f"{what} '{name_or_path}': expected a {what} name (letters, digits, '.', '_', '-') or a .toml path"
        )
    cand = directory / f"{name_or_path}.toml"
    if not cand.is_file():
        known = ", ".join(sorted(q.stem for q in directory.glob("*.toml") if q.is_file())) or "none"
        raise PlannerError(f"unknown {what} '{name_or_path}'; known {what}s: {known}")
    return cand


def problem_path(name_or_path: str | Path, referrer: Path | None = None) -> Path:
    """File of a named problem (``problems/NAME.toml``) or a given path; a relative .toml
    path named inside the file ``referrer`` is taken from that file's directory (as a
    problem's ``robot`` URDF path is), not from the working directory."""
    if referrer is not None and str(name_or_path).endswith(".toml") and not Path(name_or_path).is_absolute():
        name_or_path = Path(referrer).parent / name_or_path
    return named_file(name_or_path, PROBLEMS_DIR, "problem")


def list_problems() -> list[str]:
    """Names of the problems under ``problems/``."""
    return sorted(p.stem for p in PROBLEMS_DIR.glob("*.toml") if p.is_file())


def _subproblems(params, where: str, stack: tuple[Path, ...]) -> dict:
    """The problems named by the ``SUBPROBLEMS`` keys of ``params``, loaded; an error names the
    key. ``stack``: the files being loaded, so that a problem cannot name itself through others."""
    out = {}
    for key in getattr(type(params), "SUBPROBLEMS", ()):
        try:
            path = problem_path(getattr(params, key), Path(where))
            if path.resolve() in stack:
                raise PlannerError(f"'{getattr(params, key)}' names a problem that is being loaded (a cycle)")
            out[key] = _load(path, (*stack, path.resolve()))
        except PlannerError as exc:
            raise PlannerError(f"{where}.params.{key}: {exc}") from None
    return out


def load_problem(name_or_path: str | Path) -> Problem:
    """Load and validate a problem file; every error names the file and the key."""
    path = problem_path(name_or_path)
    return _load(path, (path.resolve(),))


def nlp_settings(raw: dict | None, where: str) -> ArmSettings | None:
    """An ``[nlp]`` table (None when the file has none) validated, its keys named from ``where``."""
    if raw is None:
        return None
    nlp = build(ArmSettings, raw, f"{where}.nlp")
    check_options(nlp.ipopt.options(), f"{where}.nlp.ipopt")
    return nlp


def from_dict(data: dict, directory: str | Path = ".") -> Problem:
    """A problem from a dict of a problem file's tables, without writing TOML.

    Parameters
    ----------
    data : dict
        What :func:`load_problem` reads from a file: ``name``, ``kind``, ``robot``, ...,
        ``params`` (degrees in ``*_deg`` keys, radians otherwise), optional ``limits``,
        ``nlp``, ``joints``, ``frames``; checked the same way (unknown keys are errors).
        It is not changed.
    directory : str or Path
        Where its relative paths (the robot's URDF, subproblem files) are taken from.

    Errors name the keys as ``<dict>.params.KEY``.
    """
    return _build(copy.deepcopy(data), Path(directory) / DICT_NAME, ())


def _load(path: Path, stack: tuple[Path, ...]) -> Problem:
    return _build(read_toml(path), path, stack)


def _build(data: dict, path: Path, stack: tuple[Path, ...]) -> Problem:
    """The problem of a file's tables ``data`` (consumed) read from ``path``."""
    where = DICT_NAME if path.name == DICT_NAME else str(path)
    params_raw = data.pop("params", None)
    if params_raw is None:
        raise PlannerError(f"{where}: missing table [params]")
    nlp_raw = data.pop("nlp", None)
    limits = build(LimitsTable, data.pop("limits", {}), f"{where}.limits")
    header = build(Header, data, where)
    if not NAME_PATTERN.fullmatch(header.name):
        raise PlannerError(
            f"{where}.name: {header.name!r} is not a valid problem name (letters, digits, '.', '_', '-'; "
            "not starting with '.', '_' or '-'): it names output files"
        )
    if (
        path.parent.resolve() == PROBLEMS_DIR.resolve() and path.name != DICT_NAME and header.name != path.stem
    ):  # names its outputs
        raise PlannerError(
            f"{where}.name: '{header.name}' differs from the file's name '{path.stem}'; expected them equal"
        )
    header.joints.check(f"{where}.joints")
    kinds = problem_kinds()
    if header.kind not in kinds:
        raise PlannerError(f"{where}.kind: unknown kind '{header.kind}'; known kinds: {', '.join(sorted(kinds))}")
    valid = planner_names()
    for pname in (*header.planners, header.default_planner):
        if pname not in valid:
            raise PlannerError(f"{where}.planners: unknown planner '{pname}'; valid planners: {', '.join(valid)}")
    if header.default_planner not in header.planners:
        raise PlannerError(f"{where}.default_planner: '{header.default_planner}' is not listed in planners")
    for i, pname in enumerate(header.planners):
        check_kind(pname, header.kind, f"{where}.planners[{i}]")
    params = apply_frames(build(kinds[header.kind], params_raw, f"{where}.params"), header.frames, where)
    nlp = nlp_settings(nlp_raw, where)
    _check_rw_planners(header, (nlp or ArmSettings()).objective, where)
    _check_listed(header, "full_only", where)  # the planners the report runs only with --full
    subproblems = _subproblems(params, where, stack)
    return Problem(
        name=header.name,
        kind=header.kind,
        robot=header.robot,
        default_planner=header.default_planner,
        planners=header.planners,
        description=header.description,
        joints=header.joints,
        params=params,
        path=path,
        nlp=nlp,
        limits=limits,
        rw_planners=header.rw_planners,
        full_only=header.full_only,
        subproblems=subproblems,
        frames=header.frames,
        params_keys=frozenset(params_raw) if isinstance(params_raw, dict) else frozenset(),
    )
