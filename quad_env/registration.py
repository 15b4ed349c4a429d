"""Environment ids, registered on `import quad_env` (idempotent)."""

from __future__ import annotations

import gymnasium as gym

CONTROL_HZ = 50  # the default control rate the registered time limits assume

ENVS = {  # id -> (task, evaluation episode length [s])
    "quad_env/Hover-v0": ("hover", 120.0),
    "quad_env/Circle-v0": ("circle", 65.0),
    "quad_env/Maneuver-v0": ("maneuver", 60.0),
}


def register_all() -> None:
    for env_id, (task, seconds) in ENVS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="quad_env.envs.quad_env:QuadEnv",
            vector_entry_point="quad_env.envs.quad_env:QuadVectorEnv",
            max_episode_steps=int(round(seconds * CONTROL_HZ)),
            kwargs={"task": task},
        )
