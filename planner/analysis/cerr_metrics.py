"""The numbers of a C_err map: mean and minimum, where its low points lie against the
coupling singularity measures, and its projections on coordinate planes (paper Fig. 17).

Each works on the arrays of :func:`planner.analysis.sweep.sweep_cerr` (``cerr``, ``det``,
``sv_min``, ``bound``, one entry per grid point) or on their gridded reshapes.
"""

from __future__ import annotations

import numpy as np

from planner.analysis.sweep import Grid


def singular_summary(res: dict, low: float) -> dict:
    """Where the low C_err points lie against the coupling singularity measures.

    ``low_sv_quantile`` (``low_det_quantile``): fraction of all grid points whose
    smallest coupling singular value (determinant) is at most the largest one among
    the points with C_err < ``low``; small means the low points are among the most
    singular configurations. ``bound_violations``: points where the Davis-Kahan bound
    fails (0 unless the numerics are wrong); ``max_sine_over_bound`` over the points
    where the bound is below 1.
    """
    c, det, sv = res["cerr"], res["det"], res["sv_min"]
    low_mask = c < low
    sine = np.sqrt(np.clip(1.0 - c**2, 0.0, None))
    tight = res["bound"] < 1.0
    out = {
        "low_cerr": low,
        "low_points": int(low_mask.sum()),
        "sv_min": float(sv.min()),
        "sv_median": float(np.median(sv)),
        "det_min": float(det.min()),
        "det_median": float(np.median(det)),
        "bound_violations": int(np.sum(sine > res["bound"] * (1 + 1e-6) + 1e-12)),
        "max_sine_over_bound": float(np.max(sine[tight] / res["bound"][tight])) if tight.any() else None,
        "low_sv_max": None,
        "low_sv_quantile": 0.0,
        "low_det_max": None,
        "low_det_quantile": 0.0,
    }
    if low_mask.any():
        for key, val in (("sv", sv), ("det", det)):
            worst = float(val[low_mask].max())
            out[f"low_{key}_max"] = worst
            out[f"low_{key}_quantile"] = float(np.mean(val <= worst))
    return out


def cerr_metrics(res: dict, grid: Grid, low: float) -> dict:
    """Mean and minimum C_err, its argmin on ``grid``, and :func:`singular_summary` below ``low``."""
    c = res["cerr"]
    i = int(np.argmin(c))
    return {
        "mean_cerr": float(c.mean()),
        "min_cerr": float(c[i]),
        "points": int(c.size),
        "argmin_q": grid.points(i, i + 1)[0].tolist(),
        **singular_summary(res, low),
    }


def min_projection(values: np.ndarray, keep: tuple[int, int]) -> np.ndarray:
    """Minimum of a gridded array over every axis but ``keep`` (a plane projection, Fig. 17 a)."""
    drop = tuple(i for i in range(values.ndim) if i not in keep)
    return values.min(axis=drop)


def mean_projection(values: np.ndarray, keep: tuple[int, int]) -> np.ndarray:
    """Mean of a gridded array over every axis but ``keep``."""
    return values.mean(axis=tuple(i for i in range(values.ndim) if i not in keep))
