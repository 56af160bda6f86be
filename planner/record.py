"""Result records (SPEC "Result records"): metrics from a simulation, JSON output."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.model.attitude import deviation_deg, rotation_angle_deg
from planner.model.paths import PROBLEMS_DIR, PROBLEMS_NAME, REPO_ROOT
from planner.model.rns import relative_residual


@dataclass(frozen=True)
class Phase:
    """A time interval of a plan [s]; ``reactionless`` phases must satisfy M~_wm qdot = 0."""

    name: str
    t0: float
    t1: float
    reactionless: bool


def reactionless_mask(t: np.ndarray, phases) -> np.ndarray:
    """Samples that lie inside a reactionless phase (boundaries included).

    No tolerance: a sample a rounding error before a phase's start (an NLP's switch time
    is a decision variable) is the previous phase's, at rest but not at zero rate.
    """
    mask = np.zeros(len(t), dtype=bool)
    for ph in phases:
        if ph.reactionless:
            mask |= (t >= ph.t0) & (t <= ph.t1)
    return mask


def metrics(sim, phases) -> dict:
    """SPEC metrics of a simulation: deviations [deg] (roll/pitch/yaw, and the rotation angle
    from the start attitude, or from the drift when the system carries momentum), energies
    [J, J s], RW torque [N m], residual.

    ``T_sum``/``T_max`` are eq. (24)'s: the kinetic energy with the wheels holding the base
    (what a wheel-mode plan would need); ``T_sum_motion`` integrates the simulated
    system's own kinetic energy. ``rw_saturated_s``: time [s] a wheel limit cut the torque.
    """
    dev = deviation_deg(sim.quat, sim.drift_quat)
    rotation = rotation_angle_deg(sim.quat, sim.drift_quat)
    mask = reactionless_mask(sim.t, phases)
    resid = relative_residual(sim.mwm[mask], sim.qdot[mask]) if mask.any() else None
    return {
        "max_dev_deg": np.abs(dev).max(axis=0).tolist(),
        "final_dev_deg": dev[-1].tolist(),
        "max_rotation_deg": float(rotation.max()),
        "final_rotation_deg": float(rotation[-1]),
        "T_sum": float(np.trapezoid(sim.energy, sim.t)),
        "T_max": float(sim.energy.max()),
        "T_sum_motion": float(np.trapezoid(sim.motion_energy, sim.t)),
        "max_rw_torque": float(np.abs(sim.wheel_torque).max()) if sim.wheel_torque.size else 0.0,
        "rw_saturated_s": float(np.sum(np.diff(sim.t)[sim.saturated])) if sim.wheels else 0.0,
        "max_reactionless_residual": None if resid is None else float(resid.max()),
    }


def solver_info(status="success", return_status="closed_form", iterations=0, solve_time_s=0.0, cost=None, **extra):
    """The ``solver`` block of a record; NLP planners add primal/dual infeasibility.

    ``success`` is False only in the record of a failed solve's best iterate (``status``
    'failed'), which ``planner solve --out`` writes for inspection."""
    return {
        "status": status,
        "success": status == "success",
        "return_status": return_status,
        "iterations": int(iterations),
        "solve_time_s": float(solve_time_s),
        "cost": None if cost is None else float(cost),
        **extra,
    }


def relative_path(path: Path) -> str:
    """How a record names a file: ``problems/...`` for a named problem's file (wherever the
    problems are installed), relative to the repository when inside it, else absolute."""
    path = Path(path).resolve()
    for root, prefix in ((PROBLEMS_DIR.resolve(), Path(PROBLEMS_NAME)), (REPO_ROOT, Path())):
        with contextlib.suppress(ValueError):
            return str(prefix / path.relative_to(root))
    return str(path)


def absolute_path(text: str) -> Path:
    """The file a record names (see :func:`relative_path`)."""
    path = Path(text)
    if path.is_absolute():
        return path
    if path.parts and path.parts[0] == PROBLEMS_NAME:
        return PROBLEMS_DIR.joinpath(*path.parts[1:])
    return REPO_ROOT / path


RECORD_FORMAT = 1  # a record's ``format``: what :func:`planner.saved.load_record` reads back
RECORD_DT = 0.01  # [s] between a record's samples (the simulation's step when that is longer)
# a phase shorter than this many samples moves unseen between them: its peak rates and the
# attitude it leaves are not what the record and its validity check read
MIN_PHASE_SAMPLES = 10


def check_sampled(durations, dt: float, where: str) -> None:
    """Refuse a phase too short for its record: fewer than ``MIN_PHASE_SAMPLES`` samples.

    Parameters
    ----------
    durations : sequence of float
        The phases' durations [s].
    dt : float
        The simulation step [s]; the record's samples are ``max(dt, RECORD_DT)`` apart.
    where : str
        The file and key the durations came from (``path.params.durations``); an index is
        appended when there is more than one.
    """
    spacing = max(dt, RECORD_DT)
    shortest = MIN_PHASE_SAMPLES * spacing
    for k, duration in enumerate(durations):
        if duration < shortest:
            key = f"{where}[{k}]" if len(durations) > 1 else where
            raise PlannerError(
                f"{key}: {duration:g} s is shorter than {MIN_PHASE_SAMPLES} samples of the record "
                f"({spacing:g} s apart), so its motion would go unseen between them; expected >= {shortest:g} s"
            )


def make_record(problem: str, planner: str, robot, sim, phases, solver: dict, extra=None, record_dt: float = RECORD_DT):
    """Assemble a SPEC result record from a :class:`planner.model.simulate.Simulation`.

    ``q``/``qdot``/``base_quat`` are sampled every ``record_dt`` seconds (and at the
    final time); metrics are computed on the full simulation grid.
    """
    step = max(1, int(round(record_dt / (sim.t[1] - sim.t[0]))))
    idx = np.unique(np.r_[np.arange(0, len(sim.t), step), len(sim.t) - 1])
    rec = {
        "format": RECORD_FORMAT,
        "problem": problem,
        "planner": planner,
        "robot": relative_path(robot.urdf),
        "joint_names": list(robot.arm_joints),
        "wheel_names": list(robot.wheel_joints),
        "mode": "rw" if sim.wheels else "free-floating",
        "t": sim.t[idx].tolist(),
        "q": sim.q[idx].tolist(),
        "qdot": sim.qdot[idx].tolist(),
        "base_quat": sim.quat[idx].tolist(),
        "wheel_rate": sim.wheel_rate[idx].tolist(),
        "initial_momentum": sim.momentum.tolist(),
        "phases": [asdict(p) for p in phases],
        "metrics": metrics(sim, phases),
        "solver": solver,
    }
    if np.any(sim.momentum != 0):  # the reference the deviations are measured from
        rec["drift_quat"] = sim.drift_quat[idx].tolist()
    if sim.wheels:  # what an independent re-integration with the wheels' momentum needs
        rec["wheel_joint_names"] = list(robot.wheel_joints)
        rec["wheel_q"] = sim.wheel_angle[idx].tolist()
        rec["wheel_qdot"] = sim.wheel_rate[idx].tolist()
        rec["rw_torque"] = sim.wheel_torque[np.minimum(idx, len(sim.wheel_torque) - 1)].tolist()
    if extra:
        rec["metrics"].update(extra)
    return rec


def _clean(obj):
    """JSON-safe copy: numpy to lists and floats, NaN/inf to None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# an atomic write's temporary file: ``.NAME.XXXXXXXX.tmp`` beside NAME (tempfile.mkstemp)
