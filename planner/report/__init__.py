"""The report and the regression reference: running named problems, caching, rendering.

- ``build``: ``planner report``: runs the plan, draws, renders and prunes, in order
- ``sections``: the run plan (a section per problem, a run per planner) and its solves
- ``cache``: the code-hash cache: source and input-file hashes, cache keys, cached records
- ``figures``: a section's figures, redrawn only when one of its records changed
- ``rows``: the text of a section's tables (comparison, paper's numbers, captions, motions)
- ``render``: the pages: index.html and summary.md
- ``grid``: the reduced sweep grid of a default run (shared with the reference)
- ``pool``: the process pool the report's solves run in
- ``files``: the report's output files (atomic, stale temporaries)
- ``tables``, ``motion``: the terminal metric tables and the same-motion table
- ``plots``, ``energy_plots``, ``paper``: figures, and the paper's published numbers beside ours
- ``views``: the 3D view of each section (:mod:`planner.view`)
- ``reference``: ``results/reference/`` entries: their files, digests and comparison
- ``reference_values``: the values an entry regresses and their tolerances
- ``reference_update``: the runs the reference holds, their solves and ``planner reference``
"""
