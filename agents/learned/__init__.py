"""Trained policies as agents: `LearnedAgent` (SB3's `predict`), its numpy fast path, memory."""

from .agent import AgentLoadError, LearnedAgent
from .numpy_actor import numpy_actor

__all__ = ["AgentLoadError", "LearnedAgent", "numpy_actor"]
