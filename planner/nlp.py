"""(being written) planners of this module register here."""

PLANNERS = {}
KINDS = {}
