"""PNG figures of result records (headless, matplotlib Agg).

``plot_solve(record, problem, outdir)`` writes, for one planner: joint angles and rates,
coupling angular momentum M~_wm qdot (paper Fig. 8), base-attitude deviation
(Figs. 5, 9), wrist deflection for inspection problems (Fig. 6) and arm snapshots drawn
over the base box (Figs. 10-12). ``plot_compare(records, problem, outdir)`` writes the
deviation of every planner side by side and their snapshots. Everything is computed
from the record and the problem's robot (URDF) alone.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planner.model.attitude import deviation_deg  # noqa: E402
from planner.planners.frames import arm_points, base_box, frame_positions  # noqa: E402
from planner.record import save_figure  # noqa: E402
from planner.report.energy_plots import plot_analysis

_AXES = ("roll", "pitch", "yaw")


def _arrays(record: dict):
    return (
        np.asarray(record["t"], dtype=float),
        np.asarray(record["q"], dtype=float),
        np.asarray(record["qdot"], dtype=float),
    )


SHADE = {"color": "0.88", "zorder": 0}  # the reactionless phases' background
BOUNDARY = {"color": "0.6", "lw": 0.6, "ls": ":"}  # phase boundaries
RL_LABEL = "reactionless phase"


def _shade_phases(ax, record: dict) -> None:
    """Grey background over the reactionless phases; dotted lines at phase boundaries.

    The first shaded span is labelled ``"reactionless phase"`` and the first boundary
    ``"phase boundary"``, so that the axes' legend explains them.
    """
    shaded = bounded = False
    for ph in record.get("phases", []):
        if ph["reactionless"]:
            ax.axvspan(ph["t0"], ph["t1"], **SHADE, label=None if shaded else RL_LABEL)
            shaded = True
        ax.axvline(ph["t1"], **BOUNDARY, label=None if bounded else "phase boundary")
        bounded = True


def _phase_handles(records: list[dict]) -> list:
    """Legend entries of the shading and of the boundary lines (the shading only if a record has it)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = []
    if any(ph["reactionless"] for r in records for ph in r.get("phases", [])):
        handles.append(Patch(facecolor=SHADE["color"], edgecolor="0.6", label=RL_LABEL))
    if any(r.get("phases") for r in records):
        handles.append(Line2D([], [], **BOUNDARY, label="phase boundary"))
    return handles


def _save(fig, path: Path) -> Path:
    try:
        return save_figure(fig, path, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)  # pyplot keeps every open figure: close it even when the save failed


def _stem(record: dict) -> str:
    mode = "-rw" if record.get("mode") == "rw" else ""
    return f"{record['problem']}_{record['planner']}{mode}"


def plot_joints(record: dict, outdir: Path) -> Path:
    """Joint angles [deg] and rates [deg/s] vs. time."""
    t, q, qd = _arrays(record)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, name in enumerate(record["joint_names"]):
        axs[0].plot(t, np.rad2deg(q[:, k]), label=name)
        axs[1].plot(t, np.rad2deg(qd[:, k]), label=name)
    axs[0].set_ylabel("joint angle [deg]")
    axs[1].set_ylabel("joint rate [deg/s]")
    axs[1].set_xlabel("t [s]")
    for ax in axs:
        _shade_phases(ax, record)
    axs[0].legend(ncol=4, fontsize=7)
    axs[0].set_title(f"{record['problem']} / {record['planner']}: joints (grey: reactionless)")
    return _save(fig, outdir / f"{_stem(record)}_joints.png")


def plot_coupling(record: dict, robot, outdir: Path) -> Path:
    """Coupling angular momentum M~_wm qdot [N m s] vs. time (Fig. 8)."""
    t, q, qd = _arrays(record)
    _, mwm = robot.momentum_batch(q)
    h = np.einsum("kij,kj->ki", mwm, qd)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, name in enumerate("xyz"):
        ax.plot(t, h[:, k], label=name)
    _shade_phases(ax, record)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("M~_wm qdot [N m s]")
    ax.legend()
    ax.set_title(f"{record['planner']}: coupling angular momentum")
    return _save(fig, outdir / f"{_stem(record)}_coupling.png")


def _deviation_axes(ax, record: dict) -> None:
    t = np.asarray(record["t"], dtype=float)
    dev = deviation_deg(np.asarray(record["base_quat"], dtype=float), record.get("drift_quat"))
    for k, name in enumerate(_AXES):
        ax.plot(t, dev[:, k], label=name)
    _shade_phases(ax, record)
    ax.set_ylabel("deviation [deg]")
    ax.set_title(f"{record['planner']} ({record.get('mode', 'free-floating')})", fontsize=9)


