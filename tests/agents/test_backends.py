"""The learner backends: configs that name one (and what sbx does not take), and sbx's SAC and
TD3 trained through train.py, resumed, loaded and evaluated as any run."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml

from agents.learned import LearnedAgent
from agents.training import config as cfg
from agents.evaluation.episodes import run_episodes

from in_process import in_process

HOVER = "quad_env/Hover-v1"
TINY = {"policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 800, "learning_starts": 200,
        "batch_size": 32, "buffer_size": 2000, "train_freq": 1, "gradient_steps": 1,
        "max_episode_steps": 60, "normalize": {"norm_obs": True},
        "policy_kwargs": {"net_arch": [16, 16], "activation_fn": "tanh"},
        "env_kwargs": {"profile": "perturbed"}, "eval": {"freq": 400, "n_episodes": 2},
        "checkpoint_freq": 400}


def _conf(tmp_path, algo, **changes):
    block = dict(TINY, **changes)
    if algo == "td3":
        block.update(noise_type="normal", noise_std=0.1)
    path = tmp_path / f"{algo}.yaml"
    path.write_text(yaml.safe_dump({HOVER: block}))
    return path


def test_configs_name_a_backend_and_what_it_does_not_take_is_refused(tmp_path):
    block = {"policy": "MlpPolicy", "n_envs": 2, "n_timesteps": 10}
    assert cfg.backend_of(cfg.validate(dict(block), "sac", HOVER, "t")) == "sb3"
    bad = [({"backend": "jax"}, "sac", "backend must be one of"),
           ({"backend": "sbx"}, "ppo", "trains ['sac', 'td3'], not 'ppo'"),
           ({"backend": "sbx", "pretrain": {"agent": "feedback"}}, "sac", "'pretrain'"),
           ({"backend": "sbx", "policy": "AsymmetricMlpPolicy"}, "td3", "MlpPolicy"),
           ({"backend": "sbx", "learning_rate": "lin_1e-3"}, "td3", "constant learning_rate"),
           ({"backend": "sbx", "policy_kwargs": {"optimizer_kwargs": {"fused": True}}}, "td3",
            "policy_kwargs.optimizer_kwargs' (backend sbx)")]
    for changes, algo, match in bad:
        with pytest.raises(cfg.ConfigError, match=re.escape(match)):
            cfg.validate(dict(block, **changes), algo, HOVER, "t")
    # the flag is the config key: --backend sbx with PPO exits 2 with the reason
    r = in_process("train.py", "--algo", "ppo", "--env", HOVER, "--backend", "sbx",
                   "--run-dir", str(tmp_path / "ppo"))
    assert r.returncode == 2 and "not 'ppo'" in r.stderr, r.stderr
    # a resumed run keeps its backend: the flag is refused there, not ignored
    r = in_process("train.py", "--resume", str(tmp_path / "ppo"), "--backend", "sbx")
    assert r.returncode == 2 and "--backend is for a new run" in r.stderr, r.stderr


@pytest.mark.extra("sbx")
@pytest.mark.slow
def test_sbx_trains_resumes_loads_and_acts_as_its_own_predict(tmp_path, algo="sac"):
    conf = _conf(tmp_path, algo)
    run = tmp_path / "run"
    r = in_process("train.py", "--algo", algo, "--env", HOVER, "--conf", str(conf),
                   "--backend", "sbx", "--run-dir", str(run), "--save-replay-buffer")
    assert r.returncode == 0, r.stderr
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["config"]["backend"] == "sbx"
    rows = (run / "evaluations.csv").read_text().splitlines()
    assert rows[1].startswith("400,") and rows[-1].startswith("800,")
    r = in_process("train.py", "--resume", str(run), "--n-timesteps", "1200")
    assert r.returncode == 0, r.stderr
    agent = LearnedAgent.load(run, HOVER, prefer_best=False)
    assert type(agent.model).__module__.startswith("sbx.")
    assert agent.model.num_timesteps == 1200
    # the numpy actor is the fast path evaluation takes: sbx's deterministic action
    assert agent._actor is not None
    x = np.random.default_rng(0).normal(size=(7, 30)).astype(np.float32) * 2
    want, _ = agent.model.predict(x, deterministic=True)
    np.testing.assert_allclose(agent._actor(x), want, atol=1e-5)
    res = run_episodes(agent, HOVER, 2, profile="perturbed", seed=0)
    assert len(res.episodes) == 2


@pytest.mark.extra("sbx")
def test_the_numpy_actor_of_sbx_td3_is_its_deterministic_action(activation="relu"):
    """(SAC's with tanh: the training test above.)"""
    from agents.learned.numpy_actor import numpy_actor
    from agents.training.backends import activation as act, algo_class
    from quad_env.envs.sb3 import SB3VecEnv

    env = SB3VecEnv.make(HOVER, 2)
    model = algo_class("td3", "sbx")("MlpPolicy", env, seed=1, policy_kwargs={
        "net_arch": [16, 8], "activation_fn": act(activation, "sbx")})
    x = np.random.default_rng(0).normal(size=(9, 30)).astype(np.float32) * 2
    want, _ = model.predict(x, deterministic=True)
    np.testing.assert_allclose(numpy_actor(model)(x), want, atol=1e-5)


def test_a_shipped_sbx_policy_without_the_extra_names_it(monkeypatch):
    import quad_env.extras as extras
    from agents.learned.agent import AgentLoadError
    from agents.loading import load_agent

    real = extras.installed
    monkeypatch.setattr(extras, "installed",
                        lambda m: m not in ("sbx", "jax", "flax") and real(m))
    with pytest.raises(AgentLoadError, match=re.escape('pip install "quad_env[sbx]"')):
        load_agent("sac", HOVER)  # the shipped SAC Hover policy trains on sbx
