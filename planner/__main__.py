import sys

from .cli import main

if __name__ == "__main__":  # a spawned worker (planner.report_pool) imports this module too
    sys.exit(main())
