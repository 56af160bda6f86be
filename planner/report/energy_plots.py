"""PNG figures of the energy analyses (paper Figs. 14-19), drawn from records alone.

``plot_analysis(record, problem, outdir)`` dispatches on the problem kind. Figures use
``matplotlib.figure.Figure`` directly (no pyplot state, any backend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from planner.errors import PlannerError
from planner.record import save_figure

RW_COLOR = "tab:red"
RL_COLOR = "tab:green"


def _save(fig: Figure, outdir: Path, name: str) -> Path:
    return save_figure(fig, Path(outdir) / name, dpi=110, bbox_inches="tight")


def _map(ax, x, y, z, title: str, label: str, norm=None, cmap="viridis"):
    """A pcolormesh of z (len(x), len(y)) with x horizontal [rad]."""
    mesh = ax.pcolormesh(np.asarray(x), np.asarray(y), np.asarray(z).T, shading="nearest", norm=norm, cmap=cmap)
    ax.set_title(title, fontsize=9)
    ax.figure.colorbar(mesh, ax=ax, label=label)
    return mesh


def det_unit(rows: int) -> str:
    """Unit of ``sqrt(det(M M^T))`` for ``rows`` coupled rows of M~_wm [kg m^2 each]: (kg m^2)^rows.

    The swept subchain of k joints has k - 1 coupled rows (a 1-D reaction null space), and
    the determinant is the norm of their cofactor vector (``planner.analysis.energy``), a product
    of ``rows`` entries: ``kg m^2`` for one row, ``kg^3 m^6`` for the 4-DoF positioning chain.
    """
    return "kg m^2" if rows == 1 else f"kg^{rows} m^{2 * rows}"


def _one_minus(c) -> np.ndarray:
    """1 - C_err, floored for a log colour scale."""
    return np.maximum(1.0 - np.asarray(c, dtype=float), 1e-12)


def plot_planar(record: dict, problem, outdir: Path) -> list[Path]:
    """Fig. 14 (C_err map) and Fig. 17 (low C_err against the coupling inertia) of the planar model."""
    m = record["metrics"]
    th1, th2 = m["axes"]
    cerr = np.asarray(m["cerr_map"])
    det = np.asarray(m["det_map"])
    bound = np.asarray(m["bound_map"])
    low = cerr < m["low_cerr"]
    g1, g2 = np.meshgrid(th1, th2, indexing="ij")
    d = m["model"]["shoulder_offset"]

    fig = Figure(layout="constrained", figsize=(10, 4))
    ax1, ax2 = fig.subplots(1, 2)
    _map(ax1, th1, th2, cerr, f"C_err (mean {m['mean_cerr']:.5f}, min {m['min_cerr']:.3f})", "C_err")
    _map(ax2, th1, th2, _one_minus(cerr), "1 - C_err (log)", "1 - C_err", norm=LogNorm())
    for ax in (ax1, ax2):
        ax.set_xlabel("theta1 [rad]")
        ax.set_ylabel("theta2 [rad]")
    fig.suptitle(f"{record['problem']}: C_err, 2-DoF planar arm, shoulder offset {d:g} m (paper Fig. 14)")
    paths = [_save(fig, outdir, f"{record['problem']}_fig14_cerr.png")]

    fig = Figure(layout="constrained", figsize=(15, 4.2))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    _map(ax1, th1, th2, _one_minus(cerr), f"1 - C_err; C_err < {m['low_cerr']} marked", "1 - C_err", norm=LogNorm())
    _map(ax2, th1, th2, det, "|M~_wm| (z row) [kg m^2]", f"|M~_wm| [{det_unit(1)}]", norm=LogNorm(), cmap="magma")
    for ax in (ax1, ax2):
        ax.plot(g1[low], g2[low], "o", mfc="none", mec="red", ms=5)
        ax.set_xlabel("theta1 [rad]")
        ax.set_ylabel("theta2 [rad]")
    sine = np.sqrt(np.clip(1.0 - cerr**2, 0.0, None)).ravel()
    order = np.argsort(det.ravel())
    ax3.loglog(det.ravel(), np.maximum(sine, 1e-12), ".", ms=2, label="grid points")
    ax3.loglog(det.ravel()[order], bound.ravel()[order], ".", color="black", ms=1, label="Davis-Kahan bound")
    ax3.set_xlabel("|M~_wm| [kg m^2]")
    ax3.set_ylabel("sin angle(v_min, v_rlm) = sqrt(1 - C_err^2)")
    ax3.legend(fontsize=8)
    ax3.set_title(
        f"{m['low_points']} points with C_err < {m['low_cerr']}: all within the lowest "
        f"{100 * m['low_det_quantile']:.2g} % of |M~_wm|",
        fontsize=9,
    )
    fig.suptitle(f"{record['problem']}: large errors only at coupling singularities (paper Fig. 17)")
    paths.append(_save(fig, outdir, f"{record['problem']}_fig17_singular.png"))
    return paths


def plot_variation(record: dict, problem, outdir: Path) -> list[Path]:
    """Fig. 15: mean C_err over the mass scale alpha and length scale beta."""
    m = record["metrics"]
    alpha, beta = np.asarray(m["alpha"]), np.asarray(m["beta"])
    z = np.asarray(m["mean_cerr_map"])
    fig = Figure(layout="constrained", figsize=(6.5, 4.5))
    ax = fig.subplots()
    _map(ax, alpha, beta, z, "mean C_err", "mean C_err", cmap="viridis")
    for i, a in enumerate(alpha):
        for j, b in enumerate(beta):
            ax.text(a, b, f"{z[i, j]:.4f}", ha="center", va="center", fontsize=6, color="white")
    ax.set_xlabel("mass scale alpha (m* = alpha m)")
    ax.set_ylabel("length scale beta (l* = beta l)")
    fig.suptitle(f"{record['problem']}: mean C_err under parameter variation (paper Fig. 15)")
    return [_save(fig, outdir, f"{record['problem']}_fig15_variation.png")]


def plot_spatial(record: dict, problem, outdir: Path) -> list[Path]:
    """Fig. 16 (maps over theta3, theta4 at fixed theta1, theta2) and Fig. 17 (projections)."""
    m = record["metrics"]
    th3, th4 = m["slice_axes"]
    slices = m["slices"]
    fig = Figure(layout="constrained", figsize=(5.2 * len(slices), 4.2))
    axes = np.atleast_1d(fig.subplots(1, len(slices)))
    for ax, sl in zip(axes, slices):
        title = f"(theta1, theta2) = ({sl['theta1']:.3f}, {sl['theta2']:.3f}) rad: mean {sl['mean_cerr']:.4f}"
        _map(ax, th3, th4, sl["cerr_map"], title, "C_err", cmap="viridis")
        ax.set_xlabel("theta3 [rad]")
        ax.set_ylabel("theta4 [rad]")
    fig.suptitle(
        f"{record['problem']}: C_err of the positioning subchain (paper Fig. 16); grid mean "
        f"{m['mean_cerr']:.4f} over {m['points']:.3g} points"
    )
    paths = [_save(fig, outdir, f"{record['problem']}_fig16_slices.png")]

    planes = m["projections"]
    fig = Figure(layout="constrained", figsize=(15, 4.0 * len(planes)))
    grid = fig.subplots(len(planes), 3, squeeze=False)
    for row, (key, proj) in zip(grid, planes.items()):
        i, j = int(key[0]) - 1, int(key[1]) - 1
        xi, yj = m["axes"][i], m["axes"][j]
        _map(
            row[0],
            xi,
            yj,
            _one_minus(proj["cerr_mean"]),
            "1 - mean C_err over the other joints",
            "1 - C_err",
            norm=LogNorm(),
        )
        _map(
            row[1],
            xi,
            yj,
            np.maximum(proj["det_min"], 1e-12),
            "min sqrt(det(M~_wm,P M~_wm,P^T))",
            f"sqrt(det(M M^T)) [{det_unit(len(m['axes']) - 1)}]",
            norm=LogNorm(),
            cmap="magma",
        )
        _map(
            row[2],
            xi,
            yj,
            np.maximum(proj["sv_min"], 1e-12),
            "min sigma_min(M~_wm,P) [kg m^2]",
            "sigma_min [kg m^2]",
            norm=LogNorm(),
            cmap="magma",
        )
        for ax in row:
            ax.set_xlabel(f"theta{i + 1} [rad]")
            ax.set_ylabel(f"theta{j + 1} [rad]")
    fig.suptitle(f"{record['problem']}: C_err projected on planes against the coupling inertia (paper Fig. 17)")
    paths.append(_save(fig, outdir, f"{record['problem']}_fig17_projections.png"))
    return paths


SATURATED_HATCH = "//"  # bars of plans whose wheels saturated (the wheel class cannot hold the base)


def compare_figure(rows: list[dict], title: str) -> Figure:
    """T_max and T_sum bars of one task's conditions, RW-based (red) vs reactionless (green), log scale.

    A bar whose plan saturated the wheels (``*_wheels_hold`` false: the URDF's or the
    problem's wheel class cannot hold the base there) is hatched and labelled with the
    saturated time and the base deviation that followed.
    """
    fig = Figure(layout="constrained", figsize=(10, 4.4))
    axes = fig.subplots(1, 2)
    x = np.arange(len(rows))
    for ax, key, unit in zip(axes, ("T_max", "T_sum"), ("J", "J s")):
        heights = [r[f"{tag}_{key}"] for r in rows for tag in ("rw", "rl")]
        low, high = min(heights) / 3, max(heights) * 30  # log axis; room for the legend above the bars
        ax.set_yscale("log")
        ax.set_ylim(low, high)
        for tag, dx, color in (("rw", -0.2, RW_COLOR), ("rl", 0.2, RL_COLOR)):
            label = rows[0][f"{tag}_planner"] + (" (RW)" if tag == "rw" else "")
            bars = ax.bar(x + dx, [r[f"{tag}_{key}"] for r in rows], 0.4, color=color, label=label)
            for bar, r in zip(bars, rows):
                if r[f"{tag}_wheels_hold"]:
                    continue
                bar.set_hatch(SATURATED_HATCH)
                bar.set_edgecolor("black")
                dev = max(abs(d) for d in r[f"{tag}_max_dev_deg"])
                ax.text(  # inside the bar, at its middle on the log axis
                    bar.get_x() + bar.get_width() / 2,
                    np.sqrt(low * bar.get_height()),
                    f"sat. {r[f'{tag}_rw_saturated_s']:.0f} s, {dev:.2f} deg",
                    ha="center",
                    va="center",
                    rotation=90,
                    fontsize=6,
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0},
                )
        handles, _ = ax.get_legend_handles_labels()
        handles.append(Patch(facecolor="white", edgecolor="black", hatch=SATURATED_HATCH, label="wheels saturate"))
        ax.set_xticks(x, [r["name"] for r in rows], rotation=20, fontsize=8)
        ax.set_ylabel(f"{key} [{unit}] (wheels holding the base)")
        ax.legend(handles=handles, fontsize=7)
    axes[0].set_title("(a) maximum kinetic energy, eq. (25)", fontsize=9)
    axes[1].set_title("(b) integral of kinetic energy, eq. (24)", fontsize=9)
    fig.suptitle(title)
    return fig


def plot_compare(record: dict, problem, outdir: Path) -> list[Path]:
    """Figs. 18-19: T_max and T_sum per condition (see :func:`compare_figure`), one figure per task."""
    paths = []
    for task, fig_no in (("inspection", 18), ("ptp", 19)):
        rows = [r for r in record["metrics"]["conditions"] if r["task"] == task]
        if not rows:
            continue
        title = f"{record['problem']}: energy in the {task} maneuver (paper Fig. {fig_no}); hatched: wheels saturate"
        fig = compare_figure(rows, title)
        paths.append(_save(fig, outdir, f"{record['problem']}_fig{fig_no}_{task}.png"))
    return paths


PLOTTERS = {
    "energy-planar": plot_planar,
    "energy-param-variation": plot_variation,
    "energy-spatial": plot_spatial,
    "energy-compare": plot_compare,
}


def plot_analysis(record: dict, problem, outdir) -> list[Path]:
    """PNG figures of an energy-analysis record; returns the written paths.

    Parameters
    ----------
    record : an analysis record (``metrics`` hold the figure data)
    problem : the :class:`planner.problems.Problem` it was solved for (its ``kind`` picks the figures)
    outdir : directory for the PNG files (created)
    """
    if problem.kind not in PLOTTERS:
        raise PlannerError(f"no energy figures for problem kind '{problem.kind}'; kinds: {', '.join(PLOTTERS)}")
    return PLOTTERS[problem.kind](record, problem, Path(outdir))
