"""SB3 policies with an asymmetric critic: the critics see the whole observation, the actor only
its first `actor_obs_dim` values.

With `privileged_obs=True` the env appends the privileged block (noise-free state, disturbance,
parameter mismatch: `quad_env.envs.layout.PRIV_*`) at the end of the observation, so a critic
that sees it judges actions by what really happened, while the actor, which flies the vehicle,
sees what a real vehicle could measure. Config: `policy: AsymmetricMlpPolicy` (SAC, TD3); the
actor's part is set from the env (`agents.training.build`).
"""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import Actor as TD3Actor
from stable_baselines3.td3.policies import TD3Policy

NAME = "AsymmetricMlpPolicy"


class ActorSlice(BaseFeaturesExtractor):
    """The first `dim` values of a flat observation: what the actor sees."""

    def __init__(self, observation_space: spaces.Box, dim: int):
        if not 0 < dim <= observation_space.shape[0]:
            raise ValueError(f"actor_obs_dim must be in [1, {observation_space.shape[0]}], "
                             f"got {dim}")
        super().__init__(observation_space, dim)
        self.dim = dim

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return observations[:, :self.dim]


class _Asymmetric:
    """The actor (and its target) on `ActorSlice`; the critics on the flat observation."""

    actor_class: type

    def __init__(self, *args, actor_obs_dim: int, **kwargs):
        self.actor_obs_dim = int(actor_obs_dim)
        kwargs["share_features_extractor"] = False
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor=None):
        extractor = ActorSlice(self.observation_space, self.actor_obs_dim)
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, extractor)
        return self.actor_class(**actor_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict:
        data = super()._get_constructor_parameters()
        data["actor_obs_dim"] = self.actor_obs_dim
        return data


class AsymmetricSACPolicy(_Asymmetric, SACPolicy):
    actor_class = SACActor


class AsymmetricTD3Policy(_Asymmetric, TD3Policy):
    actor_class = TD3Actor


POLICIES = {"sac": AsymmetricSACPolicy, "td3": AsymmetricTD3Policy}
