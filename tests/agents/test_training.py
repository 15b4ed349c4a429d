"""train.py end to end with tiny budgets: run folders, resume, Ctrl-C, config errors, and the
shipped policies."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from in_process import in_process
import yaml

from agents.training import config as cfg
from agents.evaluation.episodes import run_episodes
from agents.learned import LearnedAgent

pytestmark = pytest.mark.slow  # trains (tiny budgets, in subprocesses)

ROOT = Path(__file__).resolve().parents[2]
TINY = {
    "ppo": ["n_envs=4", "n_steps=64", "batch_size=128", "n_epochs=1", "max_episode_steps=100",
            "eval.n_episodes=2", "eval.freq=256", "checkpoint_freq=256"],
    "sac": ["n_envs=4", "learning_starts=64", "batch_size=64", "buffer_size=2000",
            "max_episode_steps=100", "eval.n_episodes=2", "eval.freq=256",
            "checkpoint_freq=256"],
}


def train(*args):
    return in_process("train.py", *args)


def tiny(algo, run_dir, steps=512, env_id="quad_env/Hover-v1", *extra):
    # two --set flags: repeated flags add up (the second must not replace the first)
    return train("--algo", algo, "--env", env_id, "--n-timesteps", str(steps), "--run-dir",
                 str(run_dir), "--set", *TINY[algo][:1], "--set", *TINY[algo][1:], *extra)


@pytest.mark.long
@pytest.mark.parametrize("algo", ["ppo", pytest.param("sac", marks=pytest.mark.extra("sbx"))])
def test_tiny_run_writes_a_loadable_self_describing_folder_and_resumes(algo, tmp_path):
    """(SAC on sbx, as the shipped SAC Hover recipe: its replay buffer saved for --resume, its
    numpy actor the model's deterministic action.)"""
    run = tmp_path / "run"
    extra = ("--backend", "sbx", "--save-replay-buffer") if algo == "sac" else ()
    r = tiny(algo, run, 512, "quad_env/Hover-v1", *extra)
    assert r.returncode == 0, r.stderr
    for name in ("config.yaml", "meta.json", "model.zip", "vecnormalize.pkl", "evaluations.csv",
                 "best/model.zip", "best/vecnormalize.pkl"):
        assert (run / name).is_file(), name
    assert any((run / "tb").rglob("events.out.tfevents*"))
    meta = json.loads((run / "meta.json").read_text())
    conf = yaml.safe_load((run / "config.yaml").read_text())
    assert meta["status"] == "done" and meta["timesteps"] >= 512
    assert meta["git_commit"] and meta["wall_clock_s"] > 0 and meta["steps_per_s_last_part"] > 0
    assert conf["algo"] == algo and conf["env_id"] == "quad_env/Hover-v1" and conf["seed"] == 0
    assert conf["config"]["n_envs"] == 4  # both --set overrides are in the resolved config
    assert conf["config"]["max_episode_steps"] == 100
    agent = LearnedAgent.load(run, "quad_env/Hover-v1")
    assert agent.obs_norm is not None  # normalisation statistics travel with the model
    res = run_episodes(agent, "quad_env/Hover-v1", 1, max_episode_steps=50)
    assert res.episodes[0]["episode_steps"] <= 50
    # resume to a larger budget: same folder, the step count goes on
    r2 = train("--resume", str(run), "--n-timesteps", "1024")
    assert r2.returncode == 0, r2.stderr
    meta2 = json.loads((run / "meta.json").read_text())
    assert meta2["timesteps"] >= 1024 and len(meta2["commands"]) == 2
    assert meta2["wall_clock_s"] > meta["wall_clock_s"]
    if algo == "sac":
        assert conf["config"]["backend"] == "sbx"
        agent = LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)
        assert type(agent.model).__module__.startswith("sbx.")
        assert agent.model.num_timesteps == meta2["timesteps"]
        assert (run / "replay_buffer.pkl").stat().st_size > 0  # saved for --resume
        # the recipe's smoothing parts: the actor's average saved beside the model
        assert conf["config"]["smoothness"] and conf["config"]["actor_average"] > 0
        assert (run / "actor_average.npz").stat().st_size > 0
        # the numpy actor is the fast path evaluation takes: sbx's deterministic action
        x = np.random.default_rng(0).normal(size=(7, 30)).astype(np.float32) * 2
        want, _ = agent.model.predict(x, deterministic=True)
        np.testing.assert_allclose(agent._actor(x), want, atol=1e-5)


