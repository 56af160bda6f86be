"""Reactionless motion planning for free-floating space robots.

Robot models from URDF (Pinocchio), momentum equations in CasADi, reaction-null-space
planners, conventional baselines, reaction-wheel energy analysis and NLP planners.
"""

import os

# IPOPT's linear solver (MUMPS) calls BLAS: with its threads an NLP's iterates, and
# sometimes the local optimum it ends in, depend on the machine's core count; one
# thread gives the same plan everywhere, at the same speed on the 2-core box (53 s
# against 52 s of IPOPT on ptp-3phase). Set before NumPy and CasADi load BLAS.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
del _var

from planner.errors import PlannerError, SolverError  # noqa: E402
from planner.model.robot import Robot, load_robot  # noqa: E402

__all__ = ["PlannerError", "SolverError", "Robot", "load_robot"]
__version__ = "0.1.0"
