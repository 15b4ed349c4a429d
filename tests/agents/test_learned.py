"""LearnedAgent's numpy actor: the same deterministic actions as SB3's predict."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC

import quad_env  # noqa: F401
from agents.learned import LearnedAgent, numpy_actor
from agents.learned.activations import ACTIVATIONS


def models(activation):
    env = gym.make("quad_env/Circle-v1")
    act = getattr(torch.nn, ACTIVATIONS[activation][0])
    ppo = PPO("MlpPolicy", env, device="cpu", seed=1,
              policy_kwargs={"net_arch": {"pi": [32, 16], "vf": [8]}, "activation_fn": act})
    sac = SAC("MlpPolicy", env, device="cpu", seed=1, buffer_size=10,
              policy_kwargs={"net_arch": [32, 16], "activation_fn": act})
    gen = torch.Generator().manual_seed(2)
    for model in (ppo, sac):  # weights away from their initialisation: outputs up to the bounds
        with torch.no_grad():
            for p in model.policy.parameters():
                p.add_(0.3 * torch.randn(p.shape, generator=gen))
    return env, ppo, sac


@pytest.mark.parametrize("activation", sorted(ACTIVATIONS))
def test_numpy_actor_equals_sb3_predict_for_ppo_and_sac(activation):
    env, ppo, sac = models(activation)
    rng = np.random.default_rng(0)
    obs = (rng.standard_normal((64, env.observation_space.shape[0])) * 3).astype(np.float32)
    for model in (ppo, sac):
        act = numpy_actor(model)
        assert act is not None
        want, _ = model.predict(obs, deterministic=True)
        got = act(obs)
        assert got.dtype == np.float32 and got.shape == want.shape
        np.testing.assert_allclose(got, want, atol=2e-5, rtol=1e-5)
        if model is ppo:  # the clip is exercised, and values inside the bounds
            assert (np.abs(want) == 1.0).any() and (np.abs(want) < 0.9).any()
        agent = LearnedAgent(model)
        single, state = agent.predict(obs[0])
        assert single.shape == (4,) and state is None
        np.testing.assert_allclose(single, want[0], atol=2e-5, rtol=1e-5)
        # stochastic actions still come from SB3
        noisy, _ = agent.predict(obs, deterministic=False)
        assert not np.allclose(noisy, want)


def test_numpy_actor_follows_training_and_declines_other_policies():
    env, ppo, _ = models("tanh")
    obs = np.ones((3, env.observation_space.shape[0]), np.float32)
    act = numpy_actor(ppo)
    before = act(obs).copy()
    with torch.no_grad():  # an optimizer updates the parameters in place
        ppo.policy.action_net.bias.add_(0.05)
    np.testing.assert_allclose(act(obs), ppo.predict(obs, deterministic=True)[0], atol=2e-5)
    assert not np.allclose(act(obs), before)
    sde = PPO("MlpPolicy", env, device="cpu", use_sde=True)
    assert numpy_actor(sde) is None  # gSDE: SB3's predict is used
    np.testing.assert_array_equal(LearnedAgent(sde).predict(obs)[0],
                                  sde.predict(obs, deterministic=True)[0])



def test_numpy_actor_equals_sb3_predict_for_td3_and_the_asymmetric_policies():
    """TD3's tanh actor, and actors that see only the observation's leading part (the critics
    see the privileged block too): the same actions as predict, and the privileged values
    change nothing the actor does."""
    from stable_baselines3 import TD3

    from agents.learned.policies import AsymmetricSACPolicy, AsymmetricTD3Policy

    env = gym.make("quad_env/Hover-v1", privileged_obs=True, action_history=2)
    dim = env.observation_space.shape[0] - env.unwrapped.privileged_dim
    assert dim == 30 + 8
    kw = {"net_arch": [32, 16]}
    models = [TD3("MlpPolicy", env, device="cpu", seed=1, buffer_size=10, policy_kwargs=kw)]
    for algo, policy in ((SAC, AsymmetricSACPolicy), (TD3, AsymmetricTD3Policy)):
        models.append(algo(policy, env, device="cpu", seed=1, buffer_size=10,
                           policy_kwargs={**kw, "actor_obs_dim": dim}))
    rng = np.random.default_rng(0)
    obs = (rng.standard_normal((64, env.observation_space.shape[0])) * 3).astype(np.float32)
    for model in models:
        act = numpy_actor(model)
        assert act is not None
        want, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(act(obs), want, atol=2e-5, rtol=1e-5)
        if model is not models[0]:
            assert model.policy.actor.features_dim == dim
            assert model.policy.critic.features_extractor.features_dim == obs.shape[1]
            other = obs.copy()
            other[:, dim:] += 1.0
            np.testing.assert_array_equal(model.predict(other, deterministic=True)[0], want)