def plot_deviation(record: dict, outdir: Path) -> Path:
    """Base-attitude deviation roll/pitch/yaw [deg] (ZYX of R0^T R) vs. time (Figs. 5, 9)."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    _deviation_axes(ax, record)
    ax.set_xlabel("t [s]")
    ax.legend()
    return _save(fig, outdir / f"{_stem(record)}_deviation.png")


def plot_wrist(record: dict, robot, frame: str, outdir: Path) -> Path:
    """Wrist-position deflection from the initial one [mm] (Fig. 6)."""
    t, q, _ = _arrays(record)
    pos, _ = frame_positions(robot, frame, q)
    dx = 1e3 * (pos - pos[0])
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, name in enumerate("xyz"):
        ax.plot(t, dx[:, k], label=name)
    ax.plot(t, np.linalg.norm(dx, axis=1), "k--", label="|dx|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("wrist deflection [mm]")
    ax.legend()
    ax.set_title(f"{record['planner']}: wrist deflection")
    return _save(fig, outdir / f"{_stem(record)}_wrist.png")


def _snapshot_axes(axs, record: dict, robot, count: int) -> None:
    t, q, _ = _arrays(record)
    idx = np.unique(np.linspace(0, len(t) - 1, count).round().astype(int))
    pts = arm_points(robot, q[idx])
    box = base_box(robot.urdf)
    colors = plt.cm.viridis(np.linspace(0, 1, len(idx)))
    for ax, (i, j), label in zip(axs, ((0, 2), (0, 1)), ("side (x-z)", "top (x-y)")):
        ax.add_patch(
            plt.Rectangle((-box[i] / 2, -box[j] / 2), box[i], box[j], fc="0.85", ec="0.4", zorder=0, label="base")
        )
        for c, p, k in zip(colors, pts, idx):
            ax.plot(p[:, i], p[:, j], "-o", color=c, ms=2.5, lw=1.5, label=f"t = {t[k]:.1f} s")
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.set_title(f"{record['planner']}: {label}", fontsize=9)
    axs[0].legend(fontsize=6, loc="best")


def plot_snapshots(record: dict, robot, outdir: Path, count: int = 7) -> Path:
    """Arm snapshots over the base box, side and top views (Figs. 10-12)."""
    fig, axs = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    _snapshot_axes(axs, record, robot, count)
    return _save(fig, outdir / f"{_stem(record)}_snapshots.png")


def plot_solve(record: dict, problem, outdir) -> list[Path]:
    """Every figure of one record; returns the PNG paths written under ``outdir``."""
    outdir = Path(outdir)
    robot = problem.load_robot()
    paths = [
        plot_joints(record, outdir),
        plot_coupling(record, robot, outdir),
        plot_deviation(record, outdir),
        plot_snapshots(record, robot, outdir),
    ]
    wrist = getattr(problem.params, "wrist_frame", None)
    if wrist is not None:
        paths.append(plot_wrist(record, robot, wrist, outdir))
    return paths


def plot_record(record: dict, problem, outdir) -> list[Path]:
    """Figures of any record: trajectories by :func:`plot_solve`, analyses by their own plotter."""
    if record.get("mode") == "analysis":  # sweeps and energy tables carry no trajectory
        return plot_analysis(record, problem, outdir)
    return plot_solve(record, problem, outdir)


def plot_compare(records: list[dict], problem, outdir) -> list[Path]:
    """Deviation of every planner side by side (Figs. 5, 9) and their snapshots (Figs. 11, 12)."""
    outdir = Path(outdir)
    robot = problem.load_robot()
    fig, axs = plt.subplots(
        len(records), 1, figsize=(8, 0.9 + 2.6 * len(records)), sharex=True, squeeze=False, layout="constrained"
    )
    lim = max(float(np.abs(deviation_deg(np.asarray(r["base_quat"]), r.get("drift_quat"))).max()) for r in records)
    for ax, rec in zip(axs[:, 0], records):
        _deviation_axes(ax, rec)
        ax.set_ylim(-1.1 * lim - 1e-9, 1.1 * lim + 1e-9)  # common scale: the planners compare at a glance
    axs[-1, 0].set_xlabel("t [s]")
    # one legend for every panel, below them all: the three angles and what the shading means
    lines = [h for h in axs[0, 0].get_lines() if h.get_label() in _AXES]
    fig.legend(handles=lines + _phase_handles(records), loc="outside lower center", ncol=5, fontsize=9)
    reference = "R_d(t)^T R(t) (R_d: the drift)" if any("drift_quat" in r for r in records) else "R(0)^T R(t)"
    fig.suptitle(f"{problem.name}: base-attitude deviation, ZYX angles of {reference}, common scale", fontsize=10)
    paths = [_save(fig, outdir / f"{problem.name}_compare_deviation.png")]
    fig, axs = plt.subplots(len(records), 2, figsize=(11, 4.5 * len(records)), squeeze=False, layout="constrained")
    for row, rec in zip(axs, records):
        _snapshot_axes(row, rec, robot, 5)
    paths.append(_save(fig, outdir / f"{problem.name}_compare_snapshots.png"))
    return paths
