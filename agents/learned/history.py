"""Observation history for memoryless policies: the last k observations side by side.

An MLP sees only the current observation. Under the `perturbed` profile the observation noise
(5 mm, 1 cm/s) is as large as the Maneuver's touchdown bound, and averaging over time is what
a filter does. With `frame_stack: k` in a config block, the policy gets the last k
observations, oldest first, and can average them itself (what that measured:
docs/training.md, "Warm start and memory").

One implementation serves training (`agents.training.vec_history.VecHistory`, an SB3
VecEnv wrapper), the warm start's data collection and evaluation (`LearnedAgent`), so a policy
sees in evaluation exactly what it saw in training. At an episode start the history is filled
with that first observation (not with zeros as SB3's VecFrameStack does: a zero is a real
observation value here, e.g. no position error).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


def check_frame_stack(k) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise ValueError(f"frame_stack must be an integer >= 1, got {k!r}")
    return int(k)


def stacked_space(space: gym.spaces.Box, k: int) -> gym.spaces.Box:
    """The Box of k observations of `space` side by side."""
    return gym.spaces.Box(np.tile(space.low, k), np.tile(space.high, k), dtype=space.dtype)


class FrameStack:
    """History of N observation streams: (N, k, D) buffer, read as (N, k D), oldest first."""

    def __init__(self, k: int):
        self.k = check_frame_stack(k)
        self.buf: np.ndarray | None = None

    def reset(self, obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Start the streams in `mask` (default all) at `obs` (N, D); returns the stack."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 2:
            raise ValueError(f"expected observations of shape (N, D), got {obs.shape}")
        if self.buf is None or self.buf.shape[::2] != obs.shape or mask is None:
            self.buf = np.repeat(obs[:, None, :], self.k, axis=1)
        else:
            self.buf[mask] = obs[mask][:, None, :]
        return self.stacked()

    def push(self, obs: np.ndarray, starts: np.ndarray | None = None,
             final_obs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Append `obs` (N, D). Rows in `starts` began a new episode with `obs`; their last
        episode ended with `final_obs` (N, D; only those rows are read). Returns the stack
        and, where `final_obs` is given, the stacks that ended those episodes ((N, k D);
        rows outside `starts` are the same as the stack)."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.buf is None:
            raise RuntimeError("FrameStack.push before reset")
        self.buf[:, :-1] = self.buf[:, 1:]
        self.buf[:, -1] = obs
        final = None
        if starts is not None and np.any(starts):
            if final_obs is not None:
                self.buf[starts, -1] = np.asarray(final_obs, dtype=np.float32)[starts]
                final = self.stacked().copy()
            self.reset(obs, starts)
        elif final_obs is not None:
            final = self.stacked().copy()
        return self.stacked(), final

    def stacked(self) -> np.ndarray:
        return self.buf.reshape(self.buf.shape[0], -1)
