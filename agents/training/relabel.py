"""A replay buffer that keeps each transition's reward terms, so that a curriculum can recompute
the stored rewards when it changes the weights (Learning to Fly recomputes its replay buffer's
rewards at every curriculum step; without it, old transitions keep paying the old weights).

The terms come from the training env (`quad_env.envs.sb3.SB3VecEnv.reward_terms`, in
`layout.REWARD_KEYS` order). Only terms linear in their weight can be rescaled: position,
velocity, heading, alive, takeoff and the flare's two (the rate and effort terms are capped,
and the terminal term holds the crash penalty and the Maneuver's landing bonus together).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer

from quad_env.envs.layout import REWARD_KEYS

# reward weight -> the reward term it scales (linearly)
LINEAR_TERMS = {"position_weight": "position", "velocity_weight": "velocity",
                "heading_weight": "heading", "alive_weight": "alive",
                "takeoff_weight": "takeoff", "flare_weight": "flare",
                "flare_height_weight": "flare_height"}


def terms_env(venv):
    """The env under SB3's wrappers (VecNormalize, VecMonitor, ...) that has `reward_terms`,
    else the innermost one."""
    while not hasattr(venv, "reward_terms") and hasattr(venv, "venv"):
        venv = venv.venv
    return venv


class TermReplayBuffer(ReplayBuffer):
    """SB3's ReplayBuffer plus the reward terms of every transition (`terms`, float32, shape
    (buffer_size, n_envs, len(REWARD_KEYS))), all at the weights `weights` (the linear ones).
    `attach(env)` names the env whose `reward_terms` are read at each `add` (scaled to
    `weights` where the env paid other weights); `relabel(weights)` rescales the stored terms
    to new weights and recomputes the stored rewards as their sum."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.optimize_memory_usage:
            raise ValueError("TermReplayBuffer does not support optimize_memory_usage")
        self.terms = np.zeros((self.buffer_size, self.n_envs, len(REWARD_KEYS)), dtype=np.float32)
        self.weights: dict[str, float] | None = None  # set by the first attach
        self._env = None

    def attach(self, venv) -> None:
        env = terms_env(venv)
        if not hasattr(env, "reward_terms"):
            raise TypeError(f"relabelling needs the env's reward terms (quad_env's SB3VecEnv), "
                            f"got {type(env).__name__}")
        self._env = env
        if self.weights is None:
            self.weights = {k: float(env.term_weights[k]) for k in LINEAR_TERMS}

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_env"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._env = None

    def add(self, obs, next_obs, action, reward, done, infos) -> None:
        if self._env is None:
            raise RuntimeError("TermReplayBuffer.attach(env) before the first transition")
        terms = self.terms[self.pos]
        terms[:] = self._env.reward_terms
        paid = self._env.term_weights
        scaled = False
        for name, term in LINEAR_TERMS.items():
            if paid[name] != self.weights[name]:  # the curriculum moved on after this step
                j = REWARD_KEYS.index(term)
                terms[:, j] *= np.float32(self.weights[name] / paid[name])
                scaled = True
        super().add(obs, next_obs, action, terms.sum(axis=-1) if scaled else reward, done, infos)

    def stored(self) -> slice:
        return slice(0, self.buffer_size if self.full else self.pos)

    def relabel(self, weights: dict[str, float]) -> None:
        """Rescale the stored terms to `weights` (names in LINEAR_TERMS; the others stay) and
        set the stored rewards to the terms' sum."""
        unknown = sorted(set(weights) - set(LINEAR_TERMS))
        if unknown:
            raise ValueError(f"cannot relabel {unknown}: only {sorted(LINEAR_TERMS)} scale "
                             f"their terms linearly")
        rows = self.stored()
        for name, w in weights.items():
            old = self.weights[name]
            if w != old:
                if old == 0:
                    raise ValueError(f"cannot relabel {name} from 0: its terms were not kept")
                f = w / old
                self.terms[rows, :, REWARD_KEYS.index(LINEAR_TERMS[name])] *= np.float32(f)
                self.weights[name] = float(w)
        self.rewards[rows] = self.terms[rows].sum(axis=-1)
