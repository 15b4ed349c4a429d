"""Gymnasium environments (single and vector) and the Stable-Baselines3 adapter."""

from .core import QuadCore
from .profiles import PROFILES, Profile
from .quad_env import QuadEnv, QuadVectorEnv

__all__ = ["PROFILES", "Profile", "QuadCore", "QuadEnv", "QuadVectorEnv", "SB3VecEnv"]


def __getattr__(name: str):
    # The SB3 adapter imports stable-baselines3 and with it torch (seconds, and every later
    # garbage collection walks their objects); an env needs neither: imported when asked for.
    if name == "SB3VecEnv":
        from ..extras import require

        require("train", "quad_env.envs.SB3VecEnv", ("stable_baselines3",))
        from .sb3 import SB3VecEnv

        return SB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
