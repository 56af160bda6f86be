import sys

from planner.cli import main

if __name__ == "__main__":  # a spawned worker (planner.report.pool) imports this module too
    sys.exit(main())
