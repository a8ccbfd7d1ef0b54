"""enclose-kit: write an enclose agent in Python (docs/wire.md is the wire it speaks)."""

from .agent import Agent, main
from .run import Run, fit, join, session
from .wire import Limits, Observation, WireError

__all__ = ["Agent", "main", "Run", "fit", "join", "session", "Limits", "Observation", "WireError"]
