"""The deterministic action of an SB3 `MlpPolicy` computed in numpy (evaluation's fast path)."""

from __future__ import annotations

import numpy as np

from .activations import ACTIVATIONS

NUMPY = {torch_name: fn for torch_name, fn in ACTIVATIONS.values()}  # torch.nn class -> numpy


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
        elif name in NUMPY and (name != "LeakyReLU" or m.negative_slope == 0.01):
            layers.append(NUMPY[name])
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
