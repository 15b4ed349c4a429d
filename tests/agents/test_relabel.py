"""The curriculum's replay-buffer relabelling: the SB3 env's reward terms, the buffer that keeps
them, and a TD3 run whose stored rewards follow the weights."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from gymnasium import spaces

from agents.training.relabel import LINEAR_TERMS, TermReplayBuffer
from quad_env.envs.layout import REWARD_KEYS
from quad_env.envs.sb3 import SB3VecEnv

from in_process import in_process

POS = REWARD_KEYS.index("position")


def _env(n=4):
    venv = SB3VecEnv.make("quad_env/Hover-v1", n, profile="perturbed", max_episode_steps=25)
    venv.seed(0)
    return venv, venv.reset()


def test_the_envs_reward_terms_add_up_to_its_reward_also_where_episodes_end():
    venv, _ = _env()
    rng = np.random.default_rng(1)
    ended = 0
    for k in range(80):
        if k == 40:
            venv.env_method("set_reward_weights", position_weight=2.5)
        _, reward, done, _ = venv.step(rng.uniform(-0.6, 0.6, (4, 4)).astype(np.float32))
        assert np.allclose(venv.reward_terms.sum(axis=1), reward, atol=1e-5)
        assert venv.term_weights["position_weight"] == (2.5 if k >= 40 else 1.0)
        ended += int(done.sum())
    assert ended >= 4  # episodes of 25 steps (and crashes) ended within the 80


def test_the_buffer_rescales_stored_terms_to_new_weights_and_sums_them_into_rewards():
    venv, obs = _env()
    buf = TermReplayBuffer(200, venv.observation_space, venv.action_space, n_envs=4)
    buf.attach(venv)
    assert buf.weights == {k: 1.0 if k == "position_weight" else pytest.approx(v)
                           for k, v in buf.weights.items()}
    rng = np.random.default_rng(2)
    paid_pos, rewards = [], []
    for k in range(30):
        if k == 10:  # the env moves on; transitions 10.. are paid at 2
            venv.env_method("set_reward_weights", position_weight=2.0)
            buf.relabel({"position_weight": 2.0})
        a = rng.uniform(-0.5, 0.5, (4, 4)).astype(np.float32)
        nxt, r, d, infos = venv.step(a)
        buf.add(obs, nxt, a, r, d, infos)
        paid_pos.append(venv.reward_terms[:, POS] * (2.0 if k < 10 else 1.0))
        rewards.append(r)
        obs = nxt
    # every stored transition is at position weight 2 now: the first 10 were rescaled
    stored = buf.terms[:30, :, POS]
    assert np.allclose(stored, np.array(paid_pos), rtol=1e-6, atol=1e-6)
    assert np.allclose(buf.rewards[:30], buf.terms[:30].sum(axis=-1))
    assert np.allclose(buf.rewards[10:30], np.array(rewards[10:]), atol=1e-5)
    assert not np.allclose(buf.rewards[:10], np.array(rewards[:10]), atol=1e-5)
    buf.relabel({"position_weight": 0.5, "heading_weight": 0.8})
    assert np.allclose(buf.terms[:30, :, POS], np.array(paid_pos) / 4.0, rtol=1e-6, atol=1e-6)
    assert np.allclose(buf.rewards[:30], buf.terms[:30].sum(axis=-1))
    assert buf.weights["position_weight"] == 0.5 and buf.weights["heading_weight"] == 0.8


def test_a_transition_stepped_before_the_weights_moved_is_stored_at_the_new_ones():
    """The curriculum runs after the env step and before the transition is stored: that
    transition was paid at the old weights, and is scaled on its way in."""
    venv, obs = _env()
    buf = TermReplayBuffer(10, venv.observation_space, venv.action_space, n_envs=4)
    buf.attach(venv)
    a = np.zeros((4, 4), dtype=np.float32)
    nxt, r, d, infos = venv.step(a)  # paid at position weight 1
    venv.env_method("set_reward_weights", position_weight=3.0)
    buf.relabel({"position_weight": 3.0})
    buf.add(obs, nxt, a, r, d, infos)
    assert np.allclose(buf.terms[0, :, POS], 3.0 * venv.reward_terms[:, POS], rtol=1e-6)
    assert np.allclose(buf.rewards[0], r + 2.0 * venv.reward_terms[:, POS], atol=1e-5)


def test_only_the_linear_terms_can_be_relabelled_and_the_buffer_needs_the_env():
    box = spaces.Box(-1, 1, (3,), np.float32)
    buf = TermReplayBuffer(10, box, spaces.Box(-1, 1, (4,), np.float32), n_envs=1)
    with pytest.raises(RuntimeError, match="attach"):
        buf.add(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 4)), np.zeros(1),
                np.zeros(1), [{}])
    with pytest.raises(TypeError, match="reward terms"):
        buf.attach(object())
    venv, _ = _env(1)
    buf = TermReplayBuffer(10, venv.observation_space, venv.action_space, n_envs=1)
    buf.attach(venv)
    with pytest.raises(ValueError, match="rate_weight"):
        buf.relabel({"rate_weight": 2.0})
    assert set(LINEAR_TERMS) == {"position_weight", "velocity_weight", "heading_weight",
                                 "alive_weight", "takeoff_weight", "flare_weight",
                                 "flare_height_weight"}


def test_td3_with_a_relabelling_curriculum_keeps_its_buffer_at_the_weights_in_force(tmp_path):
    conf = tmp_path / "td3.yaml"
    block = {
        "policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 600,
        "learning_starts": 100, "batch_size": 32, "buffer_size": 1000, "train_freq": 1,
        "gradient_steps": 1, "noise_type": "normal", "noise_std": 0.1,
        "max_episode_steps": 60, "policy_kwargs": {"net_arch": [16, 16]},
        "env_kwargs": {"profile": "perturbed", "max_pos_err": 1.0},
        "curriculum": {"every": 200, "factors": {"position_weight": 2.0,
                                                 "heading_weight": 1.5},
                       "caps": {"position_weight": 3.0}, "relabel": True},
        "eval": {"n_episodes": 0}, "checkpoint_freq": 300}
    conf.write_text(yaml.safe_dump({"quad_env/Hover-v1": block}))
    run = tmp_path / "run"
    r = in_process("train.py", "--algo", "td3", "--env", "quad_env/Hover-v1", "--conf",
                   str(conf), "--run-dir", str(run), "--save-replay-buffer")
    assert r.returncode == 0, r.stderr
    from stable_baselines3.common.save_util import load_from_pkl

    buf = load_from_pkl(run / "replay_buffer.pkl")
    assert isinstance(buf, TermReplayBuffer)
    assert buf.weights["position_weight"] == 3.0  # 1, 2, then the cap
    assert buf.weights["heading_weight"] == pytest.approx(0.4 * 1.5**3)
    n = buf.pos
    assert n == 150  # 600 steps of 4 vehicles
    assert np.allclose(buf.rewards[:n], buf.terms[:n].sum(axis=-1), atol=1e-5)
    # position terms are weight x a term in [0, 1]: all at the final weight 3 now
    assert buf.terms[:n, :, POS].max() <= 3.0 + 1e-6 and buf.terms[:50, :, POS].max() > 1.0
    # a curriculum that relabels a capped term, or with PPO, is refused before training
    for algo, factors in (("td3", {"rate_weight": 2.0}), ("ppo", {"position_weight": 2.0})):
        bad = dict(block, curriculum={"every": 200, "factors": factors, "relabel": True})
        if algo == "ppo":
            bad = {k: v for k, v in bad.items() if k not in (
                "learning_starts", "buffer_size", "train_freq", "gradient_steps", "noise_type",
                "noise_std", "tau", "batch_size")}
        conf.write_text(yaml.safe_dump({"quad_env/Hover-v1": bad}))
        r = in_process("train.py", "--algo", algo, "--env", "quad_env/Hover-v1", "--conf",
                       str(conf), "--run-dir", str(tmp_path / f"bad_{algo}"))
        assert r.returncode == 2 and "relabel" in r.stderr, r.stderr
