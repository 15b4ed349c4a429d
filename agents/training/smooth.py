"""Smooth policies: CAPS's spatial term added to the actor loss of sbx's SAC and TD3, and to
SB3's PPO loss.

(Mysore et al. 2021, "Regularizing action policies for smooth control".) The actor's
deterministic action at an observation and at that observation plus Gaussian noise should agree:

    loss += weight * mean over the batch of |mu(s) - mu(s + sigma eps)|^2, eps ~ N(0, I),

in the normalized observation's units (VecNormalize's), so that a policy does not answer the
sensors' noise with rotor commands swinging step to step. With a `mask` (the env's
`sensor_entries`) only the entries the sensors' noise enters are moved: the policy stays free
to answer the noise-free ones (attitude, rotors, phase, the moving average of the error) with
high gains.

PPO (torch) takes the term through its policy's `evaluate_actions`, which its `train` calls once
per minibatch: the values come back unchanged, carrying the term's gradient (`_WithGradient`),
so that the one `loss.backward()` adds it before the gradient is clipped.
"""

from __future__ import annotations

import torch


def smooth_class(algo: str, weight: float, sigma: float, mask=None):
    """sbx's SAC or TD3 with the spatial smoothness term of `weight` at noise `sigma`, on the
    observation entries where `mask` (one per entry) is true, or all."""
    import jax
    import jax.numpy as jnp
    import sbx

    scale = sigma if mask is None else sigma * jnp.asarray(mask, dtype=jnp.float32)

    def gap(apply, params, observations, mode, key):
        nearby = perturbed(observations, key, scale)
        return weight * jnp.sum((mode - apply(params, nearby)) ** 2, axis=-1).mean()

    @jax.jit
    def update_sac_actor(actor_state, qf_state, ent_coef_state, observations, key):
        key, dropout_key, noise_key, smooth_key = jax.random.split(key, 4)

        def actor_loss(params):
            dist = actor_state.apply_fn(params, observations)
            actions = dist.sample(seed=noise_key)
            log_prob = dist.log_prob(actions).reshape(-1, 1)
            qf_pi = qf_state.apply_fn(qf_state.params, observations, actions,
                                      rngs={"dropout": dropout_key})
            ent_coef = ent_coef_state.apply_fn({"params": ent_coef_state.params})
            loss = (ent_coef * log_prob - jnp.min(qf_pi, axis=0)).mean()
            mode = lambda p, o: actor_state.apply_fn(p, o).mode()  # noqa: E731
            return loss + gap(mode, params, observations, dist.mode(), smooth_key), \
                -log_prob.mean()

        (loss, entropy), grads = jax.value_and_grad(actor_loss, has_aux=True)(actor_state.params)
        return actor_state.apply_gradients(grads=grads), qf_state, loss, key, entropy

    @jax.jit
    def update_td3_actor(actor_state, qf_state, observations, key):
        key, dropout_key, smooth_key = jax.random.split(key, 3)

        def actor_loss(params):
            actions = actor_state.apply_fn(params, observations)
            qf_pi = qf_state.apply_fn(qf_state.params, observations, actions,
                                      rngs={"dropout": dropout_key})
            return (-jnp.min(qf_pi, axis=0).mean()
                    + gap(actor_state.apply_fn, params, observations, actions, smooth_key))

        loss, grads = jax.value_and_grad(actor_loss)(actor_state.params)
        return actor_state.apply_gradients(grads=grads), qf_state, loss, key

    base, update = {"sac": (sbx.SAC, update_sac_actor), "td3": (sbx.TD3, update_td3_actor)}[algo]
    return type(f"Smooth{base.__name__}", (base,), {"update_actor": staticmethod(update)})


def perturbed(observations, key, scale):
    """observations + scale * eps, eps ~ N(0, I) drawn with `key` (scale: a number or one per
    entry)."""
    import jax

    return observations + scale * jax.random.normal(key, observations.shape)


def smooth_ppo_class(weight: float, sigma: float, mask=None):
    """SB3's PPO with the spatial smoothness term of `weight` at noise `sigma` on the
    observation entries where `mask` (one per entry) is true, or all."""
    from stable_baselines3 import PPO

    class SmoothPPO(PPO):
        def _setup_model(self):
            super()._setup_model()
            policy, evaluate = self.policy, self.policy.evaluate_actions
            scale = torch.full((self.observation_space.shape[0],), float(sigma))
            if mask is not None:
                scale = scale * torch.as_tensor(mask, dtype=torch.float32)

            def evaluate_smooth(obs, actions):
                values, log_prob, entropy = evaluate(obs, actions)
                term = weight * ((ppo_mean(policy, obs) - ppo_mean(policy, obs + scale
                                  * torch.randn_like(obs))) ** 2).sum(-1).mean()
                return _WithGradient.apply(values, term), log_prob, entropy

            policy.evaluate_actions = evaluate_smooth

    return SmoothPPO


def ppo_mean(policy, obs):
    """The deterministic action (the Gaussian's mean) of an SB3 ActorCriticPolicy at `obs`."""
    return policy.get_distribution(obs).distribution.mean


class _WithGradient(torch.autograd.Function):
    """`x` unchanged; the backward pass also runs through the scalar `term` with gradient 1,
    whatever reaches `x`: the gradient of (loss + term) where only the loss is written out."""

    @staticmethod
    def forward(ctx, x, term):
        return x.clone()

    @staticmethod
    def backward(ctx, grad):
        return grad, torch.ones((), dtype=grad.dtype)
