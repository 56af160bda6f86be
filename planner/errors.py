"""User-facing errors: one line, naming what is wrong."""


class PlannerError(Exception):
    """An error caused by bad input or a failed solve, shown to the user as one line.

    The CLI prints ``str(err)`` on stderr and exits with status 2, without a traceback.
    """


class SolverError(PlannerError):
    """A numerical solver did not converge; carries the solver's own status.

    record : the record of the solve's best iterate, when the planner could make one
        (``solver.success`` False), else None; result : the solver's own result, or None
    """

    def __init__(self, message: str, status: str):
        super().__init__(f"{message} (solver status: {status})")
        self.status = status
        self.record: dict | None = None
        self.result = None


class JointGroupError(PlannerError):
    """A joint group of the robot (``arm``, ``wheels``, ...) names joints the URDF cannot
    take in that role; ``group`` lets a problem file's ``[joints]`` table claim the error."""

    def __init__(self, message: str, group: str):
        super().__init__(message)
        self.group = group


class FieldError(PlannerError, ValueError):
    """A dataclass's own check (``__post_init__``) refusing one of its fields: the table
    builder (:func:`planner.config.build`) prefixes the file and table, ``where.key: message``."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


class CacheError(PlannerError):
    """The compile cache (``$PLANNER_CACHE``) is unusable: not a directory, or an entry that
    is no loadable library. Its message names the place; no caller prefixes a problem key."""
