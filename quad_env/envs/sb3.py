"""Stable-Baselines3 adapter: a native `QuadVectorEnv` exposed as an SB3 `VecEnv`.

SB3 accepts only its own VecEnv. Semantics: same-step autoreset; a finished env's info has
"terminal_observation" and "TimeLimit.truncated" (PPO bootstraps on it, SAC's replay buffer reads
it) plus "is_success" and the episode metrics.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .quad_env import QuadVectorEnv


class SB3VecEnv(VecEnv):
    """SB3 view of a QuadVectorEnv (many vehicles, one process)."""

    def __init__(self, venv: QuadVectorEnv):
        self.venv = venv
        self.render_mode = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions = None

    @classmethod
    def make(cls, env_id: str, num_envs: int, **kwargs) -> SB3VecEnv:
        """gymnasium.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point")."""
        import quad_env  # noqa: F401  (registers the ids)

        venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                            **kwargs)
        return cls(venv)

    def reset(self):
        seeds = [s for s in self._seeds]
        seed = None if all(s is None for s in seeds) else seeds
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, infos = self.venv.step(self._actions)
        done = terminated | truncated
        out = [{} for _ in range(self.num_envs)]
        summary_keys = [k for k in ("is_success", "pos_rmse", "max_pos_err", "energy_wh",
                                    "touchdown_speed_final", "episode_return") if k in infos]
        for i in np.flatnonzero(done):
            d = out[i]
            d["terminal_observation"] = infos["final_obs"][i]
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            for k in summary_keys:
                d[k] = infos[k][i].item()
        return obs, reward.astype(np.float32), done, out

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name, None) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
