"""sbx's SAC policy with an asymmetric critic: the critics see the whole observation, the actor
only its first `actor_obs_dim` values (the JAX twin of `policies.AsymmetricSACPolicy`).

With the env's `privileged_obs=True` the noise-free state, disturbance and mismatch sit at the
observation's end: the critic judges a landing by the true vertical speed, the actor flies on
what a real vehicle could measure.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
from sbx.common.policies import SquashedGaussianActor
from sbx.sac.policies import SACPolicy


class SlicedActor(SquashedGaussianActor):
    """sbx's squashed Gaussian actor on the first `actor_obs_dim` observation values."""

    actor_obs_dim: int = 0

    def __call__(self, x: jnp.ndarray):
        return SquashedGaussianActor.__call__(self, x[..., :self.actor_obs_dim])


class AsymmetricSACPolicy(SACPolicy):
    """sbx's SACPolicy whose actor is a `SlicedActor` of `actor_obs_dim` values."""

    def __init__(self, *args, actor_obs_dim: int, **kwargs):
        if int(actor_obs_dim) < 1:
            raise ValueError(f"actor_obs_dim must be >= 1, got {actor_obs_dim!r}")
        self.actor_obs_dim = int(actor_obs_dim)
        kwargs["actor_class"] = functools.partial(SlicedActor, actor_obs_dim=self.actor_obs_dim)
        super().__init__(*args, **kwargs)


POLICIES = {"sac": AsymmetricSACPolicy}