def test_frame_stack_run_warm_starts_trains_and_flies_on_raw_observations(tmp_path):
    """frame_stack: 3 through train.py: the warm start, the normalisation statistics and the
    model all see 3 observations side by side; the loaded agent stacks them itself."""
    run = tmp_path / "run"
    r = train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps", "512",
              "--run-dir", str(run), "--set", *TINY["ppo"], "frame_stack=3",
              "pretrain.timesteps=2000", "pretrain.epochs=1")
    assert r.returncode == 0, r.stderr
    d = gym_obs_dim("quad_env/Hover-v1")
    agent = LearnedAgent.load(run, "quad_env/Hover-v1")
    assert agent.frame_stack == 3 and agent.model.observation_space.shape == (3 * d,)
    assert LearnedAgent.load(run / "best", "quad_env/Hover-v1").frame_stack == 3  # its config
    assert agent.obs_norm.obs_rms.mean.shape == (3 * d,)
    assert json.loads((run / "meta.json").read_text())["pretrain"]["samples"] == 2000
    res = run_episodes(agent, "quad_env/Hover-v1", 2, max_episode_steps=50)
    assert all(e["episode_steps"] <= 50 for e in res.episodes)


def gym_obs_dim(env_id):
    import gymnasium as gym

    return gym.make(env_id).observation_space.shape[0]


