"""Moved to :mod:`crane_core.vector_eval` (both packages use it); kept as an alias."""

from crane_core.vector_eval import Unsupported, VectorisedFunction

__all__ = ["VectorisedFunction", "Unsupported"]
