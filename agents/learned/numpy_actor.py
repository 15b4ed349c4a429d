"""The deterministic action of an SB3 `MlpPolicy` computed in numpy (evaluation's fast path)."""

from __future__ import annotations

import numpy as np

from .activations import ACTIVATIONS

NUMPY = {torch_name: fn for torch_name, fn in ACTIVATIONS.values()}  # torch.nn class -> numpy


def _input_width(extractor) -> int | None:
    """How many leading observation values an actor's features extractor passes on: all
    (FlattenExtractor: None), the first `dim` (`policies.ActorSlice`), or -1 for any other."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from .policies import ActorSlice

    if isinstance(extractor, FlattenExtractor):
        return None
    return extractor.dim if isinstance(extractor, ActorSlice) else -1


def numpy_actor(model):
    """The deterministic action of an SB3 `MlpPolicy` (PPO, SAC, TD3, and the asymmetric
    policies' actors) as float32 numpy layers, or None for any other policy: PPO's Gaussian
    mean clipped to the action bounds, SAC's squashed mean and TD3's tanh output rescaled to
    them (what `model.predict(obs, deterministic=True)` returns, within float32 rounding).
    Several times faster than SB3's `predict` (torch dispatch and the distribution objects),
    which is most of an evaluation's time. The arrays are views of the torch parameters, so
    they follow training. sbx's SAC and TD3 (`_sbx_actor`) likewise."""
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    policy = model.policy
    if type(model).__module__.startswith("sbx."):
        return _sbx_actor(model)
    if isinstance(policy, ActorCriticPolicy):
        if (type(policy.action_dist) is not DiagGaussianDistribution or policy.squash_output):
            return None
        width = _input_width(policy.pi_features_extractor)
        modules = [*policy.mlp_extractor.policy_net, policy.action_net]
        squash, rescale = False, False
    elif isinstance(policy, SACPolicy):
        if policy.actor.use_sde:
            return None
        width = _input_width(policy.actor.features_extractor)
        modules, squash, rescale = [*policy.actor.latent_pi, policy.actor.mu], True, True
    elif isinstance(policy, TD3Policy):  # its mu ends in a tanh
        width = _input_width(policy.actor.features_extractor)
        modules, squash, rescale = [*policy.actor.mu], False, True
    else:
        return None
    if width == -1:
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
    return _numpy_layers(model, layers, width, squash, rescale)


def _sbx_actor(model):
    """sbx's TD3 and SAC actors (flax): Dense layers with the policy's activation between
    them; TD3's last layer ends in a tanh, SAC's deterministic action is tanh of its mean
    (the layer before the log-std one). None for anything else (layer norm, dropout). A
    copy of the parameters: build it again after training on."""
    actor = model.policy.actor
    params = model.policy.actor_state.params["params"]
    names = [f"Dense_{i}" for i in range(len(params))]
    probe = np.linspace(-3.0, 3.0, 13, dtype=np.float32)  # a loaded model's is a new object
    out = np.asarray(actor.activation_fn(probe))
    act_name = next((k for k, (_, f) in ACTIVATIONS.items()
                     if np.allclose(out, f(probe), atol=1e-6)), None)
    if set(params) != set(names) or act_name is None:
        return None
    from sbx.common.policies import SquashedGaussianActor

    sac = isinstance(actor, SquashedGaussianActor)  # (and `sbx_policies.SlicedActor`)
    keep = names[:-1] if sac else names  # SAC's last layer is the log-std
    dense = [(np.asarray(params[n]["kernel"], np.float32), np.asarray(params[n]["bias"],
                                                                      np.float32))
             for n in keep]
    if len(dense) != len(actor.net_arch) + 1:
        return None
    fn = ACTIVATIONS[act_name][1]
    layers = []
    for i, layer in enumerate(dense):
        layers.append(layer)
        if i < len(dense) - 1:
            layers.append(fn)
    width = getattr(actor, "actor_obs_dim", None)  # `sbx_policies.SlicedActor`: its slice
    return _numpy_layers(model, layers, width, squash=True, rescale=True)


def _numpy_layers(model, layers, width, squash, rescale):
    low = model.action_space.low.astype(np.float32)
    high = model.action_space.high.astype(np.float32)

    def act(obs: np.ndarray) -> np.ndarray:
        x = obs.reshape(-1, obs.shape[-1]).astype(np.float32, copy=False)
        if width is not None:
            x = x[:, :width]
        for layer in layers:
            x = layer(x) if callable(layer) else x @ layer[0] + layer[1]
        if squash:
            x = np.tanh(x)
        if rescale:
            return low + 0.5 * (x + 1.0) * (high - low)
        return np.clip(x, low, high)

    return act