def _default_sigint():
    """In the child: SIGINT's default action, which Python turns into KeyboardInterrupt. A shell
    starts background jobs with SIGINT ignored, and Python then leaves it ignored (a test run
    started with `&` hung here until its timeout)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigint_leaves_a_loadable_checkpoint_and_a_resume_hint(tmp_path):
    run = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(ROOT / "train.py"), "--no-progress", "--algo",
                             "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps", "10000000",
                             "--run-dir", str(run), "--set", *TINY["ppo"][:5]],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_default_sigint)
    deadline = time.time() + 120
    while time.time() < deadline and not list((run / "tb").rglob("events.out.tfevents*")):
        time.sleep(0.5)
    time.sleep(3.0)  # well inside model.learn
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert f"python train.py --resume {run}" in err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and 0 < meta["timesteps"] < 10_000_000
    agent = LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)
    assert agent.model.num_timesteps == meta["timesteps"]


def test_bad_config_key_type_and_env_fail_with_their_names(tmp_path):
    r = train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(tmp_path / "a"),
              "--set", "bogus_key=1")
    assert r.returncode == 2 and "bogus_key" in r.stderr and "ppo.yaml" in r.stderr
    r = train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(tmp_path / "b"),
              "--set", "n_envs=many")
    assert r.returncode == 2 and "'n_envs'" in r.stderr and "many" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("quad_env/Nope-v0:\n  n_envs: 1\n")
    r = train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--conf", str(bad))
    assert r.returncode == 2 and "Nope-v0" in r.stderr and "bad.yaml" in r.stderr
    bad.write_text("quad_env/Hover-v1:\n  n_envs: 2\n  n_timesteps: 10\n  policy: MlpPolicy\n"
                   "  policy_kwargs: {activation_fn: swish}\n")
    with pytest.raises(cfg.ConfigError, match="activation_fn.*swish"):
        cfg.load("ppo", "quad_env/Hover-v1", bad)
    with pytest.raises(cfg.ConfigError, match="policy_kwargs.depth"):
        cfg.load("ppo", "quad_env/Hover-v1", None, {"policy_kwargs": {"depth": 3}})
    r = train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(tmp_path / "c"),
              "--set", "env_kwargs.profile=stormy")
    assert r.returncode == 2 and "stormy" in r.stderr and "env_kwargs" in r.stderr
    for bad_k in (0, 2.5):
        with pytest.raises(cfg.ConfigError, match=f"frame_stack.*{bad_k}"):
            cfg.load("ppo", "quad_env/Hover-v1", None, {"frame_stack": bad_k})
    with pytest.raises(cfg.ConfigError, match="eval.nope"):
        cfg.load("ppo", "quad_env/Hover-v1", None, {"eval": {"nope": 1}})


def test_warm_start_imitates_the_feedback_baseline():
    """Behaviour cloning of the feedback agent: the policy's mean action moves to the agent's
    (MSE down 4x at least) and the statistics are fitted; a bad pretrain key names itself."""
    from stable_baselines3 import PPO

    from agents.training.pretrain import warm_start
    from agents.training.build import make_env

    block = cfg.load("ppo", "quad_env/Hover-v1", None, {"n_envs": 8})
    env = make_env("quad_env/Hover-v1", block, 0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=128, seed=0, device="cpu")
    stats = warm_start(model, env, "quad_env/Hover-v1",
                       {"agent": "feedback", "timesteps": 8000, "epochs": 20, "batch_size": 256},
                       0,
                       {"profile": "perturbed"}, None, log=lambda *_: None)
    assert stats["samples"] == 8000
    assert stats["action_mse_after"] < 0.25 * stats["action_mse_before"]
    assert stats["value_loss_after"] < stats["value_loss_before"]
    assert np.all(np.isfinite(env.obs_rms.var)) and env.obs_rms.count == 8000
    with pytest.raises(cfg.ConfigError, match="pretrain.epoch"):
        cfg.load("ppo", "quad_env/Hover-v1", None, {"pretrain": {"epoch": 3}})
    with pytest.raises(cfg.ConfigError, match="pretrain.agent.*oracle"):
        cfg.load("ppo", "quad_env/Hover-v1", None, {"pretrain": {"agent": "oracle"}})


def test_warm_start_statistics_in_chunks_equal_the_whole_sample(monkeypatch):
    """The warm start fits and applies the normalisation a chunk at a time (16-frame Maneuver
    data ran out of memory in one pass): same statistics and normalised rows as one pass."""
    from agents.training import pretrain
    from agents.training.build import make_env

    env = make_env("quad_env/Hover-v1", cfg.load("ppo", "quad_env/Hover-v1", None,
                                                 {"n_envs": 2}), 0)
    rng = np.random.default_rng(0)
    obs = (rng.normal(3.0, 2.0, (2500, env.observation_space.shape[0]))
           * rng.uniform(0.01, 10.0, env.observation_space.shape[0])).astype(np.float32)
    whole = obs.astype(np.float64)
    monkeypatch.setattr(pretrain, "CHUNK", 1000)  # three chunks, the last one partial
    pretrain.fit_and_normalize(env, obs)
    np.testing.assert_allclose(env.obs_rms.mean, whole.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(env.obs_rms.var, whole.var(axis=0), rtol=1e-9)
    assert env.obs_rms.count == 2500 and not env.training
    expect = np.clip((whole - whole.mean(axis=0)) / np.sqrt(whole.var(axis=0) + env.epsilon),
                     -env.clip_obs, env.clip_obs)
    np.testing.assert_allclose(obs, expect, rtol=1e-5, atol=1e-6)


def test_sac_warm_start_fits_the_actor_and_both_critics():
    """SAC: the actor imitates the agent, both critics move to the returns, the target
    critics start equal to them (so the first TD targets agree with the fitted values), and
    the replay buffer holds the demonstrations: consistent transitions (next obs of a step
    = obs of the following one) with the agent's episodes ending in it."""
    import torch
    from stable_baselines3 import SAC

    from agents.training.pretrain import warm_start
    from agents.training.build import make_env

    block = cfg.load("sac", "quad_env/Hover-v1", None, {"n_envs": 8})
    env = make_env("quad_env/Hover-v1", block, 0)
    model = SAC("MlpPolicy", env, seed=0, device="cpu", learning_starts=0)
    stats = warm_start(model, env, "quad_env/Hover-v1",
                       {"agent": "feedback", "timesteps": 8000, "epochs": 20, "batch_size": 256},
                       0, {"profile": "perturbed"}, 600, log=lambda *_: None)
    assert stats["action_mse_after"] < 0.25 * stats["action_mse_before"]
    assert stats["value_loss_after"] < 0.25 * stats["value_loss_before"]
    for a, b in zip(model.policy.critic.parameters(), model.policy.critic_target.parameters(),
                    strict=True):
        assert torch.equal(a, b)
    buf = model.replay_buffer
    assert buf.size() * env.num_envs == 8000
    live = ~buf.dones[:buf.size() - 1].astype(bool)
    assert np.array_equal(buf.next_observations[:buf.size() - 1][live],
                          buf.observations[1:buf.size()][live])
    # the 600-step time limit cut one episode per vehicle: done, marked as a timeout
    assert buf.dones[:buf.size()].sum() == env.num_envs
    assert np.array_equal(buf.timeouts[:buf.size()], buf.dones[:buf.size()])


def test_shipped_configs_load_for_every_env():
    from agents.loading import SHIPPED

    for algo in cfg.ALGOS:  # every recipe, and one for every shipped policy
        env_ids = [k for k in cfg.load_file(cfg.default_conf(algo)) if not k.startswith("_")]
        assert set(SHIPPED[algo]) <= set(env_ids) and env_ids
        for env_id in env_ids:
            block = cfg.load(algo, env_id)
            assert block["n_timesteps"] > 0 and block["eval"]["n_episodes"] > 0


