"""The observation history (`agents.learned.history`) as an SB3 VecEnv wrapper, for training."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnvWrapper

from agents.learned.history import FrameStack, stacked_space


class VecHistory(VecEnvWrapper):
    """SB3 VecEnv wrapper: observations are the last k of the wrapped env's, oldest first;
    a finished episode's info["terminal_observation"] is its last stack."""

    def __init__(self, venv, k: int):
        self.history = FrameStack(k)
        super().__init__(venv, observation_space=stacked_space(venv.observation_space, k))

    def reset(self):
        return self.history.reset(self.venv.reset()).copy()

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        final = None
        if done.any():
            final = np.zeros_like(obs)
            for i in np.flatnonzero(done):
                final[i] = infos[i]["terminal_observation"]
        stacked, last = self.history.push(obs, done, final)
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = last[i]
        return stacked.copy(), reward, done, infos
