"""NLP planners (CasADi + IPOPT) for the 3-phase PTP, the deployment and the fully reactionless PTP.

Modules, from the bottom up:

- ``settings``: the ``[nlp]`` table (ArmSettings) and its IPOPT options
- ``pointmaps``: how the NLP evaluates its point functions (once per iterate)
- ``monitor``: what a running IPOPT solve shows (progress line, IPOPT's log on stderr) and
  keeps (its best iterate)
- ``problem``: the SX NLP builder around compiled point functions
- ``solver``: IPOPT on the assembled NLP, optionally after a continuation in one parameter
- ``stages``: an optimal control problem in stage order (per stage its states, controls,
  dynamics and path rows, as FATROP's structure detection reads them), solved by IPOPT or
  FATROP on the same NLP with CasADi's own exact derivatives
- ``failure``: a failed solve in one line (IPOPT's status, the most violated rows, what to change)
- ``transcription``: quintic Hermite collocation of joint trajectories
- ``reactionless``: the null-space dynamics qdot = P(q) u over the driven joints, in the NLP
  (RK4 multiple shooting) and integrated exactly for the record
- ``conventional``: conventional phases over the driven joints
- ``capsules``: capsules around the collision elements, the base shape, conservative smooth distances
- ``clearance``: the conservative clearance rows over the capsule distances (points and intervals)
- ``angle_limits``: joint angle limits between the evaluation points
- ``fallbacks``: the bounds the NLP builds where the robot gives no limit (joint rates, accelerations)
- ``torque``: joint torque limits (free-floating inverse dynamics at the evaluation points)
- ``wheels``: reaction wheels (``--wheels``): wheel momenta and torques as decision variables
- ``warm_start``: the RNS plan where it is collision-free, else projected joint interpolation
- ``assembly``, ``readback``: the multi-phase NLP and its read-back
- ``repair``: limit repairs, a plan re-solved with the margins of the limits its samples exceed
- ``elastic``: an elastic phase, the rows a start violates relaxed under an l1 penalty driven
  to zero, after IPOPT's restoration ends a solve infeasible
- ``plan_record``: the record of a solved NLP plan (and of a failed solve's best iterate)
- ``fullarm``: the planner functions ``nlp-3phase`` and ``nlp-deploy``
- ``endpoint``: Newton steps that land an exactly integrated reactionless phase on its end
- ``retime``: a solved plan re-timed, the warm start of another duration (``--warm-start``)
- ``pointtopoint``: the fully reactionless planner ``nlp-reactionless`` (kind ``ptp-reactionless``)
"""
