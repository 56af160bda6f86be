"""User-facing errors: one line, naming what is wrong."""


class PlannerError(Exception):
    """An error caused by bad input or a failed solve, shown to the user as one line.

    The CLI prints ``str(err)`` on stderr and exits with status 2, without a traceback.
    """


class SolverError(PlannerError):
    """A numerical solver did not converge; carries the solver's own status."""

    def __init__(self, message: str, status: str):
        super().__init__(f"{message} (solver status: {status})")
        self.status = status