TMP_SUFFIX = ".tmp"
PROTECTED_DIRS = ("problems", "results/reference")  # below the repository: never an output place
PROBE_PREFIX = ".planner-probe."  # the file that proves a place writable, removed at once


def refuse_protected(path: str | Path, what: str) -> None:
    """Refuse an output path inside ``problems/`` or ``results/reference/`` (problem files,
    URDFs and the regression data: inputs; ``planner reference update`` writes the latter)."""
    resolved = Path(path).resolve()
    for rel in PROTECTED_DIRS:
        root = absolute_path(rel).resolve()
        if resolved == root or root in resolved.parents:
            raise PlannerError(f"{what} {path}: inside {rel}/, which holds inputs; expected a path outside it")


def check_output_file(path: str | Path, what: str = "--out") -> Path:
    """Refuse an output file path before any work: an existing directory, symlink, FIFO or
    device node (never replaced), a parent that is not a directory, an unwritable place, or
    a path ending in '/' (a directory's name: ``Path`` would drop the slash)."""
    if str(path).endswith(("/", os.sep)):
        raise PlannerError(f"{what} {path}: ends in '/', a directory; expected the path of a file to write")
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = "a symlink" if path.is_symlink() else ("a directory" if path.is_dir() else "not a regular file")
        raise PlannerError(f"{what} {path}: is {kind}; expected a regular file to write (it is not replaced)")
    _check_place(path.parent, path, what)
    return path


