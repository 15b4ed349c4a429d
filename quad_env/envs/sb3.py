"""Stable-Baselines3 adapter: a native `QuadVectorEnv` exposed as an SB3 `VecEnv`.

SB3 accepts only its own VecEnv. Semantics: same-step autoreset; a finished env's info has
"terminal_observation" and "TimeLimit.truncated" (PPO bootstraps on it, SAC's replay buffer reads
it) plus "is_success" and the episode metrics. All sub-envs are one batched simulation, so the
VecEnv methods that take `indices` (`get_attr`, `set_attr`, `env_method`) act on the batch:
they accept all sub-envs (indices None or every index) and refuse a subset with a ValueError;
`get_attr` of a missing attribute raises AttributeError, as SB3's own VecEnvs do.
`reward_terms` holds the last step's reward terms, (num_envs, 8) in `layout.REWARD_KEYS` order,
the finished episode's for a sub-env that restarted (they add up to the reward), and
`term_weights` the reward weights they were paid at: what a replay buffer keeps to recompute
rewards when the weights change (`agents.training.relabel`).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .layout import REWARD_KEYS
from .quad_env import QuadVectorEnv, check_autoreset_mode

_TERMS = tuple("reward_" + k for k in REWARD_KEYS)

# the episode summary copied into a finished sub-env's info
INFO_SUMMARY = ("is_success", "pos_rmse", "max_pos_err", "energy_wh", "touchdown_speed_final",
                "episode_return")


class SB3VecEnv(VecEnv):
    """SB3 view of a QuadVectorEnv (many vehicles, one process), with same-step autoreset."""

    def __init__(self, venv: QuadVectorEnv):
        unwrapped = getattr(venv, "unwrapped", venv)
        if getattr(unwrapped, "autoreset_mode", None) != AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3VecEnv needs a vector env with autoreset_mode SAME_STEP, got "
                             f"{getattr(unwrapped, 'autoreset_mode', None)!r}; use "
                             f"SB3VecEnv.make(env_id, num_envs, ...)")
        self.venv = venv
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions = None
        self._core = unwrapped.core
        self.term_weights = self._core.reward_weights  # replaced, never changed, by the core
        self._last = None  # the last step's infos and ended sub-envs

    @classmethod
    def make(cls, env_id: str, num_envs: int, **kwargs) -> SB3VecEnv:
        """gymnasium.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point",
        autoreset_mode=SAME_STEP, **kwargs)."""
        import quad_env  # noqa: F401  (registers the ids)

        mode = check_autoreset_mode(kwargs.pop("autoreset_mode", AutoresetMode.SAME_STEP))
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3's VecEnv resets within the step: autoreset_mode must be "
                             f"SAME_STEP, got {mode!r}")
        venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                            autoreset_mode=mode, **kwargs)
        return cls(venv)

    def reset(self):
        seeds = list(self._seeds)
        seed = None if all(s is None for s in seeds) else seeds
        options = self._options[0] if self._options and self._options[0] else None
        obs, _ = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        self.term_weights = self._core.reward_weights
        obs, reward, terminated, truncated, infos = self.venv.step(self._actions)
        done = terminated | truncated
        self._last = (infos, done)
        out = [{} for _ in range(self.num_envs)]
        if done.any():
            final = infos["final_info"]
            keys = [k for k in INFO_SUMMARY if k in final]
            for i in np.flatnonzero(done):
                d = out[i]
                d["terminal_observation"] = infos["final_obs"][i]
                d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                for k in keys:
                    d[k] = final[k][i].item()
        return obs, reward.astype(np.float32), done, out

    @property
    def reward_terms(self) -> np.ndarray:
        """The last step's reward terms (num_envs, 8), read from its infos when asked."""
        if self._last is None:
            return np.zeros((self.num_envs, len(_TERMS)))
        infos, done = self._last
        terms = np.stack([infos[k] for k in _TERMS], axis=1)
        if done.any():
            final = infos["final_info"]
            terms[done] = np.stack([final[k][done] for k in _TERMS], axis=1)
        return terms

    def close(self):
        self.venv.close()

    def get_images(self):
        frames = self.venv.render() if self.render_mode == "rgb_array" else None
        return list(frames) if frames else [None] * self.num_envs

    def _check_all(self, indices, what: str) -> int:
        """The number of sub-envs `indices` names; ValueError unless it names all of them."""
        idx = self._get_indices(indices)
        if sorted(int(i) for i in idx) != list(range(self.num_envs)):
            raise ValueError(f"{what}: the {self.num_envs} sub-envs are one batched simulation; "
                             f"indices must be None or all of them, got {indices!r}")
        return len(idx)

    def get_attr(self, attr_name, indices=None):
        value = getattr(self.venv, attr_name)  # AttributeError when missing
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        self._check_all(indices, f"set_attr({attr_name!r})")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        n = self._check_all(indices, f"env_method({method_name!r})")
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * n

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int | np.integer) else list(indices)