def test_td3_with_an_asymmetric_critic_a_curriculum_and_observation_options(tmp_path):
    """A TD3 block with the asymmetric policy, privileged observations, an action history, a
    termination sphere and a curriculum trains through train.py; the run folder's agent makes
    its evaluation env with the same observation options (not the training-only ones), and
    the curriculum's weights reach the env and the logs."""
    conf = tmp_path / "td3.yaml"
    conf.write_text(yaml.safe_dump({"quad_env/Hover-v1": {
        "policy": "AsymmetricMlpPolicy", "n_envs": 4, "n_timesteps": 600,
        "learning_rate": "lin_1e-3",
        "normalize": {"norm_obs": True, "norm_reward": False},
        "learning_starts": 100, "batch_size": 32, "buffer_size": 1000, "train_freq": 1,
        "gradient_steps": 1, "noise_type": "normal", "noise_std": 0.1,
        "max_episode_steps": 60,
        "policy_kwargs": {"net_arch": [16, 16], "activation_fn": "tanh",
                          "optimizer_kwargs": {"fused": True}},
        "env_kwargs": {"profile": "perturbed", "privileged_obs": True, "action_history": 2,
                       "max_pos_err": 1.0, "guided_start_fraction": 0.1},
        "curriculum": {"every": 200, "factors": {"position_weight": 2.0},
                       "caps": {"position_weight": 3.0}},
        "eval": {"n_episodes": 2, "freq": 300, "profiles": ["perturbed"]},
        "checkpoint_freq": 300}}))
    run = tmp_path / "run"
    r = train("--algo", "td3", "--env", "quad_env/Hover-v1", "--conf", str(conf),
              "--run-dir", str(run))
    assert r.returncode == 0, r.stderr
    agent = LearnedAgent.load(run, "quad_env/Hover-v1")
    assert agent.obs_kwargs == {"action_history": 2, "privileged_obs": True}
    assert agent.model.policy.actor.features_dim == 30 + 8
    assert agent._actor is not None  # the numpy fast path
    schedule = agent.model.lr_schedule  # rl-zoo's lin_: linear from 1e-3 to 0
    assert schedule(1.0) == pytest.approx(1e-3) and schedule(0.25) == pytest.approx(2.5e-4)
    res = run_episodes(agent, "quad_env/Hover-v1", 2, profile="perturbed",
                       max_episode_steps=30)
    assert len(res.episodes) == 2
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(next((run / "tb").iterdir()))).Reload()
    weights = [e.value for e in events.Scalars("curriculum/position_weight")]
    assert weights[0] == 1.0 and max(weights) == 3.0  # 1, 2, then capped at 3
    bad = yaml.safe_load(conf.read_text())
    bad["quad_env/Hover-v1"]["curriculum"]["factors"] = {"altitude_weight": 1.2}
    conf.write_text(yaml.safe_dump(bad))
    r = train("--algo", "td3", "--env", "quad_env/Hover-v1", "--conf", str(conf),
              "--run-dir", str(tmp_path / "bad"))
    assert r.returncode == 2 and "altitude_weight" in r.stderr


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml"))
                         + sorted((ROOT / "configs" / "experiments").glob("*.yaml")),
                         ids=lambda p: p.name)
def test_every_recipe_file_validates_for_its_algorithm(path):
    algo = path.stem.split("_")[0]
    assert algo in cfg.ALGOS
    env_ids = [k for k in cfg.load_file(path) if not k.startswith("_")]
    assert env_ids
    for env_id in env_ids:
        block = cfg.load(algo, env_id, path)
        assert block["n_timesteps"] > 0
        gym.make(env_id, **block.get("env_kwargs", {})).close()  # the env takes its options


def test_the_evaluation_flies_a_deterministic_profile_once(tmp_path, monkeypatch):
    """Nominal gives the same episode from every seed (`Profile.is_deterministic`), so each
    evaluation flies it once and the perturbed profile `n_episodes` times; the row holds both
    rates, and a run's best/ is picked by their mean as before."""
    from agents.training import callbacks

    flown = []

    class Result:
        def __init__(self, profile):
            self.profile = profile

        def rate(self):
            return 1.0 if self.profile == "nominal" else 0.5

        def mean(self, key):
            return 0.0

    def fly(agent, env_id, n, profile, seed, **kwargs):
        flown.append((profile, n))
        return Result(profile)

    class Model:
        logger = type("Logger", (), {"record": lambda self, k, v: None})()

        def get_vec_normalize_env(self):
            return None

    monkeypatch.setattr(callbacks, "run_episodes", fly)
    monkeypatch.setattr(callbacks, "LearnedAgent", lambda *a, **k: None)
    monkeypatch.setattr(callbacks.runs, "save_run_state",
                        lambda model, where: Path(where).mkdir(parents=True))
    ev = callbacks.SuccessEval("quad_env/Maneuver-v1", tmp_path, 1, 7, ["nominal", "perturbed"],
                               {})
    ev.model = Model()
    ev.t0 = time.time()
    row = ev._evaluate()
    assert flown == [("nominal", 1), ("perturbed", 7)]
    assert row["success_nominal"] == 1.0 and row["success_perturbed"] == 0.5
    assert ev.best[0] == 0.75
