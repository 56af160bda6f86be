"""Joint angle limits between the NLP's evaluation points.

Between two points delta [s] apart, a joint whose acceleration stays within a_max passes
beyond the nearer of its two angles by at most a_max delta^2 / 8; so angles kept that far
inside their limits at the points keep the limits between them too. Where the plan's start
or end lies on a limit (deploy-partial starts with joint 2 on its lower one) the variable
bounds cannot be tightened, and rows on the points do it instead.

The planners pass a finite a_max for every joint: where the robot gives none, the NLP's
fallback bound (:mod:`planner.planners.nlp.fallbacks`). An a_max of inf gives a margin of 0
(the angles kept at the points only), never an infinite or NaN one.
"""

from __future__ import annotations

import numpy as np

from planner.planners.nlp.problem import NLPProblem

ROW_LABEL = "angle limit between points"


def between_points_margin(alim: np.ndarray, spacing) -> np.ndarray:
    """a_max delta^2 / 8 [rad], 0 where a joint has no acceleration limit (a_max = inf, see
    the module docstring)."""
    return np.where(np.isfinite(alim), alim, 0.0) * spacing**2 / 8.0


def tightened(limits: dict, alim: np.ndarray, ends: np.ndarray, spacing: float) -> dict:
    """``limits`` with the angles a_max delta^2 / 8 inside, delta = ``spacing`` [s], but never
    excluding the plan's start and end angles ``ends`` (m, 2).

    limits : 'lower', 'upper' (m, 1) columns (and the rate and acceleration limits, kept);
    alim : (m, 1) acceleration limits [rad/s^2], inf where a joint has none
    """
    margin = between_points_margin(alim, spacing)
    lower = np.minimum(limits["lower"] + margin, ends.min(axis=1, keepdims=True))
    upper = np.maximum(limits["upper"] - margin, ends.max(axis=1, keepdims=True))
    return {**limits, "lower": lower, "upper": upper}


def add_rows(nlp: NLPProblem, Q, H, limits: dict, alim: np.ndarray, ends: np.ndarray, spacing: float) -> None:
    """Rows for the joints whose bounds :func:`tightened` left at an end's angle.

    On every interval but the plan's first and last both points keep a_max delta^2 / 8
    inside the limit, delta the interval's own length (an expression of the durations).
    Q (m, N) the angles at every point of the plan in time order, H (1, N) the time to the
    next point (0 where the next is the same configuration); ``spacing`` the largest
    spacing :func:`tightened` was given.
    """
    lower, upper = limits["lower"][:, 0], limits["upper"][:, 0]
    margin = between_points_margin(alim[:, 0], spacing)
    finite = np.isfinite(alim[:, 0])
    low = np.flatnonzero(finite & (ends.min(axis=1) < lower + margin))
    high = np.flatnonzero(finite & (ends.max(axis=1) > upper - margin))
    n = Q.shape[1]
    h2 = H[:, 1 : n - 2] ** 2 / 8.0  # intervals 1 .. N - 3
    for joints, sign, bound in ((low, 1.0, lower), (high, -1.0, upper)):
        for j in joints:
            room = alim[j, 0] * h2
            for pts in (Q[j, 1 : n - 2], Q[j, 2 : n - 1]):  # each interval's two points
                nlp.con(sign * (pts - bound[j]) - room, 0.0, np.inf, label=ROW_LABEL)
