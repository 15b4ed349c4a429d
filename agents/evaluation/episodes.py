"""One evaluation loop for every agent: seeded episodes side by side on the native vector env.

Any object with SB3's `predict(observation, state, episode_start, deterministic)` is an agent
(trained policies, the analytic baselines). Episode i of a call with `seed` s is sub-env i of a
`QuadVectorEnv` seeded s + i, so it equals a single env reset with seed s + i. Metrics come from
the envs' own episode summary (`info["is_success"]` and friends), never recomputed here.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

import quad_env  # noqa: F401  (registers the ids)

from quad_env.envs.layout import REWARD_KEYS, SUMMARY_KEYS
from quad_env.envs.profiles import PROFILES
from quad_env.envs.recording import EpisodeLog


@dataclass
class EvalResult:
    """Episode summaries (one dict per episode, in seed order) and the logs asked for."""

    episodes: list[dict]
    logs: dict[int, EpisodeLog]
    env_id: str
    profile: str
    seed: int

    def rate(self, key: str = "is_success") -> float:
        return float(np.mean([e[key] for e in self.episodes]))

    def mean(self, key: str) -> float:
        return float(np.mean([e[key] for e in self.episodes]))


def episodes_needed(profile: str, n: int) -> int:
    """A profile without randomness gives the same episode for every seed: one stands for n."""
    return 1 if PROFILES[profile].is_deterministic else n


def make_vec(env_id: str, n: int, profile: str = "nominal", vehicle: str = "ae352",
             **env_kwargs):
    """The native vector env with same-step autoreset (a finished episode's last state and
    summary are in that step's infos)."""
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, profile=profile,
                        vehicle=vehicle, **env_kwargs)


def run_episodes(agent, env_id: str, n_episodes: int, *, profile: str = "nominal", seed: int = 0,
                 vehicle: str = "ae352", log: tuple[int, ...] | bool = (), deterministic=True,
                 progress=None, **env_kwargs) -> EvalResult:
    """Run episodes seed .. seed + n - 1 side by side; `log` picks episodes to record per step
    (True: all). `progress(k)` is called after each step with the episode-steps done since its
    last call: one per running episode, and for an episode that ended, the rest of its time
    limit (so that the calls add up to n_episodes x the time limit)."""
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes!r}")
    # what the agent observes (a learned agent's observation options) and the caller's kwargs
    env_kwargs = {**getattr(agent, "obs_kwargs", {}), **env_kwargs}
    venv = make_vec(env_id, n_episodes, profile, vehicle, **env_kwargs)
    core = venv.unwrapped.core if hasattr(venv, "unwrapped") else venv.core
    wanted = range(n_episodes) if log is True else [i for i in (log or ()) if i < n_episodes]
    logs = {i: EpisodeLog() for i in wanted}
    obs, info = venv.reset(seed=seed)
    if hasattr(agent, "bind"):
        agent.bind(venv)
    for i, lg in logs.items():
        lg.add_start(core.t[i], core.state[i], core.task.reference)
    finished = np.zeros(n_episodes, dtype=bool)
    limit = venv.unwrapped.max_episode_steps if hasattr(venv, "unwrapped") else None
    steps = 0
    episodes: list[dict | None] = [None] * n_episodes
    state, starts = None, np.ones(n_episodes, dtype=bool)
    while not finished.all():
        action, state = agent.predict(obs, state=state, episode_start=starts,
                                      deterministic=deterministic)
        cmd = core.action_to_rotor_speed(np.asarray(action, dtype=np.float64))
        obs, reward, term, trunc, info = venv.step(action)
        done = term | trunc
        for i, lg in logs.items():
            if finished[i]:
                continue
            step_info = info["final_info"] if done[i] else info
            s = info["final_state"][i] if done[i] else core.state[i]
            lg.add(step_info["t"][i], s, cmd[i], step_info["pos_err"][i],
                   step_info["yaw_err"][i], step_info["phase"][i],
                   {k: step_info["reward_" + k][i] for k in REWARD_KEYS})
        newly = done & ~finished
        for i in np.flatnonzero(newly):
            ep = {k: info["final_info"][k][i].item() for k in SUMMARY_KEYS}
            ep["seed"] = seed + int(i)
            ep["terminated"] = bool(term[i])
            episodes[i] = ep
        steps += 1
        if progress is not None:
            rest = max((limit or steps) - steps, 0) * int(newly.sum())
            progress(int((~finished).sum()) + rest)
        finished |= newly
        starts = done
    venv.close()
    return EvalResult(episodes, logs, env_id, profile, seed)
