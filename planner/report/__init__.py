"""The report and the regression reference: running named problems, caching, rendering.

- ``build``: ``planner report``: the run plan, the code-hash cache, index.html and summary.md
- ``grid``: the reduced sweep grid of a default run (shared with the reference)
- ``pool``: the process pool the report's solves run in
- ``files``: the report's output files (atomic, stale temporaries)
- ``tables``, ``motion``: the metric tables and the same-motion table
- ``plots``, ``energy_plots``, ``paper``: figures, and the paper's published numbers beside ours
- ``views``: the 3D view of each section (:mod:`planner.view`)
- ``reference``: ``results/reference/`` entries, their tolerances and ``planner reference``
"""
