"""Bounds the NLP builds where neither the URDF nor the problem's ``[limits]`` gives a limit.

Joint rates and accelerations. The NLP's joint rates are decision variables (the quintic's node rates) or
functions of them (the reactionless phases' rates). With no bound on them the Newton
system is near singular along directions the cost and the rows barely curve, and IPOPT's
steps and barrier grow without limit from the first iteration. A joint without a rate
limit is therefore bounded, in the NLP only, by :func:`fallback_bounds`: the fastest rate
of the warm start's path flown in the shortest time the duration range allows, times
:data:`FALLBACK_FACTOR` for a path of the optimum's own. Joint accelerations alike (the
quintic's node accelerations are decision variables, and unbounded they leave the
same singular directions); the between-point angle margins then use that bound. Neither
is a limit of the robot: the validity check still lists them as not checked, and the
record names the bounds used (``metrics.nlp_limit_fallbacks``). Torques: without an
effort limit the NLP has no torque rows.
"""

from __future__ import annotations

import numpy as np

FALLBACK_FACTOR = 2.0  # beyond the warm start's path at its fastest: room for the optimum's own path
MIN_RATE_FALLBACK = 0.1  # [rad/s] a warm start that barely moves still gets this much
MIN_ACCEL_FALLBACK = 0.1  # [rad/s^2]
WARM_SAMPLES = 2001  # samples of the warm start's rates


def warm_peaks(ws) -> tuple[float, float]:
    """The warm start's largest |qdot| [rad/s] and |qddot| [rad/s^2] over its joints, on
    :data:`WARM_SAMPLES` samples (accelerations by differences of the rates)."""
    t = np.linspace(ws.traj.t0, ws.traj.t1, WARM_SAMPLES)
    v = np.asarray(ws.traj.sample(t)[1], dtype=float)
    return float(np.abs(v).max()), float(np.abs(np.gradient(v, t, axis=0)).max())


def fallback_bounds(ws, duration_range: tuple[float, float], free_durations: bool) -> dict[str, float]:
    """The NLP's rate and acceleration bounds of a joint without those limits.

    Parameters
    ----------
    ws : planner.planners.nlp.warm_start.WarmStart
        Its ``traj`` (a Trajectory: ``t0``, ``t1``, ``sample``).
    duration_range : (float, float)
        The free durations' bounds as fractions of the nominal ones (``[nlp] duration_range``).
    free_durations : bool
        Whether the durations are free (else the range does not apply).

    Returns
    -------
    dict
        ``rate_rad_s``: the warm start's peak rate divided by the range's lower fraction s,
        ``acceleration_rad_s2``: its peak acceleration divided by s^2 (the path flown in
        the shortest time the range allows), each times :data:`FALLBACK_FACTOR` and at
        least :data:`MIN_RATE_FALLBACK` / :data:`MIN_ACCEL_FALLBACK`.
    """
    rate, accel = warm_peaks(ws)
    shortest = duration_range[0] if free_durations else 1.0
    return {
        "rate_rad_s": max(FALLBACK_FACTOR * rate / shortest, MIN_RATE_FALLBACK),
        "acceleration_rad_s2": max(FALLBACK_FACTOR * accel / shortest**2, MIN_ACCEL_FALLBACK),
    }


def nlp_limits(limits, ws, settings) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """The rate and acceleration limits (n,) the NLP bounds its joints by.

    Parameters
    ----------
    limits : planner.limits.Limits
    ws : planner.planners.nlp.warm_start.WarmStart
    settings : the ``[nlp]`` table (``duration_range``, ``free_durations``)

    Returns
    -------
    (velocity, acceleration, used)
        ``limits.velocity`` and ``limits.acceleration`` with :func:`fallback_bounds` where
        they are inf, and the fallbacks that were used ({} when every joint has its limits).
    """
    velocity, acceleration = (np.array(x, dtype=float) for x in (limits.velocity, limits.acceleration))  # copies
    if np.all(np.isfinite(velocity)) and np.all(np.isfinite(acceleration)):
        return velocity, acceleration, {}
    bounds = fallback_bounds(ws, settings.duration_range, settings.free_durations)
    used = {}
    for key, arr in (("rate_rad_s", velocity), ("acceleration_rad_s2", acceleration)):
        if not np.all(np.isfinite(arr)):
            arr[~np.isfinite(arr)] = used[key] = bounds[key]
    return velocity, acceleration, used
