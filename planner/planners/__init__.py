"""Planners: joint-rate laws, the paper's maneuvers and the NLP planners.

- ``controllers``: velocity laws (RNS, inverse/transpose Jacobian, joint interpolation) and
  the path geometry they share
- ``maneuvers``: the paper's maneuvers (inspection, 3-phase PTP, deployment) as planner
  functions over the laws
- ``running``: a planner function run, its record refused when the motion diverged
- ``nlp/``: CasADi + IPOPT planners (``nlp-3phase``, ``nlp-deploy``, ``nlp-reactionless``)

A planner is ``fn(problem, robot, options) -> record``; :mod:`planner.registry` names them.
Planners import the model layer and never an analysis or the report.
"""