def check_output_dir(path: str | Path, what: str = "--plot") -> Path:
    """Refuse an output directory path before any work: an existing symlink or non-directory,
    an ancestor that is not a directory, an unwritable place."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise PlannerError(f"{what} {path}: exists and is not a directory")
    _check_place(path, path, what)
    return path


def _check_place(place: Path, path: Path, what: str) -> None:
    """The nearest existing one of ``place`` and its ancestors must be a writable directory
    (it is where ``path`` or its missing parents get created)."""
    while not place.exists() and place != place.parent:
        place = place.parent
    if not place.is_dir():
        raise PlannerError(f"{what} {path}: {place} is not a directory")
    if not os.access(place, os.W_OK | os.X_OK):
        raise PlannerError(f"{what} {path}: {place} is not writable")
    try:  # os.access says yes to root everywhere: a real file tells (/sys, a read-only mount)
        fd, probe = tempfile.mkstemp(dir=place, prefix=PROBE_PREFIX, suffix=TMP_SUFFIX)
    except OSError as exc:
        raise PlannerError(f"{what} {path}: {place} is not writable: {exc.strerror or exc}") from None
    try:
        os.close(fd)
    finally:
        Path(probe).unlink(missing_ok=True)


def temp_glob(name: str) -> str:
    """Glob of the temporary files an atomic write of ``name`` (itself a glob) leaves when killed."""
    return f".{name}.*{TMP_SUFFIX}"


def _write_atomic(path: str | Path, write, what: str, binary: bool) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path``, then rename it onto ``path``.

    The rename replaces a directory entry, never the file a symlink points to, and
    :func:`check_output_file` refuses a symlink, FIFO or device node before that.
    """
    path = check_output_file(path, what)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP_SUFFIX)
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp creates 0600
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8") as fh:
            write(fh)
        os.replace(tmp, path)
    except OSError as exc:
        raise PlannerError(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and Path(tmp).exists():
            Path(tmp).unlink(missing_ok=True)
    return path


def write_text_atomic(path: str | Path, text: str, what: str = "--out") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, with the permissions of a plain file
    under the umask (0644 under umask 022).

    Parameters
    ----------
    path : str or Path
        The file; an existing symlink, FIFO, device node or directory is refused.
    text : str
        The contents.
    what : str
        How the messages name the file (``--out``, ``report``, ...).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    PlannerError
        A bad or unwritable place, a failed write (no partial file is left).
    """
    return _write_atomic(path, lambda fh: fh.write(text), what, binary=False)


def write_bytes_atomic(path: str | Path, data: bytes, what: str = "--out") -> Path:
    """Write ``data`` to ``path`` atomically, like :func:`write_text_atomic`."""
    return _write_atomic(path, lambda fh: fh.write(data), what, binary=True)


def save_figure(fig, path: str | Path, what: str = "figure", **savefig_kw) -> Path:
    """Save a matplotlib figure atomically, like :func:`write_text_atomic`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; its format follows the suffix of ``path`` (``.png``).
    path : str or Path
        The file; an existing symlink, FIFO, device node or directory is refused.
    what : str
        How the messages name the file.
    **savefig_kw
        Passed to ``fig.savefig`` (``dpi``, ``bbox_inches``, ...).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    PlannerError
        A bad or unwritable place, a failed write (no partial file is left).
    """
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return _write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, **savefig_kw), what, binary=True)


def write_record(record: dict, path: str | Path, what: str = "--out") -> Path:
    """Write a record as JSON atomically: a failed write leaves no partial file (see :func:`write_text_atomic`)."""
    return write_text_atomic(path, json.dumps(_clean(record)), what)


def read_record(path: str | Path) -> dict:
    """Load a record written by :func:`write_record` (any JSON value: callers check it is an object)."""
    return json.loads(Path(path).read_text())
