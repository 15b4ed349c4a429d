"""Gymnasium environments (single and vector) and the Stable-Baselines3 adapter."""

from .core import QuadCore
from .profiles import PROFILES, Profile
from .quad_env import QuadEnv, QuadVectorEnv

__all__ = ["PROFILES", "Profile", "QuadCore", "QuadEnv", "QuadVectorEnv", "SB3VecEnv"]


def __getattr__(name: str):
    # The SB3 adapter imports stable-baselines3 and with it torch: 2 s here, and 240,000 more
    # objects for Python's garbage collector to walk (113 ms per full collection). An env
    # needs neither, so the adapter is imported when first asked for.
    if name == "SB3VecEnv":
        from .sb3 import SB3VecEnv

        return SB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
