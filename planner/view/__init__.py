"""The interactive 3D view of a plan (three.js, vendored under ``assets/``).

- ``geometry``: the robot's visual and collision shapes from the URDF
- ``scene``: a record's frames and the view's data
- ``page``: the self-contained HTML page around ``assets/viewer.js``
"""
