"""Trained SB3 policies as agents: a model plus its observation-normalisation statistics.

A run folder (written by `train.py`) holds `config.yaml` (algo, env id, the resolved block),
`model.zip` and `vecnormalize.pkl` (latest), and `best/` (the same for the best evaluation).
`LearnedAgent.load` takes a run folder or a model file inside one and prefers `best/`.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import numpy as np
import yaml

from .history import FrameStack, check_frame_stack, stacked_space

MODEL, NORM, CONFIG, META = "model.zip", "vecnormalize.pkl", "config.yaml", "meta.json"
BEST = "best"


class AgentLoadError(ValueError):
    """A model file that is missing, corrupt, or made for another env."""


ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0),
               "ELU": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
               "LeakyReLU": lambda x: np.where(x > 0, x, 0.01 * x),
               "SiLU": lambda x: x / (1.0 + np.exp(-x))}


def numpy_actor(model):
    """The deterministic action of an SB3 `MlpPolicy` as float32 numpy layers, or None for any
    other policy: PPO's Gaussian mean clipped to the action bounds, SAC's squashed mean
    rescaled to them (what `model.predict(obs, deterministic=True)` returns, within float32
    rounding). One pass over 16 observations takes ~20 us against ~300 us for SB3's `predict`
    (torch dispatch and the distribution objects), which is most of an evaluation's time. The
    arrays are views of the torch parameters, so they follow training."""
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from stable_baselines3.sac.policies import SACPolicy

    policy = model.policy
    if isinstance(policy, ActorCriticPolicy):
        if (type(policy.action_dist) is not DiagGaussianDistribution or policy.squash_output
                or not isinstance(policy.pi_features_extractor, FlattenExtractor)):
            return None
        modules, squash = [*policy.mlp_extractor.policy_net, policy.action_net], False
    elif isinstance(policy, SACPolicy):
        actor = policy.actor
        if actor.use_sde or not isinstance(actor.features_extractor, FlattenExtractor):
            return None
        modules, squash = [*actor.latent_pi, actor.mu], True
    else:
        return None
    layers = []
    for m in modules:
        name = type(m).__name__
        if name == "Linear":
            layers.append((m.weight.detach().numpy().T, m.bias.detach().numpy()))
        elif name in ACTIVATIONS and (name != "LeakyReLU" or m.negative_slope == 0.01):
            layers.append(ACTIVATIONS[name])
        else:
            return None
    low = model.action_space.low.astype(np.float32)
    high = model.action_space.high.astype(np.float32)

    def act(obs: np.ndarray) -> np.ndarray:
        x = obs.reshape(-1, obs.shape[-1]).astype(np.float32, copy=False)
        for layer in layers:
            x = layer(x) if callable(layer) else x @ layer[0] + layer[1]
        if squash:
            return low + 0.5 * (np.tanh(x) + 1.0) * (high - low)
        return np.clip(x, low, high)

    return act


class LearnedAgent:
    """SB3's `predict` on raw env observations (normalised here with the training stats);
    deterministic actions of an `MlpPolicy` come from `numpy_actor` (the same numbers, faster).
    """

    def __init__(self, model, obs_norm=None, env_id: str | None = None, name: str = "learned",
                 frame_stack: int = 1):
        self.model = model
        self.obs_norm = obs_norm
        self.env_id = env_id
        self.name = name
        self.frame_stack = check_frame_stack(frame_stack)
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
        from .config import algo_class

        path = Path(path)
        if path.is_dir():
            folder = path / BEST if prefer_best and (path / BEST / MODEL).is_file() else path
            model_path = folder / MODEL
            run_dir = path.parent if path.name == BEST and not (path / CONFIG).is_file() else path
        else:
            model_path = path
            run_dir = path.parent.parent if path.parent.name == BEST else path.parent
        if not model_path.is_file():
            raise AgentLoadError(f"no model file at {str(model_path)!r} (expected a run folder "
                                 f"with {MODEL} or a .zip)")
        conf = {}
        if (run_dir / CONFIG).is_file():
            conf = yaml.safe_load((run_dir / CONFIG).read_text()) or {}
        trained_for = conf.get("env_id")
        if env_id is not None and trained_for is not None and trained_for != env_id:
            raise AgentLoadError(f"{model_path} was trained for {trained_for!r}, not {env_id!r}")
        algos = [conf["algo"]] if "algo" in conf else ["ppo", "sac"]
        if not zipfile.is_zipfile(model_path):
            raise AgentLoadError(f"{model_path} is not a valid SB3 model file (not a zip)")
        model, errors = None, []
        for algo in algos:
            try:
                model = algo_class(algo).load(model_path, device="cpu")
                break
            except Exception as exc:  # noqa: BLE001  (report every failure below)
                errors.append(f"{algo}: {exc}")
        if model is None:
            raise AgentLoadError(f"{model_path} could not be loaded: {'; '.join(errors)}")
        norm_path = model_path.parent / NORM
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
        agent = cls(model, obs_norm, trained_for, name or conf.get("algo", "learned"),
                    frame_stack=(conf.get("config") or {}).get("frame_stack", 1))
        if env_id is not None:
            agent.check_env(env_id)
        return agent

    def check_env(self, env_id: str) -> None:
        """Refuse an env whose observation or action shape the model was not built for."""
        import gymnasium as gym

        env = gym.make(env_id)
        obs_space = stacked_space(env.observation_space, self.frame_stack)
        for what, mine, theirs in (("observation", self.model.observation_space, obs_space),
                                   ("action", self.model.action_space, env.action_space)):
            if mine.shape != theirs.shape:
                raise AgentLoadError(f"model {what} shape {mine.shape} does not match "
                                     f"{env_id}'s {theirs.shape}: trained for another env")
        env.close()
