"""The robot and its physics: what every planner and analysis builds on.

- ``robot``, ``urdf_check``, ``urdf_parse``, ``codegen``: the URDF model (Pinocchio), its
  checks, its parse (urdfdom's reasons as one error line), and the compiled CasADi
  functions
- ``compiler``: C sources compiled into the compile cache, several libraries at once
- ``paths``: where the named problems and robots live (the checkout's ``problems/``, or
  the copy a wheel installs) and how a robot name resolves
- ``cache``: the compile cache and its trust rule (a private directory; a library is
  loaded only if it matches the digest recorded when this package compiled it)
- ``momentum``: the momentum equations in CasADi (eq. 1-7), symbolic and numeric
- ``attitude``: quaternions and the roll/pitch/yaw deviation
- ``rns``: the reaction null space (the projector of eq. 4) and its residual
- ``simulate``: RKMK4 on SO(3) of the free-floating base under a joint-rate law
- ``trajectory``: a joint trajectory (a C1 interpolant of samples) and a joint-velocity
  law's RK4 integration (compiled for long ones)
- ``stepper``: fixed-step RK4 of qdot = f(q, p, u) in one compiled call (the record's
  reactionless phases at its 1 ms step)
- ``zero_momentum``: base and wheel rates at zero angular momentum, the wheel momenta that
  hold the base (eq. 26) and their tracking within the wheels' torque and speed limits
- ``drift``: the base attitude of a system that carries angular momentum (the rate fed
  back from the attitude) and its drift, the reference of the deviation then
- ``guards``: numerical guards (the smallest denominator of a guarded division)
- ``collision``, ``validity``: link capsules and the base box; the physical validity of a
  record's samples (clearance, joint position/rate/acceleration/torque, wheel limits)

Nothing here imports a planner, an analysis or the report.
"""
