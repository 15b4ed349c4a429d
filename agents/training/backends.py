"""The learner libraries a config trains with: SB3 on torch (the default) or sbx, the SB3 team's
JAX port with the same API (the `sbx` extra). One place names each class and activation."""

from __future__ import annotations

import os
from pathlib import Path

from quad_env.extras import require
from quad_env.files import writable_folder

from agents.learned.activations import ACTIVATIONS

BACKENDS = ("sb3", "sbx")
ALGOS = {"sb3": ("ppo", "sac", "td3"), "sbx": ("sac", "td3")}
# XLA on one CPU thread, as torch.set_num_threads(1): small MLPs gain nothing from more
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
JAX_CACHE_MAX_BYTES = 1 << 30  # a limit turns on JAX's file lock: processes share the cache


def jax_cache_dir() -> Path:
    """Where sbx's compiled steps are kept between processes (`jax_compile_cache`)."""
    home = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(home) / "quad_env" / "jax"


def jax_compile_cache() -> None:
    """JAX's persistent compilation cache, before jax loads: every jitted function (JAX keeps
    only those over 1 s by default) in `jax_cache_dir()`, so that a process loads what an
    earlier one compiled instead of compiling it again. A cache the user named
    (`JAX_COMPILATION_CACHE_DIR`) is kept; none where the folder cannot be written."""
    if "JAX_COMPILATION_CACHE_DIR" in os.environ:
        return
    folder = jax_cache_dir()
    if not writable_folder(folder):
        return
    os.environ["JAX_COMPILATION_CACHE_DIR"] = str(folder)
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(JAX_CACHE_MAX_BYTES))


def check(algo: str, backend: str) -> None:
    """ValueError for a backend not offered, or one that does not train `algo`."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if algo not in ALGOS[backend]:
        raise ValueError(f"backend {backend!r} trains {list(ALGOS[backend])}, not {algo!r}")


def algo_class(algo: str, backend: str = "sb3", smoothness: dict | None = None):
    """The class that trains `algo` with `backend` (ValueError for a pair not offered); with
    `smoothness` ({weight, sigma}; sbx's SAC and TD3, SB3's PPO) the one with CAPS's term in
    its actor loss (`agents.training.smooth`)."""
    check(algo, backend)
    if backend == "sbx":
        require("sbx", "backend sbx")
        os.environ.setdefault("XLA_FLAGS", XLA_ONE_THREAD)  # read when jax first loads
        jax_compile_cache()
        if smoothness:
            from .smooth import smooth_class

            return smooth_class(algo, **smoothness)
        import sbx

        return {"sac": sbx.SAC, "td3": sbx.TD3}[algo]
    if smoothness:
        if algo != "ppo":
            raise ValueError(f"smoothness for {algo!r} needs backend 'sbx', got {backend!r}")
        from .smooth import smooth_ppo_class

        return smooth_ppo_class(**smoothness)
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def activation(name: str, backend: str = "sb3"):
    """A config's activation name as the backend takes it: a torch.nn class or a flax function."""
    if backend == "sbx":
        import flax.linen as nn

        return getattr(nn, name)  # (flax names them as the configs do)
    import torch

    return getattr(torch.nn, ACTIVATIONS[name][0])
