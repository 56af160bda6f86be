"""NLP planners (CasADi + IPOPT) for the 3-phase PTP and the deployment.

Modules, from the bottom up:

- ``settings``: IPOPT options and the full-arm NLP's settings
- ``problem``: the SX NLP builder around compiled point functions, and the IPOPT solve
- ``transcription``: quintic Hermite collocation of joint trajectories
- ``rns_curve``, ``curve``: the registered planners ``nlp-3phase``/``nlp-deploy``, whose
  reactionless phases re-time the RNS planner's fitted 1-D path (to be replaced, issue 11)
- ``reactionless``: the null-space dynamics qdot = P(q) u over the whole arm, in the NLP
  (RK4 multiple shooting) and integrated exactly for the record
- ``conventional``: conventional phases over the driven joints
- ``clearance``: capsule distances and conservative clearance rows
- ``assembly``, ``readback``, ``fullarm``: the full-arm NLP, its read-back and its planner
  function (run by ``benchmarks/nlp_arm.py``; not registered yet)
"""
