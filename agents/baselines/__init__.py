"""The analytic baselines behind SB3's `predict`: the report's open loop, a feedback controller."""

from .feedback import FeedbackAgent
from .feedforward import FeedForwardAgent

AGENTS = {"feedforward": FeedForwardAgent, "feedback": FeedbackAgent}

__all__ = ["AGENTS", "FeedForwardAgent", "FeedbackAgent"]
