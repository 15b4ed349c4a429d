"""What a run folder records about the code that trained it, and the check that a shipped
policy still matches the code it ships with.

`env_record` describes the training env as the code builds it now: the env's defaults, the
time limit, the spaces, and a probe (rewards and observation means over a seeded, fixed-action
rollout of the training env). `train.py` writes it into `config.yaml`; `stale_reasons` lists
what changed since (tests/test_shipped.py runs it on every shipped policy), so a change of the
physics, the reward, the observation or a default cannot leave a shipped policy silently
trained on something else.
"""

from __future__ import annotations

import inspect
import os
import platform
from importlib import metadata
import subprocess
from pathlib import Path

import numpy as np

PROBE_STEPS = 50
PROBE_SEED = 123
PROBE_RTOL = 1e-6  # the probe's numbers agree to this across machines and compiles


def git_commit(exclude: str | Path | None = None) -> str | None:
    """HEAD, with "-dirty" when tracked code differs from it: the shipped policies (retrained
    in place), the training benchmark's copies of run files (`docs/training_runs`, written
    between the runs of a benchmark) and the run folder `exclude` are data, not code; None
    outside a checkout."""
    here = Path(__file__).resolve().parent
    spec = ["--", ":/", ":(exclude,top)policies", ":(exclude,top)docs/training_runs"] + (
        [f":(exclude){Path(exclude).resolve()}"] if exclude else [])
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=here, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", *spec],
                               capture_output=True, text=True, cwd=here, timeout=10).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def versions() -> dict:
    import gymnasium
    import stable_baselines3
    import torch

    out = {"python": platform.python_version(), "numpy": np.__version__,
           "gymnasium": gymnasium.__version__, "stable_baselines3": stable_baselines3.__version__,
           "torch": torch.__version__}
    for dist in ("sbx-rl", "jax"):  # the sbx backend's, where installed
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return {**out, "machine": f"{platform.machine()} {platform.system()}",
            "cpus": os.cpu_count()}


def env_defaults() -> dict:
    """The env's keyword defaults (`QuadCore`), the thread count aside."""
    from quad_env.envs.core import QuadCore

    sig = inspect.signature(QuadCore.__init__)
    return {k: p.default for k, p in sig.parameters.items()
            if p.kind is p.KEYWORD_ONLY and k != "num_threads"}


def env_record(env_id: str, block: dict) -> dict:
    """Defaults, registered time limit, spaces and probe of the env a config block trains on."""
    import gymnasium as gym

    from quad_env.envs.sb3 import SB3VecEnv

    kwargs = dict(block.get("env_kwargs", {}))
    venv = SB3VecEnv.make(env_id, 4, max_episode_steps=block.get("max_episode_steps"), **kwargs)
    venv.seed(PROBE_SEED)
    obs = venv.reset()
    t = np.arange(PROBE_STEPS)[:, None]
    actions = (0.3 * np.sin(0.2 * t + np.arange(4)[None, :])).astype(np.float32)
    rewards, obs_mean = [], []
    for a in actions:
        obs, reward, _, _ = venv.step(np.repeat(a[None], 4, axis=0))
        rewards.append(float(reward.sum()))
        obs_mean.append(float(obs.mean()))
    venv.close()
    return {"defaults": env_defaults(),
            "max_episode_steps": int(gym.spec(env_id).max_episode_steps),
            "observation_dim": int(obs.shape[1]), "action_dim": 4,
            "probe": {"rewards": rewards, "obs_mean": obs_mean}}


def stale_reasons(saved: dict, env_id: str, block: dict) -> list[str]:
    """What differs between a run's recorded env (`saved`) and the env the code builds now."""
    now = env_record(env_id, block)
    reasons = []
    for key in ("max_episode_steps", "observation_dim", "action_dim"):
        if saved.get(key) != now[key]:
            reasons.append(f"{key}: trained with {saved.get(key)!r}, now {now[key]!r}")
    # a keyword added since is no change of the env trained on (the probe below says whether
    # its default keeps the env as it was); a default changed or removed is
    was = saved.get("defaults") or {}
    changed = {k: (v, now["defaults"].get(k, "(removed)")) for k, v in was.items()
               if now["defaults"].get(k, "(removed)") != v}
    if changed:
        reasons.append(f"defaults changed (trained with, now): {changed}")
    for key in ("rewards", "obs_mean"):
        was = np.asarray(saved.get("probe", {}).get(key, []), dtype=float)
        new = np.asarray(now["probe"][key])
        close = (np.isclose(was, new, rtol=PROBE_RTOL, atol=1e-9) if was.shape == new.shape
                 else np.zeros(1, dtype=bool))
        if not close.all():
            reasons.append(f"probe {key} differ from step {int(np.argmin(close))} (the physics, "
                           f"reward or observation changed)")
    return reasons
