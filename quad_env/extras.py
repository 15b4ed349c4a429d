"""The optional parts of the install, and the error that names the one missing.

`pip install quad_env` is the core (the envs, their `rgb_array` frames): gymnasium, numpy,
numba, Pillow. Features that need more name their extra (pyproject.toml) when it is missing.
"""

from __future__ import annotations

import importlib.util

EXTRAS = {  # extra: the modules it provides that the code imports
    "train": ("stable_baselines3", "torch", "yaml", "tqdm", "rich", "tensorboard"),
    "rerun": ("rerun",),
    "video": ("moviepy",),
    "sweep": ("ray", "matplotlib"),  # (with [train], which sweep.py checks too)
    "plots": ("matplotlib",),
    "sbx": ("sbx", "jax", "flax"),  # the JAX learner backend (agents.training.backends)
}


def installed(module: str) -> bool:
    """Whether `module` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(extra: str, what: str, modules: tuple[str, ...] | None = None) -> None:
    """Raise ImportError naming `extra` if any module of it (or of `modules`) is missing;
    `what` says which feature needs it."""
    missing = [m for m in (modules or EXTRAS[extra]) if not installed(m)]
    if missing:
        raise ImportError(f"{what} needs {', '.join(missing)}, which the core install leaves "
                          f"out: pip install \"quad_env[{extra}]\"", name=missing[0])
