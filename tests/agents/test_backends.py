"""The learner backends: configs that name one (and what sbx does not take, with the smoothing
options' checks), sbx's TD3 actor
on the numpy fast path, a shipped sbx policy without the extra. (SAC on sbx trained through
train.py, resumed, loaded and evaluated: the tiny SAC run of test_training.py.)"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.training import config as cfg

from in_process import in_process

HOVER = "quad_env/Hover-v1"
def test_configs_name_a_backend_and_what_it_does_not_take_is_refused(tmp_path):
    block = {"policy": "MlpPolicy", "n_envs": 2, "n_timesteps": 10}
    assert cfg.backend_of(cfg.validate(dict(block), "sac", HOVER, "t")) == "sb3"
    smooth = {"smoothness": {"weight": 1.0, "sigma": 0.1, "inputs": "sensors"}}
    assert cfg.validate(dict(block, **smooth), "ppo", HOVER, "t")["smoothness"]["weight"] == 1.0
    bad = [({"backend": "jax"}, "sac", "backend must be one of"),
           ({"backend": "sbx"}, "ppo", "trains ['sac', 'td3'], not 'ppo'"),
           ({"backend": "sbx", "pretrain": {"agent": "feedback"}}, "sac", "'pretrain'"),
           ({"backend": "sbx", "policy": "AsymmetricMlpPolicy"}, "td3", "MlpPolicy"),
           ({"backend": "sbx", "learning_rate": "lin_1e-3"}, "td3", "constant learning_rate"),
           ({"backend": "sbx", "policy_kwargs": {"optimizer_kwargs": {"fused": True}}}, "td3",
            "policy_kwargs.optimizer_kwargs' (backend sbx)"),
           ({"smoothness": {"weight": 1.0, "sigma": 0.1}}, "sac",
            "smoothness needs backend 'sbx' with sac or td3, or backend 'sb3' with ppo, got "
            "backend 'sb3', algo 'sac'"),
           ({"backend": "sbx", "smoothness": {"weight": 1.0}}, "sac",
            "smoothness takes the keys ['sigma', 'weight'] and optionally 'inputs', got "
            "['weight']"),
           ({"backend": "sbx", "smoothness": {"weight": 1.0, "sigma": 0.1, "inputs": "some"}},
            "sac", "smoothness.inputs must be one of ['all', 'sensors'], got 'some'"),
           ({"backend": "sbx", "smoothness": {"weight": -1.0, "sigma": 0.1}}, "td3",
            "smoothness.weight must be >= 0, got -1.0"),
           ({"actor_average": 0}, "sac", "'actor_average' must be >= 1 env steps, got 0"),
           ({"actor_average": 100}, "ppo", "off-policy actor (sac, td3), not 'ppo'")]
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
def test_the_numpy_actor_of_sbx_td3_is_its_deterministic_action(activation="relu"):
    """(SAC's with tanh: the tiny SAC run of test_training.py.)"""
    from agents.learned.numpy_actor import numpy_actor
    from agents.training.backends import activation as act, algo_class
    from quad_env.envs.sb3 import SB3VecEnv

    env = SB3VecEnv.make(HOVER, 2)
    model = algo_class("td3", "sbx")("MlpPolicy", env, seed=1, policy_kwargs={
        "net_arch": [16, 8], "activation_fn": act(activation, "sbx")})
    x = np.random.default_rng(0).normal(size=(9, 30)).astype(np.float32) * 2
    want, _ = model.predict(x, deterministic=True)
    np.testing.assert_allclose(numpy_actor(model)(x), want, atol=1e-5)


@pytest.mark.extra("sbx")
def test_sbx_sac_with_an_asymmetric_critic_acts_on_the_sensors_alone():
    """The config's AsymmetricMlpPolicy on sbx: the critics see the privileged block, the actor
    (and its numpy fast path) the leading entries only."""
    from agents.learned.numpy_actor import numpy_actor
    from agents.training.backends import algo_class
    from agents.training.build import build_policy
    from quad_env.envs.sb3 import SB3VecEnv

    env = SB3VecEnv.make(HOVER, 2, privileged_obs=True)
    dim = env.observation_space.shape[0] - env.get_attr("privileged_dim")[0]
    block = cfg.validate({"policy": "AsymmetricMlpPolicy", "backend": "sbx", "n_envs": 2,
                          "n_timesteps": 10, "policy_kwargs": {"net_arch": [16, 8]}},
                         "sac", HOVER, "t")
    policy, kwargs = build_policy("sac", block, env)
    assert kwargs["actor_obs_dim"] == dim == 30
    model = algo_class("sac", "sbx")(policy, env, seed=1, policy_kwargs=kwargs)
    x = np.random.default_rng(0).normal(size=(9, env.observation_space.shape[0]))
    x = x.astype(np.float32) * 2
    want, _ = model.predict(x, deterministic=True)
    np.testing.assert_allclose(numpy_actor(model)(x), want, atol=1e-5)
    other = x.copy()
    other[:, dim:] += 1.0
    np.testing.assert_array_equal(model.predict(other, deterministic=True)[0], want)
    moved = x.copy()
    moved[:, 0] += 1.0  # a sensor entry does move it
    assert not np.allclose(model.predict(moved, deterministic=True)[0], want)
    q = model.policy.qf.apply(model.policy.qf_state.params, other[:1], want[:1])
    assert not np.allclose(q, model.policy.qf.apply(model.policy.qf_state.params, x[:1],
                                                    want[:1]))  # the critics see it all


def test_a_shipped_sbx_policy_without_the_extra_names_it(monkeypatch):
    import quad_env.extras as extras
    from agents.learned.agent import AgentLoadError
    from agents.loading import load_agent

    real = extras.installed
    monkeypatch.setattr(extras, "installed",
                        lambda m: m not in ("sbx", "jax", "flax") and real(m))
    with pytest.raises(AgentLoadError, match=re.escape('pip install "quad_env[sbx]"')):
        load_agent("sac", HOVER)  # the shipped SAC Hover policy trains on sbx


JIT_ONCE = ("import sys; sys.path.insert(0, {root!r}); from agents.training.backends import "
            "jax_compile_cache; jax_compile_cache(); import jax; "
            "jax.jit(lambda x: (x * 3.0).sum())(jax.numpy.ones(5)).block_until_ready(); "
            "print(jax.config.jax_compilation_cache_dir)")


def test_the_jax_cache_goes_to_the_users_cache_folder_unless_one_is_named_or_unwritable(
        tmp_path, monkeypatch):
    from agents.training import backends

    for var in ("JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS",
                "JAX_COMPILATION_CACHE_MAX_SIZE"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))
    (tmp_path / "file").write_text("")  # not a folder: not writable, even by root
    backends.jax_compile_cache()
    assert "JAX_COMPILATION_CACHE_DIR" not in os.environ  # no cache, no error
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "mine"))
    backends.jax_compile_cache()
    assert os.environ["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "mine")  # the user's
    assert "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR")
    backends.jax_compile_cache()
    assert os.environ["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "xdg" / "quad_env" / "jax")
    assert os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] == "0"  # every function
    assert int(os.environ["JAX_COMPILATION_CACHE_MAX_SIZE"]) > 0  # JAX's file lock on
    called = []
    monkeypatch.setattr(backends, "jax_compile_cache", lambda: called.append(1))
    if importlib.util.find_spec("sbx") is not None:
        backends.algo_class("sac", "sbx")
        assert called == [1]


@pytest.mark.extra("sbx")
def test_a_process_loads_what_an_earlier_one_compiled(tmp_path):
    """What JAX does with that setting: the first process writes its entries, the next finds
    them and writes none."""
    root = str(Path(__file__).resolve().parents[2])
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    cache = tmp_path / "quad_env" / "jax"

    def run():
        r = subprocess.run([sys.executable, "-c", JIT_ONCE.format(root=root)], env=env,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0 and "Error" not in r.stderr, r.stderr[-2000:]
        assert r.stdout.split()[-1] == str(cache)
        return sorted(p.name for p in cache.iterdir() if not p.name.startswith("."))

    first = run()
    assert first, "nothing written"
    assert run() == first
