"""Gymnasium environments (single and vector) and the Stable-Baselines3 adapter."""

from .core import QuadCore
from .profiles import PROFILES, Profile
from .quad_env import QuadEnv, QuadVectorEnv
from .sb3 import SB3VecEnv

__all__ = ["PROFILES", "Profile", "QuadCore", "QuadEnv", "QuadVectorEnv", "SB3VecEnv"]
