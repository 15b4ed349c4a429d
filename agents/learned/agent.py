"""Trained SB3 policies as agents: a model plus its observation-normalisation statistics.

`LearnedAgent.load` takes a run folder (`agents.runs`) or a model file inside one and prefers
`best/`.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import numpy as np
from agents import runs

from .history import FrameStack, check_frame_stack, stacked_space
from .numpy_actor import numpy_actor

class AgentLoadError(ValueError):
    """A model file that is missing, corrupt, or made for another env."""


class LearnedAgent:
    """SB3's `predict` on raw env observations (normalised here with the training stats);
    deterministic actions of an `MlpPolicy` come from `numpy_actor` (the same numbers, faster).
    """

    def __init__(self, model, obs_norm=None, env_id: str | None = None, name: str = "learned",
                 frame_stack: int = 1, obs_kwargs: dict | None = None):
        self.model = model
        self.obs_norm = obs_norm
        self.env_id = env_id
        self.name = name
        self.frame_stack = check_frame_stack(frame_stack)
        # the env's observation options it was trained with (`run_episodes` passes them on)
        self.obs_kwargs = dict(obs_kwargs or {})
        self._actor = numpy_actor(model) if hasattr(model, "policy") else None

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """With `frame_stack` k > 1 the state is the observation history (`FrameStack`):
        pass back what the last call returned, and `episode_start` where an episode began."""
        obs = np.asarray(observation, dtype=np.float32)
        history = None
        if self.frame_stack > 1:
            single = obs.ndim == 1
            rows = obs.reshape(1, -1) if single else obs
            if isinstance(state, FrameStack):
                history = state
                starts = (None if episode_start is None
                          else np.asarray(episode_start, dtype=bool).reshape(-1))
                stacked, _ = history.push(rows, starts)
            else:
                history = FrameStack(self.frame_stack)
                stacked = history.reset(rows)
            obs = stacked[0] if single else stacked
        if self.obs_norm is not None:
            obs = self.obs_norm.normalize_obs(obs).astype(np.float32)
        if deterministic and self._actor is not None:
            action = self._actor(obs)
            return (action[0] if obs.ndim == 1 else action), (
                history if history is not None else state)
        action, state = self.model.predict(obs, state=None if history is not None else state,
                                           episode_start=episode_start,
                                           deterministic=deterministic)
        return action, (history if history is not None else state)

    @classmethod
    def load(cls, path: str | Path, env_id: str | None = None, name: str | None = None,
             prefer_best: bool = True) -> LearnedAgent:
        """From a run folder or a model .zip; `env_id` given: refuse a model for another env."""
        from agents.training.config import ALGOS, algo_class, backend_of

        model_path, run_dir = runs.model_location(Path(path), prefer_best)
        if not model_path.is_file():
            raise AgentLoadError(f"no model file at {str(model_path)!r} (expected a run folder "
                                 f"with {runs.MODEL} or a .zip)")
        conf = runs.read_config(run_dir)
        trained_for = conf.get("env_id")
        if env_id is not None and trained_for is not None and trained_for != env_id:
            raise AgentLoadError(f"{model_path} was trained for {trained_for!r}, not {env_id!r}")
        algos = [conf["algo"]] if "algo" in conf else list(ALGOS)
        backend = backend_of(conf.get("config") or {})
        if not zipfile.is_zipfile(model_path):
            raise AgentLoadError(f"{model_path} is not a valid SB3 model file (not a zip)")
        model, errors = None, []
        for algo in algos:
            try:
                model = algo_class(algo, backend).load(model_path, device="cpu")
                break
            except Exception as exc:  # noqa: BLE001  (report every failure below)
                errors.append(f"{algo}: {exc}")
        if model is None:
            raise AgentLoadError(f"{model_path} could not be loaded: {'; '.join(errors)}")
        norm_path = model_path.parent / runs.NORM
        obs_norm = None
        if (conf.get("config") or {}).get("normalize") and not norm_path.is_file():
            raise AgentLoadError(f"{model_path} was trained on normalised observations but "
                                 f"{norm_path} is missing: without its statistics the policy "
                                 f"sees other inputs than it was trained on")
        if norm_path.is_file():
            try:
                with open(norm_path, "rb") as f:
                    obs_norm = pickle.load(f)
            except Exception as exc:  # noqa: BLE001
                raise AgentLoadError(f"{norm_path} is corrupt: {exc}") from exc
            if not getattr(obs_norm, "norm_obs", False):
                obs_norm = None
        from quad_env.envs.core import OBSERVATION_OPTIONS

        block = conf.get("config") or {}
        env_kwargs = block.get("env_kwargs") or {}
        agent = cls(model, obs_norm, trained_for, name or conf.get("algo", "learned"),
                    frame_stack=block.get("frame_stack", 1),
                    obs_kwargs={k: env_kwargs[k] for k in OBSERVATION_OPTIONS if k in env_kwargs})
        if env_id is not None:
            agent.check_env(env_id)
        return agent

    def check_env(self, env_id: str) -> None:
        """Refuse an env whose observation or action shape the model was not built for."""
        import gymnasium as gym

        env = gym.make(env_id, **self.obs_kwargs)
        obs_space = stacked_space(env.observation_space, self.frame_stack)
        for what, mine, theirs in (("observation", self.model.observation_space, obs_space),
                                   ("action", self.model.action_space, env.action_space)):
            if mine.shape != theirs.shape:
                raise AgentLoadError(f"model {what} shape {mine.shape} does not match "
                                     f"{env_id}'s {theirs.shape}: trained for another env")
        env.close()
