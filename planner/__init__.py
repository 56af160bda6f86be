"""Reactionless motion planning for free-floating space robots.

Robot models from URDF (Pinocchio), momentum equations in CasADi, reaction-null-space
planners, conventional baselines, reaction-wheel energy analysis and NLP planners.
"""

from planner.errors import PlannerError, SolverError
from planner.model.robot import Robot, load_robot

__all__ = ["PlannerError", "SolverError", "Robot", "load_robot"]
__version__ = "0.1.0"
