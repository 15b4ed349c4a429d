"""Environment ids, registered on `import quad_env` (idempotent)."""

from __future__ import annotations

import gymnasium as gym

CONTROL_HZ = 50  # the default control rate the registered time limits assume

VERSION = 1  # the ids' version: what `ENVS` names
ENVS = {  # id -> (task, evaluation episode length [s])
    f"quad_env/Hover-v{VERSION}": ("hover", 120.0),
    f"quad_env/Circle-v{VERSION}": ("circle", 65.0),
    f"quad_env/Maneuver-v{VERSION}": ("maneuver", 60.0),
}
# earlier versions, still registered with their behaviour: id -> the keyword arguments that
# restore it (the env docstring's Version History)
FORMER = {f"quad_env/{name}-v0": {"heading_reward": "cosine"}
          for name in ("Hover", "Circle", "Maneuver")}


def current(env_id: str) -> str:
    """The current id of an id of any version (quad_env/Hover-v0 -> quad_env/Hover-v1)."""
    return env_id.rsplit("-v", 1)[0] + f"-v{VERSION}"


def unknown_id(env_id) -> str | None:
    """Why `env_id` is not a current id (None where it is): a former version names its
    successor."""
    if env_id in ENVS:
        return None
    if env_id in FORMER:
        return (f"{env_id!r} is a former version (gymnasium.make still makes it, with its old "
                f"reward); this needs the current id {current(env_id)!r}")
    return f"unknown env id {env_id!r}; expected one of {sorted(ENVS)}"


def register_all() -> None:
    specs = {k: (task, seconds, {}) for k, (task, seconds) in ENVS.items()}
    specs |= {k: (*ENVS[current(k)], kwargs) for k, kwargs in FORMER.items()}
    for env_id, (task, seconds, kwargs) in specs.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="quad_env.envs.quad_env:QuadEnv",
            vector_entry_point="quad_env.envs.quad_env:QuadVectorEnv",
            max_episode_steps=int(round(seconds * CONTROL_HZ)),
            kwargs={"task": task, **kwargs},
        )
