"""(being written) NLP planners register here."""

from dataclasses import dataclass

PLANNERS = {}
KINDS = {}


@dataclass(frozen=True)
class NLPSettings:
    """Transcription settings of a problem's [nlp] table (being written)."""
