"""Planners: joint-rate laws, the paper's maneuvers and the NLP planners.

- ``controllers``: velocity laws (eq. 7, inverse/transpose Jacobian), DLS, quintic profiles, joint-space lines
- ``rns_path``: the reactionless fold path of the positioning subchain (eqs. 10-11)
- ``fold_scan``: the fold angle and phase durations a problem leaves out, picked by a scan
- ``frames``: frame poses, the arm polyline and the base box of configurations (numeric)
- ``kinds``: the ``[params]`` schemas of the maneuvers' problem kinds and their record metrics
- ``maneuvers``: the paper's maneuvers (inspection, 3-phase PTP, deployment) as planner functions
- ``running``: a planner function run, its record refused when the motion diverged
- ``nlp/``: CasADi + IPOPT planners (``nlp-3phase``, ``nlp-deploy``, ``nlp-reactionless``)

A planner is ``fn(problem, robot, options) -> record``; :mod:`planner.registry` names them.
Planners import the model layer and never an analysis or the report.
"""
