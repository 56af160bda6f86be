"""``planner info``: the rank of M~_wm that is generic for a robot, and where it is not;
the limits and collision geometry a robot's URDF does not give.

"Singular" means a rank below the robot's generic rank, not below 3: a planar arm's
M~_wm couples one axis only and has rank 1 at every configuration.
"""

from __future__ import annotations

import numpy as np

from planner.errors import PlannerError
from planner.limits import limit_keys, not_given, not_given_text, resolve
from planner.model.collision import CollisionModel

SINGULAR_RTOL = 1e-6  # a singular value below this x sigma_max counts as zero
INFO_SEED = 0  # the seeded configurations tried for the default q
INFO_TRIES = 100
# the generic rank is the largest over q = 0 and GENERIC_SAMPLES seeded configurations: a
# singular configuration is of measure zero, so a few draws reach the generic rank
GENERIC_SEED = 1
GENERIC_SAMPLES = 8


def mwm_rank(sv: np.ndarray) -> int:
    """The rank of M~_wm from its singular values ``sv`` (descending), relative to the largest."""
    return int(np.sum(sv > SINGULAR_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0


def _mwm_rank(robot, q) -> int:
    return mwm_rank(np.linalg.svd(robot.momentum_matrices(q)[1], compute_uv=False))


def _draws(robot, seed: int):
    """Seeded configurations within the joint limits (continuous joints within +-pi)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    while True:
        yield rng.uniform(lo, hi)


def generic_rank(robot) -> int:
    """The rank of M~_wm almost everywhere: its largest over q = 0 and seeded configurations.

    Parameters
    ----------
    robot : planner.model.robot.Robot

    Returns
    -------
    int
        At most 3; M~_wm is singular where its rank is below this.
    """
    draws = _draws(robot, GENERIC_SEED)
    return max(_mwm_rank(robot, q) for q in [np.zeros(robot.n), *(next(draws) for _ in range(GENERIC_SAMPLES))])


def regular_configuration(robot, generic: int) -> np.ndarray:
    """The configuration ``planner info`` shows by default.

    Parameters
    ----------
    robot : planner.model.robot.Robot
    generic : int
        The generic rank of M~_wm (:func:`generic_rank`).

    Returns
    -------
    numpy.ndarray
        q = 0 when M~_wm has the generic rank there, else the first seeded configuration
        within the limits that has it (q = 0 when none of ``INFO_TRIES`` has).
    """
    draws = _draws(robot, INFO_SEED)
    q = np.zeros(robot.n)
    for _ in range(INFO_TRIES):
        if _mwm_rank(robot, q) >= generic:
            return q
        q = next(draws)
    return np.zeros(robot.n)


def limit_lines(robot) -> list[str]:
    """``planner info``'s lines on what the URDF does not give.

    Parameters
    ----------
    robot : planner.model.robot.Robot

    Returns
    -------
    list of str
        A ``not given`` line naming the limits it gives none of (or a placeholder for,
        :data:`planner.model.robot.PLACEHOLDER_LIMIT`), which the validity check then
        cannot check (a ``limits`` line when it gives all); a ``no geometry`` line for the
        bodies without a ``<collision>`` element, or a ``collision`` line when the geometry
        cannot be read.
    """
    missing = not_given(resolve(robot, None), robot)
    given = "rate, acceleration and torque of every arm joint" + (
        "; torque and speed of every wheel" if robot.nr else ""
    )
    lines = [
        f"not given    {not_given_text(missing, robot)}: not checked unless a problem's [limits] sets them"
        if missing
        else f"limits       {given}"
    ]
    try:
        bare = CollisionModel(robot).bare
    except PlannerError as exc:
        return [*lines, f"collision    {exc}"]
    if bare:
        lines.append(f"no geometry  {', '.join(bare)}: no <collision> element, not checked for collision")
    return lines


def missing_limits_warning(where: str, missing: dict, robot) -> str | None:
    """One warning line for a solve whose validity check cannot make every check.

    Parameters
    ----------
    where : str
        The problem file, as the line names it.
    missing : dict
        {check: joints or bodies} (:func:`planner.model.validity.not_checked`).
    robot : planner.model.robot.Robot

    Returns
    -------
    str or None
        e.g. ``planner: warning: my-ptp.toml: not checked: acceleration (every arm joint)
        ...; set [limits] acceleration``; None when ``missing`` is empty.
    """
    if not missing:
        return None
    keys = limit_keys(missing)
    fixes = [f"set [limits] {', '.join(keys)}"] if keys else []
    fixes += ["add <collision> elements to the bodies named"] if "clearance" in missing else []
    return (
        f"planner: warning: {where}: not checked: {not_given_text(missing, robot)} "
        f"({robot.urdf.name} gives no limit or a placeholder, and no [limits] entry sets one); {'; '.join(fixes)}"
    )
