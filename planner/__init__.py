"""Reactionless motion planning for free-floating space robots.

Robot models from URDF (Pinocchio), momentum equations in CasADi, reaction-null-space
planners, conventional baselines, reaction-wheel energy analysis and NLP planners.

Importing the package keeps numpy to the kernels an AVX2 machine runs
(:mod:`planner.numerics`), before anything here imports numpy: the same solve gives the same
optimum on machines with and without AVX-512.
"""

from planner.numerics import pin_numpy_kernels

pin_numpy_kernels()

from planner.errors import PlannerError, SolverError  # noqa: E402 (after the pin)
from planner.model.robot import Robot, load_robot  # noqa: E402

__all__ = ["PlannerError", "SolverError", "Robot", "load_robot"]
__version__ = "0.1.0"
